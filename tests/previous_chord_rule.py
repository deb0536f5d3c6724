"""The chord rule of eq. (12) (papf.planning.chords) as it was before 2026-12-20 07:40: the mode
found from the bracket's two ends by false position and bisection alone, each window end
searched from the bound beyond the bracket (a chord's end by bisection towards it), and
the trapezoid rule started from 8 intervals and halved up to 512 (``chords.window_rule``
with those). Kept as the peer that ``benchmarks/collision_probability.py`` measures
today's rule beside and that ``tests/test_collision_accuracy.py`` checks it against; the
integrand, its slope, the Newton steps of a window's end and the adaptive fallback are
today's (``chords._integrand``, ``chords._log_f_slope``, ``chords._window_end``,
``chords.adaptive_on_window``), unchanged by that work.
"""

from __future__ import annotations

import math

import numba

from papf.planning import chords

START_INTERVALS_BEFORE = 8
MAX_INTERVALS_BEFORE = 512


@numba.njit(cache=True, error_model="numpy")
def _mode_before(lo, hi, R, sa, sb, da, db):
    """(t, ln f(t)) near the maximum of the log-concave ln f over [lo, hi]: within
    ``chords.MODE_LOSS`` of it in ln f.

    The slope d ln f/dt decreases (concavity), so its sign change is bracketed and the
    bracket [a, b] shrunk (false position and bisection in turn) until
    max(slope(a), −slope(b))·(b − a) ≤ ``chords.MODE_LOSS``, which bounds how far the maximum can
    lie above ln f at the ends of the bracket."""
    fa, ga = chords._log_f_slope(lo, R, sa, sb, da, db)
    if hi <= lo or ga <= 0.0:
        return lo, fa
    fb, gb = chords._log_f_slope(hi, R, sa, sb, da, db)
    if gb >= 0.0:
        return hi, fb
    a, b = lo, hi
    for k in range(200):
        if max(ga, -gb) * (b - a) <= chords.MODE_LOSS:
            break
        mid = chords.bracket_step(k, a, b, ga, gb)
        if not (a < mid < b):
            break
        fm, gm = chords._log_f_slope(mid, R, sa, sb, da, db)
        if gm > 0.0:
            a, fa, ga = mid, fm, gm
        elif gm < 0.0:
            b, fb, gb = mid, fm, gm
        else:
            return mid, fm
    return (a, fa) if fa >= fb else (b, fb)


@numba.njit(cache=True, error_model="numpy")
def _window_before(t_mode, peak, lo, hi, R, sa, sb, da, db):
    """(t_lo, t_hi): outer bounds of where ln f is within ``chords.DROP`` of ``peak`` = ln f(t_mode),
    on each side of the mode."""
    level = peak - chords.DROP
    reach = (math.sqrt(2.0 * chords.DROP) + 1.0) * sa  # f falls at least as fast as φ_a beyond the bracket
    t_hi = chords._window_end(t_mode, min(R, hi + reach), level, R, sa, sb, da, db)
    t_lo = chords._window_end(t_mode, max(-R, lo - reach), level, R, sa, sb, da, db)
    return t_lo, t_hi


@numba.njit(cache=True, error_model="numpy")
def chord_probability(R, sa, sb, da, db):
    """(p, converged) in the eigenframe: minor/major standard deviations sa ≤ sb and the
    offsets da, db of the mean along them (lengths of order 1)."""
    lo, hi = chords.bracket(R, da)
    t_mode, peak = _mode_before(lo, hi, R, sa, sb, da, db)
    if peak + chords.MODE_LOSS + math.log(2.0 * R) < -746.0:  # p ≤ 2R max f is below the smallest double
        return 0.0, True
    t_lo, t_hi = _window_before(t_mode, peak, lo, hi, R, sa, sb, da, db)
    value, ok = chords.window_rule(t_lo, t_hi, peak, R, sa, sb, da, db, START_INTERVALS_BEFORE, MAX_INTERVALS_BEFORE)
    if ok:
        return math.exp(peak) * value, True
    return chords.adaptive_on_window(t_mode, t_lo, t_hi, peak, R, sa, sb, da, db)
