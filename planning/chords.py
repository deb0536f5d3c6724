"""p of eq. (12) along chords of the minor axis, over the window that holds its mass; compiled.

In the eigenframe of Σ (minor axis a, major axis b) the probability is one integral along
the minor axis with the probability across each chord in closed form,

    p = ∫_{-R}^{R} f(t) dt,   f(t) = φ_a(t) D(h(t)),   h(t) = √(R² − t²),
    D(h) = P(|Y| ≤ h), Y ~ N(d_b, σ_b²).

f is log-concave on (−R, R): φ_a is, and ln D is concave and increasing in h (Prékopa)
while h is concave in t. So its mass sits around one mode, which lies between
clip(d_a, −R, R) and 0 (both factors fall beyond that bracket), and outside the bracket f
falls at least as fast as φ_a. The mode is found from the sign of the slope of ln f
(which decreases), the window's ends by Newton steps on ln f from outside (each an outer
bound, by concavity) for where ln f has dropped by ``DROP`` (mass outside it: below
e^{−DROP}/(1 − e^{−DROP}) of the total, by concavity). The integral of f/f(mode) over the
window is taken in t = R sin s (which removes the square-root end points) by, in turn:
two Gauss–Hermite rules centred on the mode, when the window is inside the chord (a
Gaussian bump, as a converged track's usually is); Gauss–Legendre rules of growing order
on each side of the mode (where f is monotone and smooth); adaptive Gauss–Kronrod. The
first whose own check passes is the integral. Everything is in logarithms, so p keeps its
relative accuracy down to the smallest normal double, and a needle-thin belief
(σ_a ≪ R) is a narrow window rather than a spike that fixed nodes step over.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning.integrands import CHORD, chord_offsets, log_chord_integrand
from papf.planning.normal import LOG_SQRT_2PI, log_chord
from papf.planning.quadrature import HERMITE_W as _GH_W
from papf.planning.quadrature import HERMITE_X as _GH_X
from papf.planning.quadrature import LEGENDRE_START as _GL_START
from papf.planning.quadrature import LEGENDRE_W as _GL_W
from papf.planning.quadrature import LEGENDRE_X as _GL_X
from papf.planning.quadrature import adaptive

DROP = 32.0
# Two Gauss–Hermite rules (20 and 32 nodes) for a window that is a Gaussian bump: when
# they agree to ``HERMITE_RTOL`` the integral is taken from them (most tracked cases).
HERMITE_RTOL = 1e-13
# Otherwise Gauss–Legendre rules of 20, 24 and 32 nodes on each side of the mode (in t,
# or in s near a chord's end), in turn: when two in a row agree to ``LEGENDRE_RTOL`` (or to the rounding noise of the
# integrand, about R/σ_a ulps at each node) the finer one is the integral; when none do,
# the adaptive rule decides. The tolerance is far below the 1e-9 promised, because
# q = 1 − p is taken from p up to p = ``general.COMPLEMENT_FROM`` (0.99), which multiplies
# p's error by up to 100.
LEGENDRE_RTOL = 1e-13
LEGENDRE_NOISE = 1e-16
# f/f(mode) is computed from error functions where ln f(mode) is at least this (no D in
# the window then underflows), in logarithms below it; a difference of two erfc is
# replaced by ``log_chord`` where it would keep fewer than about 12 digits.
DIRECT_FROM = -600.0
SHORT = 1e-4
_SQRT_HALF = math.sqrt(0.5)
RTOL = 1e-11
# Accept the integral when the (pessimistic) Gauss–Kronrod error sum is below this: the
# integrand carries rounding noise of about R/σ ulps, which no refinement removes.
ACCEPT = 1e-10
# The mode is located to within this much of the maximum of ln f.
MODE_LOSS = 0.05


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
def _ratio(t_minus_da, h, h_minus_db, sa, sb, db, offset):
    """f/f(mode) from t − d_a, h and h − |d_b|, with D(h) from error functions rather
    than in logarithms (about three times cheaper); ``offset`` = ln f(mode) + ln σ_a + ln √(2π).

    D = Φ(u) − Φ(l), u = (h − |d_b|)/σ_b ≥ l = (−h − |d_b|)/σ_b: a sum of two erf when
    the chord holds the mean's projection (u > 0), else a difference of two erfc in the
    same tail, which loses digits only for a chord short against σ_b/|u|; there (D below
    ``SHORT`` of the larger term) ``log_chord`` is used instead. Used where ln f(mode) ≥
    ``DIRECT_FROM``, so that no D in the window underflows."""
    if h <= 0.0:
        return 0.0
    u = h_minus_db / sb
    v = (h + abs(db)) / sb  # −l
    za = t_minus_da / sa
    if u > 0.0:
        d = 0.5 * (math.erf(u * _SQRT_HALF) + math.erf(v * _SQRT_HALF))
    else:
        big = math.erfc(-u * _SQRT_HALF)
        d = 0.5 * (big - math.erfc(v * _SQRT_HALF))
        if d < SHORT * big:
            return math.exp(-0.5 * za * za - offset + log_chord(h, db, sb, h_minus_db))
    return d * math.exp(-0.5 * za * za - offset)


@numba.njit(cache=True, error_model="numpy")
def _ratio_at(t, R, sa, sb, da, db, offset, direct):
    """f(t)/f(mode) at a point of (−R, R), directly (:func:`_ratio`) or in logarithms."""
    h = math.sqrt((R - t) * (R + t))
    adb = abs(db)
    h_minus_db = ((R - adb) * (R + adb) - t * t) / (h + adb) if h > 0.0 else -adb
    if direct:
        return _ratio(t - da, h, h_minus_db, sa, sb, db, offset)
    if h <= 0.0:
        return 0.0
    return math.exp(log_chord_integrand(t - da, h, h_minus_db, sa, sb, db) - (offset - math.log(sa) - LOG_SQRT_2PI))


@numba.njit(cache=True, error_model="numpy")
def _hermite(t_mode, sigma, offset, direct, n0, n1, R, sa, sb, da, db):
    """∫ f/f(mode) by the probabilists' Gauss–Hermite rule on nodes n0:n1 of the table,
    centred on the mode with scale sigma; NaN if a node leaves (−R, R)."""
    total = 0.0
    for i in range(n0, n1):
        t = t_mode + sigma * _GH_X[i]
        if not -R < t < R:
            return math.nan
        total += _GH_W[i] * _ratio_at(t, R, sa, sb, da, db, offset, direct) * math.exp(0.5 * _GH_X[i] * _GH_X[i])
    return sigma * total


@numba.njit(cache=True, error_model="numpy")
def _panel(a, b, in_s, n0, n1, R, sa, sb, da, db, offset, direct):
    """∫_a^b f/f(mode) dt by nodes n0:n1 of the Legendre table: in t, or, for a panel
    near a chord's end (``in_s``), in s, t = R sin s (dt = h ds), which removes the
    square root there."""
    total = 0.0
    if not in_s:
        half, mid = 0.5 * (b - a), 0.5 * (a + b)
        for i in range(n0, n1):
            total += _GL_W[i] * _ratio_at(mid + half * _GL_X[i], R, sa, sb, da, db, offset, direct)
        return half * total
    lo, hi = math.asin(a / R), math.asin(b / R)
    half, mid = 0.5 * (hi - lo), 0.5 * (lo + hi)
    peak = offset - math.log(sa) - LOG_SQRT_2PI
    for i in range(n0, n1):
        t_minus_da, h, h_minus_db = chord_offsets(mid + half * _GL_X[i], R, da, db)
        if h <= 0.0:
            continue
        if direct:
            value = _ratio(t_minus_da, h, h_minus_db, sa, sb, db, offset)
        else:
            value = math.exp(log_chord_integrand(t_minus_da, h, h_minus_db, sa, sb, db) - peak)
        total += _GL_W[i] * value * h
    return half * total


@numba.njit(cache=True, error_model="numpy")
def _log_f_slope(t, R, sa, sb, da, db):
    """(ln f(t), d ln f/dt): d/dt ln φ_a = −(t − d_a)/σ_a², and ln D(h) changes with
    dh/dt = −t/h at the rate D′/D, D′(h) = (φ((h − |d_b|)/σ_b) + φ((h + |d_b|)/σ_b))/σ_b."""
    h = math.sqrt((R - t) * (R + t))
    if h <= 0.0:
        return -math.inf, -math.inf if t > 0.0 else math.inf
    adb = abs(db)
    h_minus_db = ((R - adb) * (R + adb) - t * t) / (h + adb)
    log_d = log_chord(h, db, sb, h_minus_db)
    za = (t - da) / sa
    u, v = h_minus_db / sb, (h + adb) / sb
    rate = (math.exp(-0.5 * u * u - LOG_SQRT_2PI - log_d) + math.exp(-0.5 * v * v - LOG_SQRT_2PI - log_d)) / sb
    return -0.5 * za * za - math.log(sa) - LOG_SQRT_2PI + log_d, -za / sa - rate * t / h


@numba.njit(cache=True, error_model="numpy")
def _mode(lo, hi, R, sa, sb, da, db):
    """(t, ln f(t)) near the maximum of the log-concave ln f over [lo, hi]: within
    ``MODE_LOSS`` of it in ln f.

    The slope d ln f/dt decreases (concavity), so its sign change is bracketed and the
    bracket [a, b] shrunk (false position and bisection in turn) until
    max(slope(a), −slope(b))·(b − a) ≤ ``MODE_LOSS``, which bounds how far the maximum can
    lie above ln f at the ends of the bracket."""
    fa, ga = _log_f_slope(lo, R, sa, sb, da, db)
    if hi <= lo or ga <= 0.0:
        return lo, fa
    fb, gb = _log_f_slope(hi, R, sa, sb, da, db)
    if gb >= 0.0:
        return hi, fb
    a, b = lo, hi
    for k in range(200):
        if max(ga, -gb) * (b - a) <= MODE_LOSS:
            break
        mid = 0.5 * (a + b)
        if k % 2 == 0 and math.isfinite(ga) and math.isfinite(gb):
            # false position, kept off the ends of the bracket
            mid = min(max(a + (b - a) * ga / (ga - gb), a + 0.01 * (b - a)), b - 0.01 * (b - a))
        if not (a < mid < b):
            break
        fm, gm = _log_f_slope(mid, R, sa, sb, da, db)
        if gm > 0.0:
            a, fa, ga = mid, fm, gm
        elif gm < 0.0:
            b, fb, gb = mid, fm, gm
        else:
            return mid, fm
    return (a, fa) if fa >= fb else (b, fb)


@numba.njit(cache=True, error_model="numpy")
def _crossing(mode, outside, level, R, sa, sb, da, db):
    """A point beyond which ln f < level, between the mode (ln f ≥ level) and ``outside``
    (ln f < level), to 1e-3 of its distance from the mode (an outer bound is enough).

    Newton steps on ln f − level from the outside stay outside (the tangent of a concave
    function lies above it), so each is an outer bound; a bisection step where a Newton
    step cannot be taken (an infinite slope at a chord's end) or would not move far."""
    inside = mode
    for _ in range(400):
        if abs(outside - inside) <= 1e-3 * abs(outside - mode):
            break
        value, slope = _log_f_slope(outside, R, sa, sb, da, db)
        step = (value - level) / slope if (math.isfinite(value) and math.isfinite(slope) and slope != 0.0) else 0.0
        target = outside - step
        if (inside < target < outside or outside < target < inside) and abs(step) >= 1e-3 * abs(outside - mode):
            outside = target
            continue
        if abs(step) < 1e-3 * abs(outside - mode) and step != 0.0:
            break
        mid = 0.5 * (inside + outside)
        if mid == inside or mid == outside:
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
    offset = peak + math.log(sa) + LOG_SQRT_2PI
    direct = peak >= DIRECT_FROM
    if -R < t_lo and t_hi < R:
        # a Gaussian of scale σ drops by DROP within √(2 DROP) σ of its mode
        sigma = (t_hi - t_lo) / (2.0 * math.sqrt(2.0 * DROP))
        coarse = _hermite(t_mode, sigma, offset, direct, 0, 20, R, sa, sb, da, db)
        fine = _hermite(t_mode, sigma, offset, direct, 20, 52, R, sa, sb, da, db)
        if abs(fine - coarse) <= HERMITE_RTOL * fine:
            return math.exp(peak) * fine, True
    # f is monotone in t on each side of the mode, so each side is one smooth panel
    # a panel within its own length of a chord's end is taken in s
    low_end = R - max(abs(t_lo), abs(t_mode)) < t_mode - t_lo
    high_end = R - max(abs(t_mode), abs(t_hi)) < t_hi - t_mode
    tolerance = max(LEGENDRE_RTOL, LEGENDRE_NOISE * R / sa)
    lower = _panel(t_lo, t_mode, low_end, _GL_START[0], _GL_START[1], R, sa, sb, da, db, offset, direct)
    upper = _panel(t_mode, t_hi, high_end, _GL_START[0], _GL_START[1], R, sa, sb, da, db, offset, direct)
    for k in range(1, _GL_START.shape[0] - 1):
        finer_lower = _panel(t_lo, t_mode, low_end, _GL_START[k], _GL_START[k + 1], R, sa, sb, da, db, offset, direct)
        finer_upper = _panel(t_mode, t_hi, high_end, _GL_START[k], _GL_START[k + 1], R, sa, sb, da, db, offset, direct)
        fine = finer_lower + finer_upper
        if abs(finer_lower - lower) + abs(finer_upper - upper) <= tolerance * fine:
            return math.exp(peak) * fine, True
        lower, upper = finer_lower, finer_upper
    breaks = np.array([math.asin(t_lo / R), math.asin(t_mode / R), math.asin(t_hi / R)])
    params = np.array([R, sa, sb, da, db, peak])
    value, _, _, error = adaptive(CHORD, params, breaks, 3, RTOL, 0.0)
    return math.exp(peak) * value, error <= ACCEPT
