"""p of eq. (12) along chords of the minor axis, over the window that holds its mass; compiled.

In the eigenframe of Σ (minor axis a, major axis b) the probability is one integral along
the minor axis with the probability across each chord in closed form,

    p = ∫_{-R}^{R} f(t) dt,   f(t) = φ_a(t) D(h(t)),   h(t) = √(R² − t²),
    D(h) = P(|Y| ≤ h), Y ~ N(d_b, σ_b²).

f is log-concave on (−R, R): φ_a is, and ln D is concave and increasing in h (Prékopa)
while h is concave in t. So its mass sits around one mode, which lies between
clip(d_a, −R, R) and 0 (both factors fall beyond that bracket), and outside the bracket f
falls at least as fast as φ_a; and (ln f)'' ≤ −1/σ_a², since ln φ_a'' = −1/σ_a². The mode
is found from the slope of ln f (which decreases at least at that rate, so that one slope
bounds how far away and how much higher the maximum is), the window's ends by Newton
steps on ln f from outside (each an outer bound, by concavity), starting where that
curvature bound already puts ln f below its maximum less ``DROP`` (mass outside the
window: below e^{−DROP}/(1 − e^{−DROP}) of the total, by concavity). The window is integrated in
t = R sin s, where the integrand is an entire function of s that is even about the chord's
ends s = ±π/2: by the trapezoid rule, halved until three nested rules certify it (it
converges faster than geometrically, as for a Gaussian), and by adaptive Gauss–Kronrod
where they do not. The integrand is formed from error functions where that cannot
underflow, and in logarithms elsewhere, so p keeps its relative accuracy down to the
smallest normal double; a needle-thin belief (σ_a ≪ R) is a narrow window rather than a
spike that fixed nodes step over.

Where the weight φ_a sits well inside the chords (its mean at least ``INTERIOR`` σ_a from
both ends) and D has no cliff near its mean, p = E[D(h(T))], T ~ N(d_a, σ_a²), and two
Gauss–Hermite rules whose weight is φ_a itself take it at once, without the mode and the
window (:func:`interior`, :func:`by_hermite`): 26 evaluations of D, 3.5–4 times faster than
the window's rules on those cases, a quarter of the chord cases of the elongated and
accuracy-domain sets and three quarters of the tracked regime's (2026-12-24).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning.integrands import CHORD, chord_offsets, log_chord_integrand
from papf.planning.normal import LOG_SQRT_2PI, log_chord
from papf.planning.quadrature import EXPECTATION_SPLIT, EXPECTATION_W, EXPECTATION_X, adaptive

# The window holds t where ln f is within DROP of its maximum: the mass outside it is
# below e^{−DROP}/(1 − e^{−DROP}) ≈ 1.3e-14 of the total.
DROP = 32.0
# The window is integrated by the trapezoid rule in s, from ``START_INTERVALS`` intervals,
# halved up to ``MAX_INTERVALS`` (a window of ±8 effective standard deviations is certified
# at 40 intervals; from 8 it took 64, the 16-interval rule's error 2e^{−2π²} being just
# above ``SANITY``): accepted when the extrapolated error is below
# ``TRAPEZOID_RTOL`` (or the integrand's rounding noise, about R/σ_a ulps at each node)
# and the last difference below ``SANITY``; otherwise the adaptive rule decides. The
# tolerance is far below the 1e-9 promised, because q = 1 − p is taken from p up to
# p = ``general.COMPLEMENT_FROM`` (0.99), which multiplies p's error by up to 100.
START_INTERVALS = 20
MAX_INTERVALS = 640
TRAPEZOID_RTOL = 1e-13
SANITY = 1e-9
NOISE = 1e-16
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
# The window's ends are outer bounds within this fraction of their distance from the mode.
CROSSING_RTOL = 0.02
# Beyond REACH σ_a from the mode ln f is below its maximum less DROP (see ``window``); a
# chord's end within END_NEAR σ_a of the mode is taken as the window's end (where D has no
# cliff before it).
REACH = math.sqrt(2.0 * (DROP + MODE_LOSS)) + math.sqrt(2.0 * MODE_LOSS)
END_NEAR = 2.0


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
    za = t_minus_da / sa
    d, short = _across(h, h_minus_db, sb, db)
    if short:
        return math.exp(-0.5 * za * za - offset + log_chord(h, db, sb, h_minus_db))
    return d * math.exp(-0.5 * za * za - offset)


@numba.njit(cache=True, error_model="numpy")
def _across(h, h_minus_db, sb, db):
    """(D, short): D(h) = Φ(u) − Φ(l) from error functions (see :func:`_ratio`), and whether
    the chord is too short against σ_b/|u| for their difference, where ``log_chord`` is to
    be used instead."""
    u = h_minus_db / sb
    v = (h + abs(db)) / sb  # −l
    if u > 0.0:
        return 0.5 * (math.erf(u * _SQRT_HALF) + math.erf(v * _SQRT_HALF)), False
    big = math.erfc(-u * _SQRT_HALF)
    d = 0.5 * (big - math.erfc(v * _SQRT_HALF))
    return d, d < SHORT * big


@numba.njit(cache=True, error_model="numpy")
def _integrand(s, R, sa, sb, da, db, peak, offset, direct):
    """f(t)/f(mode) dt/ds at t = R sin s (dt/ds = h = R cos s); ``peak`` = ln f(mode)."""
    t_minus_da, h, h_minus_db = chord_offsets(s, R, da, db)
    if h <= 0.0:
        return 0.0
    if direct:
        return _ratio(t_minus_da, h, h_minus_db, sa, sb, db, offset) * h
    return math.exp(log_chord_integrand(t_minus_da, h, h_minus_db, sa, sb, db) - peak) * h


@numba.njit(cache=True, error_model="numpy")
def _trapezoid(a, b, tolerance, R, sa, sb, da, db, peak, offset, direct, start, limit):
    """(∫_a^b f/f(mode) dt/ds ds, certified) by the trapezoid rule in s, halving the step
    from ``start`` intervals (a multiple of 4) until the error extrapolated from three nested
    rules is below ``tolerance`` (relative) or ``limit`` intervals are reached.

    The integrand is an entire function of s; at a window's end it has either fallen by
    e^{−DROP} or the end is a chord's end s = ±π/2, about which it is even
    (g(π − s) = g(s)), so that the rule's end corrections vanish there; so the rule
    converges faster than geometrically, as for a Gaussian, and the differences of the
    nested rules measure it (as in :func:`papf.planning.rays._converged`)."""
    n = start
    step = (b - a) / n
    ends = 0.5 * (_integrand(a, R, sa, sb, da, db, peak, offset, direct)
                  + _integrand(b, R, sa, sb, da, db, peak, offset, direct))
    total = coarse = coarser = ends
    for k in range(1, n):
        value = _integrand(a + k * step, R, sa, sb, da, db, peak, offset, direct)
        total += value
        if k % 2 == 0:
            coarse += value
            if k % 4 == 0:
                coarser += value
    t0, t1, t2 = coarser * 4.0 * step, coarse * 2.0 * step, total * step
    while True:
        d1, d2 = abs(t1 - t0), abs(t2 - t1)
        if d2 <= SANITY * t2:
            if d2 >= d1:
                if d2 <= tolerance * t2:
                    return t2, True
            elif d2 * (d2 / d1) ** 2 <= tolerance * t2:
                return t2, True
        if 2 * n > limit:
            return t2, False
        extra = 0.0
        for k in range(n):
            extra += _integrand(a + (k + 0.5) * step, R, sa, sb, da, db, peak, offset, direct)
        n *= 2
        step *= 0.5
        t0, t1, t2 = t1, t2, 0.5 * t2 + extra * step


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
def bracket_step(k, a, b, ga, gb):
    """The next point of a search for the zero of a decreasing slope bracketed by [a, b]
    (slopes ga > 0 > gb): false position, kept off the bracket's ends, on even steps k and
    where both slopes are finite; bisection otherwise."""
    if k % 2 == 0 and math.isfinite(ga) and math.isfinite(gb):
        return min(max(a + (b - a) * ga / (ga - gb), a + 0.01 * (b - a)), b - 0.01 * (b - a))
    return 0.5 * (a + b)


@numba.njit(cache=True, error_model="numpy")
def _mode(lo, hi, R, sa, sb, da, db):
    """(t, ln f(t)) near the maximum of the log-concave ln f over [lo, hi]: within
    ``MODE_LOSS`` of it in ln f.

    ln f = ln φ_a + ln D(h(t)) with ln D(h(t)) concave, so (ln f)'' ≤ −1/σ_a² everywhere:
    from a point of slope g the maximum is at most g²σ_a²/2 higher (``flat``) and lies
    within g σ_a² of it. The search starts at clip(d_a, −R, R), the end of the bracket
    where φ_a peaks, takes that step to the bracket's other side, and shrinks the bracket
    (false position and bisection in turn) until a point is flat or the tangents at the
    bracket's ends, which bound the concave ln f from above, cross within ``MODE_LOSS``
    of the better end."""
    flat = math.sqrt(2.0 * MODE_LOSS) / sa
    t = min(max(da, -R), R)
    f, g = _log_f_slope(t, R, sa, sb, da, db)
    if hi <= lo or (t == lo and g <= 0.0) or (t == hi and g >= 0.0) or abs(g) <= flat:
        return t, f
    if g > 0.0:  # t = lo: the maximum lies in [t, t + g σ_a²]
        a, fa, ga = t, f, g
        b = min(hi, t + g * sa * sa) if math.isfinite(g) else hi
        fb, gb = _log_f_slope(b, R, sa, sb, da, db)
        if gb >= 0.0 or abs(gb) <= flat:
            return b, fb
    else:
        b, fb, gb = t, f, g
        a = max(lo, t + g * sa * sa) if math.isfinite(g) else lo
        fa, ga = _log_f_slope(a, R, sa, sb, da, db)
        if ga <= 0.0 or abs(ga) <= flat:
            return a, fa
    for k in range(200):
        if max(ga, -gb) * (b - a) <= MODE_LOSS:
            break
        if math.isfinite(ga) and math.isfinite(gb) and math.isfinite(fa) and math.isfinite(fb):
            x = (fb - fa + ga * a - gb * b) / (ga - gb)  # where the tangents cross
            if fa + ga * (x - a) - max(fa, fb) <= MODE_LOSS:
                break
        mid = bracket_step(k, a, b, ga, gb)
        if not (a < mid < b):
            break
        fm, gm = _log_f_slope(mid, R, sa, sb, da, db)
        if abs(gm) <= flat:
            return mid, fm
        if gm > 0.0:
            a, fa, ga = mid, fm, gm
        else:
            b, fb, gb = mid, fm, gm
    return (a, fa) if fa >= fb else (b, fb)


@numba.njit(cache=True, error_model="numpy")
def _window_end(mode, start, level, R, sa, sb, da, db):
    """The window's end on the side of ``start``: ``start`` itself if ln f(start) ≥ level
    (``start`` is an outer bound by :func:`window`'s bounds), else a point between the mode
    (ln f ≥ level) and ``start`` beyond which ln f < level, within ``CROSSING_RTOL`` of
    its distance from the mode (an outer bound is enough).

    Newton steps on ln f − level from the outside stay outside (the tangent of a concave
    function lies above it), so each is an outer bound; a bisection step where a Newton
    step cannot be taken (an infinite slope at a chord's end)."""
    value, slope = _log_f_slope(start, R, sa, sb, da, db)
    if value >= level:
        return start
    inside, outside = mode, start
    for _ in range(400):
        if abs(outside - inside) <= CROSSING_RTOL * abs(outside - mode):
            break
        if math.isfinite(value) and math.isfinite(slope) and slope != 0.0:
            step = (value - level) / slope
            if abs(step) < CROSSING_RTOL * abs(outside - mode):
                break
            target = outside - step
            if inside < target < outside or outside < target < inside:
                outside = target
                value, slope = _log_f_slope(outside, R, sa, sb, da, db)
                continue
        mid = 0.5 * (inside + outside)
        if mid == inside or mid == outside:
            break
        mid_value, mid_slope = _log_f_slope(mid, R, sa, sb, da, db)
        if mid_value >= level:
            inside = mid
        else:
            outside, value, slope = mid, mid_value, mid_slope
    return outside


@numba.njit(cache=True, error_model="numpy")
def bracket(R, da):
    """[lo, hi], between clip(d_a, −R, R) and 0: where the mode of f lies."""
    c = min(max(da, -R), R)
    return min(c, 0.0), max(c, 0.0)


@numba.njit(cache=True, error_model="numpy")
def window(t_mode, peak, lo, hi, R, sa, sb, da, db):
    """(t_lo, t_hi): outer bounds of where ln f is within ``DROP`` of ``peak`` = ln f(t_mode),
    on each side of the mode.

    The search on each side starts from an outer bound: f falls at least as fast as φ_a
    beyond the bracket, and by the curvature bound of :func:`_mode` (the true maximum within
    ``MODE_LOSS`` of ``peak`` and within √(2 MODE_LOSS) σ_a of ``t_mode``), ln f is below
    ``peak − DROP`` farther than ``REACH`` σ_a from ``t_mode``. A chord's end within
    ``END_NEAR`` σ_a of the mode is the window's end as it is (the integrand is even about
    it, so the rule loses nothing by reaching it) where |d_b| ≤ √(2 DROP) σ_b: then ln D
    falls by DROP only as h → 0, so that the window would end there anyway. Beyond that,
    D has a cliff at h = |d_b| before the chord's end, and the window stops short of it."""
    level = peak - DROP
    beyond = (math.sqrt(2.0 * DROP) + 1.0) * sa  # f falls at least as fast as φ_a beyond the bracket
    reach = REACH * sa
    up = min(R, hi + beyond, t_mode + reach)
    down = max(-R, lo - beyond, t_mode - reach)
    smooth_end = abs(db) <= math.sqrt(2.0 * DROP) * sb
    if up == R and R - t_mode <= END_NEAR * sa and smooth_end:
        t_hi = R
    else:
        t_hi = _window_end(t_mode, up, level, R, sa, sb, da, db)
    if down == -R and t_mode + R <= END_NEAR * sa and smooth_end:
        t_lo = -R
    else:
        t_lo = _window_end(t_mode, down, level, R, sa, sb, da, db)
    return t_lo, t_hi


@numba.njit(cache=True, error_model="numpy")
def window_rule(t_lo, t_hi, peak, R, sa, sb, da, db, start, limit):
    """(∫ f/f(mode) over the window [t_lo, t_hi], certified) by the nested trapezoid rule in
    s from ``start`` to ``limit`` intervals; ``peak`` = ln f(mode)."""
    offset = peak + math.log(sa) + LOG_SQRT_2PI
    s_lo, s_hi = math.asin(t_lo / R), math.asin(t_hi / R)
    tolerance = max(TRAPEZOID_RTOL, NOISE * R / sa)
    return _trapezoid(s_lo, s_hi, tolerance, R, sa, sb, da, db, peak, offset, peak >= DIRECT_FROM, start, limit)


@numba.njit(cache=True, error_model="numpy")
def by_trapezoid(R, sa, sb, da, db):
    """(p, certified, t_mode, t_lo, t_hi, ln f(mode)) by the nested trapezoid rule on the
    window; p is exactly 0, certified, where even 2R max f underflows."""
    lo, hi = bracket(R, da)
    t_mode, peak = _mode(lo, hi, R, sa, sb, da, db)
    if peak + MODE_LOSS + math.log(2.0 * R) < -746.0:  # p ≤ 2R max f is below the smallest double
        return 0.0, True, t_mode, t_mode, t_mode, peak
    t_lo, t_hi = window(t_mode, peak, lo, hi, R, sa, sb, da, db)
    value, ok = window_rule(t_lo, t_hi, peak, R, sa, sb, da, db, START_INTERVALS, MAX_INTERVALS)
    return math.exp(peak) * value, ok, t_mode, t_lo, t_hi, peak


# A chord's weight φ_a whose mean is at least INTERIOR σ_a inside both chord ends (where
# it has fallen by e^{−40}, below 2·10⁻¹⁹ of its mass beyond them) is an interior case:
# see :func:`interior` and :func:`by_hermite`.
INTERIOR = 9.0


@numba.njit(cache=True, error_model="numpy")
def chord_mass(t, R, sb, db):
    """D(h(t)) = P(|Y| ≤ h(t)), Y ~ N(d_b, σ_b²), for |t| < R: from error functions as in
    :func:`_ratio` (a sum of two erf where the chord holds the mean's projection, else a
    difference of two erfc), by ``log_chord`` where that difference would lose digits."""
    h = math.sqrt((R - t) * (R + t))
    adb = abs(db)
    h_minus_db = ((R - adb) * (R + adb) - t * t) / (h + adb)
    d, short = _across(h, h_minus_db, sb, db)
    return math.exp(log_chord(h, db, sb, h_minus_db)) if short else d


@numba.njit(cache=True, error_model="numpy")
def interior(R, sa, sb, da, db):
    """Whether p = E[D(h(T))], T ~ N(d_a, σ_a²), is left to :func:`by_hermite`: the mean at
    least ``INTERIOR`` σ_a inside both chord ends, so that h(t) = √(R² − t²), whose branch
    points are the ends, is analytic well beyond the rules' outermost nodes (6.6 σ_a), and
    no cliff of D near the mean: D falls from about 1 to about 0 where h passes |d_b|, at
    t = ±√(R² − d_b²), across about σ_b |d_b|/√(R² − d_b²) in t; nested rules of a few
    dozen nodes can agree without resolving a fall sharper than σ_a (the trapezoid rule
    did, tests/test_collision_accuracy.py's chord cut short by a cliff), so such a fall
    within ``INTERIOR`` σ_a of the mean is left to the window's rules."""
    if R - abs(da) < INTERIOR * sa:
        return False
    adb = abs(db)
    if adb >= R:  # h < |d_b| on every chord: D has no cliff
        return True
    cut = math.sqrt((R - adb) * (R + adb))
    if min(abs(cut - da), abs(cut + da)) >= INTERIOR * sa:
        return True
    return sb * adb >= sa * cut


@numba.njit(cache=True, error_model="numpy")
def by_hermite(R, sa, sb, da, db):
    """(p, agreed, difference) for an :func:`interior` case: p = ∫ φ_a(t) D(h(t)) dt = E[D(h(T))] up to
    the weight's mass beyond the chord's ends, where D vanishes, by probabilists'
    Gauss–Hermite rules of 10 and 16 nodes centred on d_a with scale σ_a (the chord's
    Gaussian is their weight, so D alone is sampled: 26 evaluations, no mode or window to
    find). Agreed when they agree within the trapezoid rule's tolerance (1e-13, or the
    integrand's rounding noise of R/σ_a ulps) and p is a normal double well above
    underflow; the 16-node value is returned, with the two rules' difference (the 10-node
    rule's error, an estimate of the 16-node value's that exceeds it where the rules
    converge). A D that varies by orders of magnitude
    across the weight (the mean's projection outside the chords) is far from any
    polynomial there, and the rules then disagree."""
    tolerance = max(TRAPEZOID_RTOL, NOISE * R / sa)
    low = 0.0
    for i in range(EXPECTATION_SPLIT):
        low += EXPECTATION_W[i] * chord_mass(da + sa * EXPECTATION_X[i], R, sb, db)
    high = 0.0
    for i in range(EXPECTATION_SPLIT, EXPECTATION_X.shape[0]):
        high += EXPECTATION_W[i] * chord_mass(da + sa * EXPECTATION_X[i], R, sb, db)
    return high, high >= 1e-290 and abs(high - low) <= tolerance * high, abs(high - low)


@numba.njit(cache=True, error_model="numpy")
def interior_by_hermite(R, sa, sb, da, db):
    """:func:`by_hermite`'s (p, agreed, difference) where the case is :func:`interior`;
    (nan, False, inf) where it is not: the one place that decides whether those rules may
    take a case (the chord rule here, q from the chords and the ray rule's mean inside in
    :mod:`papf.planning.general`)."""
    if not interior(R, sa, sb, da, db):
        return math.nan, False, math.inf
    return by_hermite(R, sa, sb, da, db)


@numba.njit(cache=True, error_model="numpy")
def probability(R, sa, sb, da, db):
    """(p, converged) in the eigenframe: minor/major standard deviations sa ≤ sb and the
    offsets da, db of the mean along them (lengths of order 1). An :func:`interior` case
    by :func:`by_hermite` where its rules agree; otherwise, or where they do not, by the
    nested trapezoid rule on the window (:func:`by_trapezoid`), and by the adaptive rule
    where that does not certify."""
    p, ok, _ = probability_and_difference(R, sa, sb, da, db)
    return p, ok


@numba.njit(cache=True, error_model="numpy")
def probability_and_difference(R, sa, sb, da, db):
    """(p, converged, difference) of :func:`probability`: ``difference`` is the Gauss–Hermite
    rules' (:func:`by_hermite`) where they took the case, inf where the window's rules did."""
    p, agreed, difference = interior_by_hermite(R, sa, sb, da, db)
    if agreed:
        return p, True, difference
    p, ok, t_mode, t_lo, t_hi, peak = by_trapezoid(R, sa, sb, da, db)
    if not ok:
        p, ok = adaptive_on_window(t_mode, t_lo, t_hi, peak, R, sa, sb, da, db)
    return p, ok, math.inf


@numba.njit(cache=True, error_model="numpy")
def adaptive_on_window(t_mode, t_lo, t_hi, peak, R, sa, sb, da, db):
    """(p, converged) by adaptive Gauss–Kronrod on the window, split at the mode: where the
    trapezoid rule does not certify."""
    breaks = np.array([math.asin(t_lo / R), math.asin(t_mode / R), math.asin(t_hi / R)])
    params = np.array([R, sa, sb, da, db, peak])
    value, _, _, error = adaptive(CHORD, params, breaks, 3, RTOL, 0.0)
    return math.exp(peak) * value, error <= ACCEPT
