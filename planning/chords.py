"""p of eq. (12) along chords of the minor axis, over the window that holds its mass; compiled.

In the eigenframe of Σ (minor axis a, major axis b) the probability is one integral along
the minor axis with the probability across each chord in closed form,

    p = ∫_{-R}^{R} f(t) dt,   f(t) = φ_a(t) D(h(t)),   h(t) = √(R² − t²),
    D(h) = P(|Y| ≤ h), Y ~ N(d_b, σ_b²).

f is log-concave on (−R, R): φ_a is, and ln D is concave and increasing in h (Prékopa)
while h is concave in t. So its mass sits around one mode, which lies between
clip(d_a, −R, R) and 0 (both factors fall beyond that bracket), and outside the bracket f
falls at least as fast as φ_a. The mode is found by golden-section search, the window by
bisection for where ln f has dropped by ``DROP`` (mass outside it: below
e^{−DROP}/(1 − e^{−DROP}) of the total, by concavity), and the integral of f/f(mode) over
the window by adaptive Gauss–Kronrod in t = R sin s (which removes the square-root end
points), unless two Gauss–Hermite rules centred on the mode already agree (a window
that is a Gaussian bump, as a converged track's usually is). Everything is in logarithms, so p keeps its relative accuracy down to the
smallest normal double, and a needle-thin belief (σ_a ≪ R) is a narrow window rather than
a spike that fixed nodes step over.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning.integrands import CHORD, log_chord_integrand
from papf.planning.quadrature import HERMITE_W as _GH_W
from papf.planning.quadrature import HERMITE_X as _GH_X
from papf.planning.quadrature import adaptive

DROP = 70.0
# Two Gauss–Hermite rules (20 and 32 nodes) for a window that is a Gaussian bump: when
# they agree to ``HERMITE_RTOL`` the integral is taken from them (most tracked cases),
# otherwise the adaptive rule decides.
HERMITE_RTOL = 1e-13
RTOL = 1e-11
# Accept the integral when the (pessimistic) Gauss–Kronrod error sum is below this: the
# integrand carries rounding noise of about R/σ ulps, which no refinement removes.
ACCEPT = 1e-10
_INV_PHI = 0.5 * (math.sqrt(5.0) - 1.0)


@numba.njit(cache=True, error_model="numpy")
def _log_f(t, R, sa, sb, da, db):
    """ln f(t) at a point t of the minor axis, with h − |d_b| formed as
    ((R − |d_b|)(R + |d_b|) − t²)/(h + |d_b|), without cancellation."""
    h = math.sqrt((R - t) * (R + t))
    if h <= 0.0:
        return -math.inf  # the chord has no length at t = ±R
    adb = abs(db)
    return log_chord_integrand(t - da, h, ((R - adb) * (R + adb) - t * t) / (h + adb), sa, sb, db)


@numba.njit(cache=True, error_model="numpy")
def _hermite(t_mode, sigma, peak, n0, n1, R, sa, sb, da, db):
    """∫ f/f(mode) by the probabilists' Gauss–Hermite rule on nodes n0:n1 of the table,
    centred on the mode with scale sigma; NaN if a node leaves (−R, R)."""
    total = 0.0
    for i in range(n0, n1):
        t = t_mode + sigma * _GH_X[i]
        if not -R < t < R:
            return math.nan
        total += _GH_W[i] * math.exp(_log_f(t, R, sa, sb, da, db) - peak + 0.5 * _GH_X[i] * _GH_X[i])
    return sigma * total


@numba.njit(cache=True, error_model="numpy")
def _mode(lo, hi, R, sa, sb, da, db):
    """(t, ln f(t)) at the maximum of the log-concave ln f over [lo, hi]."""
    best_t, best = lo, _log_f(lo, R, sa, sb, da, db)
    other = _log_f(hi, R, sa, sb, da, db)
    if other > best:
        best_t, best = hi, other
    if hi <= lo:
        return best_t, best
    a, b = lo, hi
    c = b - _INV_PHI * (b - a)
    d = a + _INV_PHI * (b - a)
    fc, fd = _log_f(c, R, sa, sb, da, db), _log_f(d, R, sa, sb, da, db)
    tol = 1e-14 * R
    for _ in range(200):
        # the peak is narrower than σ_a only near the ends ±R, where h changes fast
        near_end = R - max(abs(a), abs(b)) < 100.0 * sa
        if b - a <= (tol if near_end else max(tol, 1e-4 * sa)):
            break
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - _INV_PHI * (b - a)
            fc = _log_f(c, R, sa, sb, da, db)
        else:
            a, c, fc = c, d, fd
            d = a + _INV_PHI * (b - a)
            fd = _log_f(d, R, sa, sb, da, db)
    if fc > best:
        best_t, best = c, fc
    if fd > best:
        best_t, best = d, fd
    return best_t, best


@numba.njit(cache=True, error_model="numpy")
def _crossing(mode, outside, level, R, sa, sb, da, db):
    """A point beyond which ln f < level, between the mode (ln f ≥ level) and ``outside``
    (ln f < level), to 1e-3 of its distance from the mode (an outer bound is enough)."""
    inside = mode
    for _ in range(400):
        mid = 0.5 * (inside + outside)
        if mid == inside or mid == outside or abs(outside - inside) <= 1e-3 * abs(inside - mode):
            break
        if _log_f(mid, R, sa, sb, da, db) >= level:
            inside = mid
        else:
            outside = mid
    return outside


@numba.njit(cache=True, error_model="numpy")
def probability(R, sa, sb, da, db):
    """(p, converged) in the eigenframe: minor/major standard deviations sa ≤ sb and the
    offsets da, db of the mean along them (lengths of order 1)."""
    c = min(max(da, -R), R)
    lo, hi = min(c, 0.0), max(c, 0.0)
    t_mode, peak = _mode(lo, hi, R, sa, sb, da, db)
    if peak + math.log(2.0 * R) < -746.0:  # p ≤ 2R f(mode) is below the smallest double
        return 0.0, True
    level = peak - DROP
    reach = (math.sqrt(2.0 * DROP) + 1.0) * sa  # f falls at least as fast as φ_a beyond the bracket
    t_hi = min(R, hi + reach)
    if _log_f(t_hi, R, sa, sb, da, db) < level:
        t_hi = _crossing(t_mode, t_hi, level, R, sa, sb, da, db)
    t_lo = max(-R, lo - reach)
    if _log_f(t_lo, R, sa, sb, da, db) < level:
        t_lo = _crossing(t_mode, t_lo, level, R, sa, sb, da, db)
    if -R < t_lo and t_hi < R:
        # a Gaussian of scale σ drops by DROP within √(2 DROP) σ of its mode
        sigma = (t_hi - t_lo) / (2.0 * math.sqrt(2.0 * DROP))
        coarse = _hermite(t_mode, sigma, peak, 0, 20, R, sa, sb, da, db)
        fine = _hermite(t_mode, sigma, peak, 20, 52, R, sa, sb, da, db)
        if abs(fine - coarse) <= HERMITE_RTOL * fine:
            return math.exp(peak) * fine, True
    breaks = np.array([math.asin(t_lo / R), math.asin(t_mode / R), math.asin(t_hi / R)])
    params = np.array([R, sa, sb, da, db, peak])
    value, _, _, error = adaptive(CHORD, params, breaks, 3, RTOL, 0.0)
    return math.exp(peak) * value, error <= ACCEPT
