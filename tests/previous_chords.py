"""The chord method of eq. (12) as it was before the speed issue (#15), kept as the peer
that ``benchmarks/collision_probability.py`` measures today's code beside, and as a
cross-check in ``tests/test_collision_accuracy.py``: golden-section search for the mode,
bisection for the window's ends (where ln f has dropped by 70), two Gauss–Hermite rules for
a window inside the chord and adaptive Gauss–Kronrod (the integrand in logarithms) for the
others. The rest of the general method (far field, small disk, q around the circle) is
today's, so the two differ only where the chord rule does.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning import contour, general, rays
from papf.planning.integrands import CHORD, log_chord_integrand
from papf.planning.quadrature import HERMITE_W, HERMITE_X, adaptive

DROP = 70.0
HERMITE_RTOL = 1e-13
RTOL = 1e-11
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
    total = 0.0
    for i in range(n0, n1):
        t = t_mode + sigma * HERMITE_X[i]
        if not -R < t < R:
            return math.nan
        total += HERMITE_W[i] * math.exp(_log_f(t, R, sa, sb, da, db) - peak + 0.5 * HERMITE_X[i] * HERMITE_X[i])
    return sigma * total


@numba.njit(cache=True, error_model="numpy")
def _mode(lo, hi, R, sa, sb, da, db):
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
def chord_probability(R, sa, sb, da, db):
    """(p, converged) in the eigenframe, as ``papf.planning.chords.probability`` was."""
    c = min(max(da, -R), R)
    lo, hi = min(c, 0.0), max(c, 0.0)
    t_mode, peak = _mode(lo, hi, R, sa, sb, da, db)
    if peak + math.log(2.0 * R) < -746.0:
        return 0.0, True
    level = peak - DROP
    reach = (math.sqrt(2.0 * DROP) + 1.0) * sa
    t_hi = min(R, hi + reach)
    if _log_f(t_hi, R, sa, sb, da, db) < level:
        t_hi = _crossing(t_mode, t_hi, level, R, sa, sb, da, db)
    t_lo = max(-R, lo - reach)
    if _log_f(t_lo, R, sa, sb, da, db) < level:
        t_lo = _crossing(t_mode, t_lo, level, R, sa, sb, da, db)
    if -R < t_lo and t_hi < R:
        sigma = (t_hi - t_lo) / (2.0 * math.sqrt(2.0 * DROP))
        coarse = _hermite(t_mode, sigma, peak, 0, 20, R, sa, sb, da, db)
        fine = _hermite(t_mode, sigma, peak, 20, 52, R, sa, sb, da, db)
        if abs(fine - coarse) <= HERMITE_RTOL * fine:
            return math.exp(peak) * fine, True
    breaks = np.array([math.asin(t_lo / R), math.asin(t_mode / R), math.asin(t_hi / R)])
    params = np.array([R, sa, sb, da, db, peak])
    value, _, _, error = adaptive(CHORD, params, breaks, 3, RTOL, 0.0)
    return math.exp(peak) * value, error <= ACCEPT


@numba.njit(cache=True, error_model="numpy")
def _case(mx, my, sxx, sxy, syy, R):
    """(p, q, status) as ``general.probability_case``, with the previous chord rule."""
    k, R, sa, sb, uax, uay, da, db, gap, edge = general._scaled_frame(mx, my, sxx, sxy, syy, R)
    if edge * edge > 2.0 * sb * sb * general.FAR_EXPONENT:
        return (0.0, 1.0, general.OK) if edge > 0.0 else (1.0, 0.0, general.OK)
    if (math.hypot(da, db) + R) > general.MAX_SPAN * sa:
        return math.nan, math.nan, general.OUTSIDE_DOMAIN
    small, RR, ga, gb, g2, trace = general._small_disk(R, sa, sb, da, db)
    if small:
        p = math.exp(general._log_base(R, sa, sb, da, db)) * (1.0 + RR * (g2 - trace) / 8.0)
        return p, 1.0 - p, general.OK
    p, ok = chord_probability(R, sa, sb, da, db)
    if p > general.COMPLEMENT_FROM:
        q, ok = contour.complement(R, sa, sb, da, db, gap)
        p = 1.0 - q
    else:
        q = 1.0 - p
    if not (ok and math.isfinite(p) and math.isfinite(q)):
        return math.nan, math.nan, general.NOT_CONVERGED
    return min(max(p, 0.0), 1.0), min(max(q, 0.0), 1.0), general.OK


@numba.njit(cache=True)
def _kernel(mu, cov, radius, complement, out):
    n = radius.shape[0]
    certified = np.empty(n, dtype=np.bool_)
    rays.probability(mu, cov, radius, complement, out, certified)
    for i in range(n):
        if not certified[i]:
            p, q, status = _case(mu[i, 0], mu[i, 1], cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 1], radius[i])
            out[i] = math.nan if status != general.OK else (q if complement else p)


def previous_collision_probability(mu, cov, radius, *, complement=False):
    """p (or q) of flat (n, 2), (n, 2, 2), (n,) float arrays by the previous code path (the
    ray rule, then the general method with the previous chord rule; NaN where it did not
    certify); no input checks."""
    mu, cov = np.ascontiguousarray(mu, dtype=float), np.ascontiguousarray(cov, dtype=float)
    radius = np.ascontiguousarray(np.broadcast_to(np.asarray(radius, float), mu.shape[:1]))
    out = np.empty(radius.shape[0])
    _kernel(mu, cov, radius, complement, out)
    return out
