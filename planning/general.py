"""eq. (12) and its gradient wherever the fast ray rule does not certify itself; compiled.

Each case goes, in order, to the first of these that applies:

1. **far field**: the boundary is more than √(2·750) σ_major from the mean, so the mass
   on its far side is below e^{−750}, under half the smallest double, and p is exactly
   0 (or 1);
2. **outside the certified domain**: (|μ| + R)/σ_minor > ``MAX_SPAN``. There the
   rounding of μ and R themselves (one ulp of R is R/σ_minor ulps of σ_minor) moves p by
   more than 1e−9 relative near the circle's edge; the case is flagged and the caller
   raises a ValueError naming the limit;
3. **small disk**: R²(|Σ⁻¹μ|² + tr Σ⁻¹) ≤ 1e−5, where the second-order expansion
   p = πR² N(0; μ, Σ) (1 + R²(|Σ⁻¹μ|² − tr Σ⁻¹)/8) is exact to ~1e−11 relative, in
   logarithms (R down to 1e−300 σ);
4. otherwise p along minor-axis chords (:mod:`papf.planning.chords`) and, when p > 0.99 (the
   mean is then inside the disk), q = 1 − p around the circle (:mod:`papf.planning.contour`),
   or from the chords' Gauss–Hermite value where its error estimate is within 10⁻¹⁰ of q
   (:func:`complement_from_chords`);
   where a bound already puts q below 0.0099 (:func:`complement_bound`), q alone, without
   the chord integral whose value would be discarded; the gradient around the circle,
   but where the mean is at the disk's centre: there p(c + δ) = p(c − δ), so ∇p = 0
   exactly (around the circle its two components are sums that cancel to rounding noise,
   which no rule certifies against their near-zero scale: 100–160 µs a case in the
   adaptive rule for a near-round belief 30 σ inside a disk).

Lengths are first divided by a power of two near σ_major (:mod:`papf.planning.eigenframe`),
so no product over- or underflows whatever the units, and the determinant is formed
without cancellation, so condition numbers to 10¹² are handled.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning import chords, contour
from papf.planning.eigenframe import frame, power_of_two_scale

# (|μ| + R)/σ_minor beyond which accuracy is not certified (see the module docstring).
MAX_SPAN = 1e5
FAR_EXPONENT = 750.0
SMALL_DISK = 1e-5
# Above this p, q is integrated directly instead of taken as 1 − p.
COMPLEMENT_FROM = 0.99
# Where :func:`complement_bound` puts q below this, p > COMPLEMENT_FROM whatever the chord
# rule's error (10⁻⁹ relative), so the chord rule would only have sent the case on to q:
# q is integrated at once, without first integrating p only to discard it.
SURELY_INSIDE_Q = 0.0099
# The far-field part of that bound alone: with the mean inside the disk and the boundary
# at least √(2·SURELY_INSIDE) σ_major from it, q ≤ e^{−SURELY_INSIDE} = 0.005 (the rule of
# 2026-12-18, which the bound's far field includes; the tests name that set by it).
SURELY_INSIDE = math.log(200.0)
# Where p > COMPLEMENT_FROM, q = 1 − p is taken from the chord rule's Gauss–Hermite value
# when their error estimate is within this of q, a tenth of the accuracy promised
# (:func:`complement_from_chords`); around the circle otherwise.
COMPLEMENT_RTOL = 1e-10

OK, OUTSIDE_DOMAIN, NOT_CONVERGED = 0, 1, 2


@numba.njit(cache=True, error_model="numpy")
def _scaled_frame(mx, my, sxx, sxy, syy, R):
    """Lengths divided by 2^k (exact), then the eigenframe; also the boundary's distance
    from the mean (> 0: the mean is outside), in the scaled units."""
    k = power_of_two_scale(sxx, syy)
    sa, sb, uax, uay, da, db, gap, _ = frame(math.ldexp(mx, -k), math.ldexp(my, -k), math.ldexp(sxx, -2 * k),
                                             math.ldexp(sxy, -2 * k), math.ldexp(syy, -2 * k))
    R = math.ldexp(R, -k)
    edge = math.ldexp(math.hypot(mx, my), -k) - R
    return k, R, sa, sb, uax, uay, da, db, gap, edge


@numba.njit(cache=True, error_model="numpy")
def _small_disk(R, sa, sb, da, db):
    """(ln(πR² N(0; μ, Σ)), correction factor 1 + c, and the terms of its gradient)
    when the disk is small against Σ; None-like (−inf marker) otherwise."""
    trace = 1.0 / (sa * sa) + 1.0 / (sb * sb)
    ga, gb = da / (sa * sa), db / (sb * sb)  # Σ⁻¹μ
    g2 = ga * ga + gb * gb
    RR = R * R
    return RR * (g2 + trace) <= SMALL_DISK, RR, ga, gb, g2, trace


@numba.njit(cache=True, error_model="numpy")
def _log_base(R, sa, sb, da, db):
    """ln(πR² N(0; μ, Σ)) = 2 ln R − ln 2 − ln σ_a − ln σ_b − F(0)/2."""
    return 2.0 * math.log(R) - math.log(2.0) - math.log(sa) - math.log(sb) - 0.5 * ((da / sa) ** 2 + (db / sb) ** 2)


@numba.njit(cache=True, error_model="numpy")
def _tails(w, d, s):
    """P(|x| > w) for x ~ N(d, s²), w ≥ 0."""
    return 0.5 * (math.erfc((w - d) / (math.sqrt(2.0) * s)) + math.erfc((w + d) / (math.sqrt(2.0) * s)))


@numba.njit(cache=True, error_model="numpy")
def complement_bound(R, sa, sb, da, db, edge):
    """An upper bound on q for a mean inside the disk (``edge`` < 0, the boundary −edge
    from it), in the eigenframe: the smaller of the far-field bound e^{−edge²/(2σ_b²)} and
    the mass outside a rectangle inscribed in the disk, [−w_a, w_a] × [−w_b, w_b] with
    w_a = |d_a| + 8σ_a and w_b = √(R² − w_a²), which is at most P(|x_a| > w_a) + P(|x_b| >
    w_b). For an elongated belief the second is about the mass beyond the circle along its
    major axis, where the first is e^{−ρ²/2} at ρ standard deviations: at 2.9 σ_major, 0.004
    against 0.015."""
    far = math.exp(-0.5 * (edge / sb) ** 2)
    wa = abs(da) + 8.0 * sa
    if not wa < R:
        return far
    wb = math.sqrt((R - wa) * (R + wa))
    return min(far, _tails(wa, da, sa) + _tails(wb, db, sb))


@numba.njit(cache=True, error_model="numpy")
def q_only(R, sa, sb, da, db, edge):
    """Whether only q is needed: the mean inside the disk and :func:`complement_bound`
    below ``SURELY_INSIDE_Q``, so that p > ``COMPLEMENT_FROM`` whatever the chord rule says."""
    return edge < 0.0 and complement_bound(R, sa, sb, da, db, edge) <= SURELY_INSIDE_Q


@numba.njit(cache=True, error_model="numpy")
def complement_from_chords(R, sa, sb, da, db):
    """(p, certified): p by the chord rule's Gauss–Hermite rules (:func:`papf.planning.chords.by_hermite`)
    where q = 1 − p keeps ``COMPLEMENT_RTOL`` of relative accuracy: an interior case whose
    rules agree, p > ``COMPLEMENT_FROM``, and their difference (the 10-node rule's error,
    which bounds the 16-node value's where they converge), or the integrand's rounding noise
    of R/σ_a ulps of p if larger, within ``COMPLEMENT_RTOL`` of 1 − p. (1 − p itself is
    exact: p > 1/2.) An elongated belief well inside the disk, its circle 2–3 σ_major away
    along its major axis, is such a case with q from about 10⁻⁴ to 10⁻²: 26 evaluations of
    error functions where the circle takes its critical points, windows and two rules."""
    p, agreed, difference = chords.interior_by_hermite(R, sa, sb, da, db)
    return p, agreed and complement_certified(p, difference, R, sa)


@numba.njit(cache=True, error_model="numpy")
def interior_probability(mx, my, sxx, sxy, syy, R):
    """(p, taken) of one validated case by the chord rule's Gauss–Hermite rules alone
    (:func:`papf.planning.chords.by_hermite`): taken where the case is :func:`chords.interior`
    (the mean at least ``chords.INTERIOR`` σ_minor inside both chord ends, no cliff of D near
    it) and the two rules agree, to the chord rule's 1e-13. The ray rule asks for it for an
    elongated belief whose mean is inside the disk (:data:`papf.planning.rays.HERMITE_CONDITION`),
    where its own periodic rule needs 130 to 290 nodes on average and these rules 26
    evaluations of D."""
    k, R, sa, sb, uax, uay, da, db, gap, edge = _scaled_frame(mx, my, sxx, sxy, syy, R)
    p, agreed, _ = chords.interior_by_hermite(R, sa, sb, da, db)
    return p, agreed


@numba.njit(cache=True, error_model="numpy")
def complement_certified(p, difference, R, sa):
    """Whether q = 1 − p keeps ``COMPLEMENT_RTOL`` given the Gauss–Hermite rules' difference
    (inf where they did not take p): see :func:`complement_from_chords`."""
    error = max(difference, chords.NOISE * (R / sa) * p)
    return p > COMPLEMENT_FROM and error <= COMPLEMENT_RTOL * (1.0 - p)


@numba.njit(cache=True, error_model="numpy")
def probability_case(mx, my, sxx, sxy, syy, R):
    """(p, q, status) of one validated case."""
    k, R, sa, sb, uax, uay, da, db, gap, edge = _scaled_frame(mx, my, sxx, sxy, syy, R)
    if edge * edge > 2.0 * sb * sb * FAR_EXPONENT:  # the far side's mass is below e^-750
        return (0.0, 1.0, OK) if edge > 0.0 else (1.0, 0.0, OK)
    if (math.hypot(da, db) + R) > MAX_SPAN * sa:
        return math.nan, math.nan, OUTSIDE_DOMAIN
    small, RR, ga, gb, g2, trace = _small_disk(R, sa, sb, da, db)
    if small:
        p = math.exp(_log_base(R, sa, sb, da, db)) * (1.0 + RR * (g2 - trace) / 8.0)
        return p, 1.0 - p, OK
    bound = complement_bound(R, sa, sb, da, db, edge) if edge < 0.0 else math.inf
    surely_inside = bound <= SURELY_INSIDE_Q  # q_only
    if not surely_inside:
        p, ok, difference = chords.probability_and_difference(R, sa, sb, da, db)
    if surely_inside or p > COMPLEMENT_FROM:
        if not surely_inside:  # the chords' value is at hand, and their difference
            p_chords, by_chords = p, ok and complement_certified(p, difference, R, sa)
        elif COMPLEMENT_RTOL * bound >= chords.NOISE * (R / sa) * COMPLEMENT_FROM:
            p_chords, by_chords = complement_from_chords(R, sa, sb, da, db)
        else:  # their error estimate is at least their rounding noise, R/σ_a ulps of p: a q
            # bounded below it over COMPLEMENT_RTOL cannot be certified by them
            p_chords, by_chords = math.nan, False
        if by_chords:
            p, q, ok = p_chords, 1.0 - p_chords, True
        else:
            q, ok = contour.complement(R, sa, sb, da, db, gap)
            p = 1.0 - q
    else:
        q = 1.0 - p
    if not (ok and math.isfinite(p) and math.isfinite(q)):  # never a silent NaN
        return math.nan, math.nan, NOT_CONVERGED
    return min(max(p, 0.0), 1.0), min(max(q, 0.0), 1.0), OK


@numba.njit(cache=True, error_model="numpy")
def gradient_case(mx, my, sxx, sxy, syy, R):
    """(∂p/∂x, ∂p/∂y, status) of ∇_p p for one validated case."""
    k, R, sa, sb, uax, uay, da, db, gap, edge = _scaled_frame(mx, my, sxx, sxy, syy, R)
    # |∇p| ≤ R/√|Σ| e^{−edge²/(2λ_max)} (in the caller's units: times 2^−k)
    bound = math.log(R) - math.log(sa) - math.log(sb) - k * math.log(2.0)
    if edge * edge > 2.0 * sb * sb * (FAR_EXPONENT + max(0.0, bound)):
        return 0.0, 0.0, OK
    if (math.hypot(da, db) + R) > MAX_SPAN * sa:
        return math.nan, math.nan, OUTSIDE_DOMAIN
    if da == 0.0 and db == 0.0:  # the mean at the disk's centre: p is even in its offset
        return 0.0, 0.0, OK
    small, RR, ga, gb, g2, trace = _small_disk(R, sa, sb, da, db)
    if small:
        base = math.exp(_log_base(R, sa, sb, da, db))
        corr = 1.0 + RR * (g2 - trace) / 8.0
        # ∇_p p = −∂p/∂μ: p Σ⁻¹μ less the derivative of the correction, πR²N R²Σ⁻¹(Σ⁻¹μ)/4
        grad_a = base * (corr * ga - RR * ga / (4.0 * sa * sa))
        grad_b = base * (corr * gb - RR * gb / (4.0 * sb * sb))
        ok = True
    else:
        grad_a, grad_b, ok = contour.gradient(R, sa, sb, da, db, gap)
    # back to the (x, y) frame; the major axis is (ua_y, −ua_x); undo the length scale
    gx = math.ldexp(grad_a * uax + grad_b * uay, -k)
    gy = math.ldexp(grad_a * uay - grad_b * uax, -k)
    if not (ok and math.isfinite(gx) and math.isfinite(gy)):  # never a silent NaN
        return math.nan, math.nan, NOT_CONVERGED
    return gx, gy, OK


@numba.njit(cache=True, error_model="numpy")
def probability(mu, cov, radius, complement, rows, out, status):
    """p (or q) of the cases ``rows`` of a flat validated batch into ``out``/``status``."""
    for j in range(rows.shape[0]):
        i = rows[j]
        p, q, code = probability_case(mu[i, 0], mu[i, 1], cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 1], radius[i])
        out[i] = q if complement else p
        status[i] = code


@numba.njit(cache=True, error_model="numpy")
def gradient(mu, cov, radius, rows, out, status):
    """∇_p p of the cases ``rows`` of a flat validated batch into ``out`` (n, 2)."""
    for j in range(rows.shape[0]):
        i = rows[j]
        gx, gy, code = gradient_case(mu[i, 0], mu[i, 1], cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 1], radius[i])
        out[i, 0] = gx
        out[i, 1] = gy
        status[i] = code


def probability_of_all(mu, cov, radius, complement=False):
    """p (or q) of every case of a flat validated batch by this method alone (NaN outside
    the certified domain): what the fast path is checked against."""
    n = radius.shape[0]
    out, status = np.empty(n), np.zeros(n, dtype=np.int8)
    probability(mu, cov, radius, complement, np.arange(n), out, status)
    out[status != OK] = np.nan
    return out


def gradient_of_all(mu, cov, radius):
    """∇_p p of every case of a flat validated batch by this method alone (NaN outside
    the certified domain)."""
    n = radius.shape[0]
    out, status = np.empty((n, 2)), np.zeros(n, dtype=np.int8)
    gradient(mu, cov, radius, np.arange(n), out, status)
    out[status != OK] = np.nan
    return out
