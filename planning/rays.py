"""Compiled fast path for eq. (12) and its gradient: rays from the obstacle mean.

Along a ray μ_δ + r e from the obstacle mean the density is exp(−k r²/2)/(2π√|Σ|) with
k = eᵀΣ⁻¹e, so the radial part of eq. (12) between the ray's entry and exit radii
r₁ < r₂ is closed form, (e^{−k r₁²/2} − e^{−k r₂²/2})/k: one exp and one expm1 per node,
no error function. What is left is an integral over the ray's angle:

* mean outside the disk (``_cone``): the rays that meet the disk form a cone. The ray at
  angle α from the direction to the disk centre passes it at distance m sin α = R sin φ;
  in φ the entry/exit radii are m cos α ∓ R cos φ and dα/dφ = R cos φ/(m cos α). The
  integrand vanishes like cos²φ at the tangent rays φ = ±π/2, and its analytic
  continuation obeys f(π − φ) = f(φ) (r₁ and r₂ swap roles), so it is half of a periodic
  analytic integral;
* mean inside the disk (``_disk``): every ray leaves once, at r₂; periodic in angle. For
  p (not q) of a belief elongated beyond ``HERMITE_CONDITION``, the chord rule's
  Gauss–Hermite rules are tried first (:func:`papf.planning.general.interior_probability`),
  which take a mean well inside the chords at a fraction of this rule's nodes there.

Periodic analytic integrands make the trapezoid rule converge geometrically, and the rules
with half and a quarter of the nodes (nested, so free) measure the rate: a case is
accepted when the extrapolated error is below ``RTOL`` of the value or ``P_FLOOR`` of p
(see ``_converged``). The rules are tried up to condition number ``MAX_CONDITION``, and
the cone up to ``MAX_CONE_CONDITION`` where R ≤ ``MAX_CONE_RATIO`` σ_minor; a mean outside
whose strip bound (:func:`_strip_exponent`) puts p below half the smallest double gives 0.
Cases the rule does not certify within ``MAX_NODES`` are flagged, and the caller computes
them by the general chord method. The gradient is the boundary integral
∇_p p = R ∮ N(R u(θ); μ_δ, Σ) u(θ) dθ, an entire periodic integrand, by the same rule.

The per-node work is a few flops, so the kernels are compiled with numba: the planner
calls them once per step for a handful of obstacles, where NumPy's per-call overhead
would cost more than the arithmetic.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning import general

# Largest condition number of Σ for which the ray rules are tried; beyond it the
# integrand can be a needle in angle that a coarse rule might step over.
MAX_CONDITION = 50.0
# With the mean outside the disk (the cone), condition numbers up to MAX_CONE_CONDITION
# where R ≤ MAX_CONE_RATIO σ_minor (2026-12-24): there the needle, the rays along the
# major axis, is at least about σ_minor/R ≥ 1/20 of the cone across, which the 32-node
# rule already samples; on 10⁶ such cases (tests/references.py ``cone_cases``: the mean
# from 10⁻⁶ σ_minor to 30 σ_major outside, 40 % of them with the major axis pointing at
# the disk) every one is certified, within 2.3·10⁻¹² of the chord rule where p ≥ 10⁻¹²
# (benchmarks/collision_probability.py, "ray rule, needles"; the test samples 20,000).
# Beyond 10³ the determinant formed here, sxx·syy − sxy², loses more than 10⁻¹³ to
# cancellation; beyond 20 σ_minor the cone alone certifies 31 % of those cases, the rest
# exhausting the rule (256 intervals) before the general method takes them.
MAX_CONE_CONDITION = 1e3
MAX_CONE_RATIO = 20.0
# Largest R/σ_minor for the ray rules of p, and for the circle rule of ∇p: beyond them the
# mass sits on an arc or in a cone narrower than the finest node spacing, and a rule that
# sees nothing at every node would certify a zero.
MAX_RADIUS_RATIO = 200.0
MAX_CIRCLE_RATIO = 20.0
# Smallest R/σ_minor for the ray rules, and the range of λ_max in which no product of the
# kernels over- or underflows; everything else goes to the general method, which rescales.
MIN_RADIUS_RATIO = 1e-3
MIN_SCALE, MAX_SCALE = 1e-100, 1e100
# Accept a trapezoid sum when its extrapolated error is below RTOL (relative) and its
# difference from the halved rule below SANITY (see ``_converged``). SANITY was 1e-9 until
# 2026-12-24: a coarse rule that is accurate by luck (its error below the next rule's: the
# aliased Fourier coefficients need not fall monotonically) then passed the next rule off
# as converged with an error of up to 8.6e-10 (1 in about 10⁵ elongated cases; the case is
# in tests/test_collision_accuracy.py); held to 1e-10 the rules go on to where they agree.
RTOL = 1e-11
SANITY = 1e-10
SANITY_CIRCLE = 1e-8  # the gradient is wanted to ~1e-9 only
# Below this a value of the gradient's sums counts as zero for the acceptance test.
ATOL = 1e-22
# The sums of p and q are accepted within RTOL of their value or P_FLOOR absolute, of p
# itself (the floor of the unnormalised sums is P_FLOOR·2π√|Σ|, so the same in any units):
# relative accuracy 1e-9 holds for p from 1e-15 up, and a smaller p is within about 1e-23
# (5e-24 at most on 300,000 elongated cases; the benchmark's "ray rule" rows). Until
# 2026-12-24 the floor was ATOL of the unnormalised sum, 1e-22/(2π√|Σ|) of p in the
# caller's units: with σ of a micrometre in metres a floor of 1.6e-11, so that the same
# belief gave p 1.6 % apart in metres and in micrometres, and below the floor any p could
# be off by its whole size.
P_FLOOR = 1e-24
MAX_NODES = 512
# Exponents are clipped so that underflow never produces subnormal numbers, which are
# slow; e^{-700} ≈ 1e-304 is far below anything reported.
MIN_EXPONENT = -700.0

# Far field: when the circle's boundary is d from the mean, the mass on the far side of it
# is at most exp(−d²/(2λ_max)) (|δ − μ| ≤ σ_max‖z‖ and P(‖z‖ ≥ t) = e^{−t²/2} in 2-D),
# and the gradient at most R/√|Σ| times that. Beyond this exponent the bound is below half
# the smallest positive double, so the correctly rounded value is exactly 0 (or 1): a
# tracker's tight Σ seen from far away needs no integral at all.
FAR_EXPONENT = 750.0

# From this condition number up, p (not q) of a mean inside the disk is first offered to the
# chord rule's Gauss–Hermite rules (:func:`papf.planning.general.interior_probability`):
# 26 evaluations of the chord's error functions, where ``_disk`` needs 130 nodes on average
# at condition 4–10 and 290 at 20–50 (its angular integrand has poles 1/√cond from the
# real axis, where eᵀΣ⁻¹e vanishes); below it ``_disk`` needs about 70, no more than those
# rules cost. q keeps ``_disk``'s direct sum, so that a caller's p and q of one case stay
# two sums of the same rule only below this condition number (p + q = 1 to rounding);
# above it they agree to the rules' 1e-13.
HERMITE_CONDITION = 4.0

_ANGLES = 2.0 * np.pi * np.arange(MAX_NODES) / MAX_NODES
_COS = np.cos(_ANGLES)
_SIN = np.sin(_ANGLES)
_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, fastmath=False)
def _frame(mx, my, sxx, sxy, syy, inside):
    """Σ⁻¹ as a quadratic form in the basis (e0, e0⊥): e0 points from the mean to the
    disk centre (outside) or along μ_δ, to the nearest boundary (inside)."""
    m = math.hypot(mx, my)
    if m > 0.0:
        ex, ey = mx / m, my / m
    else:
        ex, ey = 1.0, 0.0
    if not inside:
        ex, ey = -ex, -ey
    det = sxx * syy - sxy * sxy
    k00 = (syy * ex * ex - 2.0 * sxy * ex * ey + sxx * ey * ey) / det
    k11 = (syy * ey * ey + 2.0 * sxy * ex * ey + sxx * ex * ex) / det
    k01 = ((sxx - syy) * ex * ey + sxy * (ey * ey - ex * ex)) / det
    return m, k00, k01, k11


@numba.njit(cache=True)
def _strip_exponent(R, m, k00, k01):
    """z²/2 of a bound p ≤ e^{−z²/2}/2 for a mean outside the disk, m from its centre
    (``_frame``'s basis), or 0 where the bound says nothing.

    For any unit e, the disk projects onto an interval of half-width R around eᵀc, so
    p ≤ P(eᵀX ≥ eᵀμ + eᵀ(c − μ) − R) = Φ̄(z), z = (eᵀ(c − μ) − R)/√(eᵀΣe). With e along
    Σ⁻¹(c − μ), z = √(dᵀΣ⁻¹d) − R|Σ⁻¹d|/√(dᵀΣ⁻¹d), d = c − μ = m e0: the far field's
    bound seen along the belief's own metric, which for an elongated belief beside the
    disk is far tighter than the σ_major one. Beyond ``FAR_EXPONENT`` p is below half the
    smallest double: exactly 0, where the cone's clipped exponents would leave a value the
    general method had to redo (2026-12-24)."""
    root = math.sqrt(k00)
    z = m * root - R * math.hypot(k00, k01) / root
    return 0.5 * z * z if z > 0.0 else 0.0


@numba.njit(cache=True)
def _cone_value(R, m, k00, k01, k11, sin_phi, cos_phi):
    s = (R / m) * sin_phi
    c = math.sqrt(1.0 - s * s)
    k = k00 * c * c + 2.0 * k01 * c * s + k11 * s * s
    mc = m * c
    root = R * cos_phi
    r1 = (m * m - R * R) / (mc + root)  # r₁ r₂ = m² − R², no cancellation at tangents
    entry = -0.5 * k * r1 * r1
    if entry < MIN_EXPONENT:
        return 0.0
    # e^{−k r₁²/2} − e^{−k r₂²/2}, with r₂² − r₁² = 4 m cos α R cos φ
    return (root / mc) * math.exp(entry) * -math.expm1(-2.0 * k * mc * root) / k


@numba.njit(cache=True)
def _converged(coarser, coarse, fine, scale, sanity, atol):
    """Whether the trapezoid sum ``fine`` (n nodes) is within RTOL·scale of the integral.

    For a geometric rate, err(n) ≈ d₂·(d₂/d₁)² with d₂ = |T_n − T_{n/2}| and
    d₁ = |T_{n/2} − T_{n/4}|; a difference that does not shrink is never accepted, and d₂
    itself must be below ``sanity`` so that a fast start that then stalls (a far, large
    feature resolved before a near, small one) is not extrapolated.
    """
    d1 = abs(coarse - coarser)
    d2 = abs(fine - coarse)
    if d2 > sanity * scale + atol:
        return False
    if d2 >= d1:
        return d2 <= RTOL * scale + atol
    ratio = d2 / d1
    return d2 * ratio * ratio <= RTOL * scale + atol


@numba.njit(cache=True)
def _cone(R, m, k00, k01, k11, atol):
    """∫ over φ in [−π/2, π/2] (without the 1/(2π√|Σ|) factor), and whether certified.

    Node j of the n-interval rule is φ = −π/2 + πj/n; with the 512-point circle table,
    sin φ = −cos(2πj'/512) and cos φ = sin(2πj'/512) for j' = j·256/n.
    """
    n = 32
    stride = (MAX_NODES // 2) // n
    total = coarse = coarser = 0.0
    for j in range(1, n):  # the end points contribute 0
        v = _cone_value(R, m, k00, k01, k11, -_COS[j * stride], _SIN[j * stride])
        total += v
        if j % 2 == 0:
            coarse += v
            if j % 4 == 0:
                coarser += v
    h = math.pi / n
    t0, t1, t2 = coarser * 4.0 * h, coarse * 2.0 * h, total * h
    while True:
        if _converged(t0, t1, t2, abs(t2), SANITY, atol):
            return t2, True
        if 2 * n > MAX_NODES // 2:
            return t2, False
        # the doubled rule's new nodes sit half-way between the old ones
        half_stride = stride // 2
        extra = 0.0
        for j in range(n):
            i = (2 * j + 1) * half_stride
            extra += _cone_value(R, m, k00, k01, k11, -_COS[i], _SIN[i])
        n *= 2
        stride = half_stride
        t0, t1, t2 = t1, t2, 0.5 * t2 + extra * (math.pi / n)


@numba.njit(cache=True)
def _disk_value(R, m, k00, k01, k11, c, s, complement):
    k = k00 * c * c + 2.0 * k01 * c * s + k11 * s * s
    mc = m * c
    root = math.sqrt(R * R - m * m * s * s)
    if mc > 0.0:
        r2 = (R * R - m * m) / (mc + root)
    else:
        r2 = root - mc
    e = -0.5 * k * r2 * r2
    if complement:
        return 0.0 if e < MIN_EXPONENT else math.exp(e) / k
    return -math.expm1(e) / k


@numba.njit(cache=True)
def _disk(R, m, k00, k01, k11, complement, atol):
    """∫ over ψ in [0, 2π) (without the 1/(2π√|Σ|) factor), and whether certified."""
    n = 64
    stride = MAX_NODES // n
    total = coarse = coarser = 0.0
    for j in range(n):
        i = j * stride
        v = _disk_value(R, m, k00, k01, k11, _COS[i], _SIN[i], complement)
        total += v
        if j % 2 == 0:
            coarse += v
            if j % 4 == 0:
                coarser += v
    h = _TWO_PI / n
    t0, t1, t2 = coarser * 4.0 * h, coarse * 2.0 * h, total * h
    while True:
        if _converged(t0, t1, t2, abs(t2), SANITY, atol):
            return t2, True
        if 2 * n > MAX_NODES:
            return t2, False
        half_stride = stride // 2
        extra = 0.0
        for j in range(n):
            i = (2 * j + 1) * half_stride
            extra += _disk_value(R, m, k00, k01, k11, _COS[i], _SIN[i], complement)
        n *= 2
        stride = half_stride
        t0, t1, t2 = t1, t2, 0.5 * t2 + extra * (_TWO_PI / n)


@numba.njit(cache=True)
def probability(mu, cov, radius, complement, out, certified):
    """p (or q) for each case into ``out``; ``certified[i]`` is False where the caller
    must use the general method instead. Inputs: (n, 2), (n, 2, 2), (n,), validated."""
    for i in range(radius.shape[0]):
        sxx, sxy, syy = cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 1]
        det = sxx * syy - sxy * sxy
        lam_max = 0.5 * (sxx + syy) + math.hypot(0.5 * (sxx - syy), sxy)
        R = radius[i]
        mx, my = mu[i, 0], mu[i, 1]
        gap = math.hypot(mx, my) - R  # > 0: the mean is outside the circle
        if gap * gap > 2.0 * lam_max * FAR_EXPONENT:  # far side's mass rounds to 0
            out[i] = 1.0 if (gap > 0) == complement else 0.0
            certified[i] = True
            continue
        lam_min = det / lam_max
        inside = mx * mx + my * my < R * R
        if (not (MIN_SCALE < lam_max < MAX_SCALE and det > MIN_SCALE * lam_max)
                or R * R > MAX_RADIUS_RATIO**2 * lam_min or R * R < MIN_RADIUS_RATIO**2 * lam_min
                or (lam_max * lam_max > MAX_CONDITION * det
                    and (inside or lam_max * lam_max > MAX_CONE_CONDITION * det
                         or R * R > MAX_CONE_RATIO**2 * lam_min))):
            certified[i] = False
            continue
        if inside and not complement and lam_max * lam_max >= HERMITE_CONDITION * det:
            value, taken = general.interior_probability(mx, my, sxx, sxy, syy, R)
            if taken:  # before the ray frame, which it does not need
                out[i] = min(max(value, 0.0), 1.0)
                certified[i] = True
                continue
        m, k00, k01, k11 = _frame(mx, my, sxx, sxy, syy, inside)
        norm = 1.0 / (_TWO_PI * math.sqrt(det))
        if inside:
            value, ok = _disk(R, m, k00, k01, k11, complement, P_FLOOR / norm)
            value *= norm
        elif _strip_exponent(R, m, k00, k01) > FAR_EXPONENT:  # p rounds to 0 (see _strip_exponent)
            out[i] = 1.0 if complement else 0.0
            certified[i] = True
            continue
        else:
            value, ok = _cone(R, m, k00, k01, k11, P_FLOOR / norm)
            value *= norm
            if complement:
                value = 1.0 - value  # p < 1/2 with the mean outside: no digits lost
        out[i] = min(max(value, 0.0), 1.0)
        certified[i] = ok


@numba.njit(cache=True)
def _circle_sums(R, mx, my, a, b, c, first, step, count):
    """Σ N·cos θ, Σ N·sin θ, Σ N over table nodes first, first + step, … (count of them),
    N the density up to its normalisation; also the same sums over every second and every
    fourth of those nodes."""
    gx = gy = w = 0.0
    hx = hy = qx = qy = 0.0
    for j in range(count):
        k = first + j * step
        dx, dy = R * _COS[k] - mx, R * _SIN[k] - my
        d = math.exp(-(a * dx * dx + b * dx * dy + c * dy * dy))
        gx += d * _COS[k]
        gy += d * _SIN[k]
        w += d
        if j % 2 == 0:
            hx += d * _COS[k]
            hy += d * _SIN[k]
            if j % 4 == 0:
                qx += d * _COS[k]
                qy += d * _SIN[k]
    return gx, gy, w, hx, hy, qx, qy


@numba.njit(cache=True)
def gradient(mu, cov, radius, out, certified):
    """∇_p p = R ∮ N(R u(θ); μ_δ, Σ) u(θ) dθ into ``out`` (n, 2), trapezoid rule.

    A component that is 0 by symmetry is judged against the circle's mass ∮ N R dθ; with
    the mean at the disk's centre both are, and are returned as 0 at once."""
    for i in range(radius.shape[0]):
        sxx, sxy, syy = cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 1]
        det = sxx * syy - sxy * sxy
        R = radius[i]
        lam_max = 0.5 * (sxx + syy) + math.hypot(0.5 * (sxx - syy), sxy)
        if not (MIN_SCALE < lam_max < MAX_SCALE and det > MIN_SCALE * lam_max):
            certified[i] = False
            continue
        a, b, c = 0.5 * syy / det, -sxy / det, 0.5 * sxx / det
        mx, my = mu[i, 0], mu[i, 1]
        gap = math.hypot(mx, my) - R
        if gap * gap > 2.0 * lam_max * (FAR_EXPONENT + math.log(max(R / math.sqrt(det), 1.0))):
            out[i, 0] = 0.0  # |∇p| ≤ R/√|Σ| e^{−gap²/(2λ_max)}: rounds to 0
            out[i, 1] = 0.0
            certified[i] = True
            continue
        if mx == 0.0 and my == 0.0:  # the mean at the disk's centre: p is even in the offset
            out[i, 0] = 0.0
            out[i, 1] = 0.0
            certified[i] = True
            continue
        if (R * R * lam_max > MAX_CIRCLE_RATIO**2 * det  # R > 20 σ_minor
                or R * R * lam_max < MIN_RADIUS_RATIO**2 * det):
            certified[i] = False
            continue
        n = 32
        stride = MAX_NODES // n
        gx, gy, w, hx, hy, qx, qy = _circle_sums(R, mx, my, a, b, c, 0, stride, n)
        h = _TWO_PI / n
        x0, x1, x2 = qx * 4.0 * h, hx * 2.0 * h, gx * h
        y0, y1, y2 = qy * 4.0 * h, hy * 2.0 * h, gy * h
        mass = w * h
        ok = False
        while True:
            scale = math.hypot(x2, y2) + 1e-3 * mass
            if (_converged(x0, x1, x2, scale, SANITY_CIRCLE, ATOL)
                    and _converged(y0, y1, y2, scale, SANITY_CIRCLE, ATOL)):
                ok = True
                break
            if 2 * n > MAX_NODES:
                break
            half_stride = stride // 2
            ex, ey, ew, _, _, _, _ = _circle_sums(R, mx, my, a, b, c, half_stride, stride, n)
            n *= 2
            stride = half_stride
            h = _TWO_PI / n
            x0, x1, x2 = x1, x2, 0.5 * x2 + ex * h
            y0, y1, y2 = y1, y2, 0.5 * y2 + ey * h
            mass = 0.5 * mass + ew * h
        norm = R / (_TWO_PI * math.sqrt(det))
        out[i, 0] = x2 * norm
        out[i, 1] = y2 * norm
        certified[i] = ok
