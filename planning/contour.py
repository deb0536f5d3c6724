"""q = 1 − p of eq. (12) and the gradient ∇p as integrals around the danger circle; compiled.

On the circle x(θ) = R(cos θ, sin θ) (eigenframe of Σ, mean d = (d_a, d_b)) let
F(θ) = (x − d)ᵀΣ⁻¹(x − d), the squared Mahalanobis distance of the boundary point. Both
integrals have the density on the circle, e^{−F/2}, as their only sharp factor:

    ∇_p p = R/(2π√|Σ|) ∮ e^{−F/2} u(θ) dθ                      (Leibniz rule)
    q     = R/(2π√|Σ|) ∮ e^{−F/2} (R − d·u(θ)) / F dθ           (mean inside the disk)

The second is the ray form (rays from the mean, radial part in closed form) written on
the boundary: along the ray through x(θ) the mass beyond x is e^{−F/2}/(2π√|Σ| k) with
k = eᵀΣ⁻¹e, and dψ = R (R − d·u)/|x − d|² dθ; every term is positive, so q keeps its
relative accuracy however small it is.

F is a trigonometric polynomial of degree two, so it has at most four critical points
on the circle (two minima at most); they are the roots of Eberly's secular equation for
the distance from a point to an ellipse (the circle in whitened coordinates), each found
on a branch where that equation is decreasing and convex, by bisection to a factor of 2
and Newton's steps from there. Between consecutive critical points F is monotone, so the
set where e^{−F/2} is within e^{−DROP} of its maximum is found by false position on each
stretch, and graded break points (where the density has fallen by
e^{−1}, e^{−4}, e^{−16}, e^{−64}) let adaptive Gauss–Kronrod see a peak however narrow.
A window that is one Gaussian bump (a sharp belief's usual shape) is first tried with two
Gauss–Hermite rules centred on its minimum of F; when they agree, that is the integral.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning.integrands import COMPLEMENT, GRADIENT, integrand
from papf.planning.quadrature import HERMITE_W as _GH_W
from papf.planning.quadrature import HERMITE_X as _GH_X
from papf.planning.quadrature import adaptive

DROP = 70.0
RTOL = 1e-11
ACCEPT = 1e-10  # see papf.planning.chords.ACCEPT
# A run the Gauss–Hermite rules do not certify is tried by the trapezoid rule (from
# TRAPEZOID_START intervals, halved to TRAPEZOID_MAX) before the adaptive rule.
TRAPEZOID_START = 16
TRAPEZOID_MAX = 1024
TRAPEZOID_RTOL = 1e-12
SANITY = 1e-9
_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, error_model="numpy")
def mahalanobis(theta, R, sa, sb, da, db):
    """F(θ): squared Mahalanobis distance of the boundary point at angle θ."""
    za = (R * math.cos(theta) - da) / sa
    zb = (R * math.sin(theta) - db) / sb
    return za * za + zb * zb


@numba.njit(cache=True, error_model="numpy")
def _secular(branch, x, A, B):
    """Eberly's secular function on one branch, decreasing in x on the root's bracket."""
    if branch == 0:  # nearest point, first quadrant
        return (A / (1.0 + x)) ** 2 + (B / x) ** 2 - 1.0
    if branch == 1:  # farthest point, third quadrant
        return (A / x) ** 2 + (B / (1.0 + x)) ** 2 - 1.0
    if branch == 2:  # fourth quadrant, x = τ
        return (A / (1.0 - x)) ** 2 + (B / x) ** 2 - 1.0
    return (A / x) ** 2 + (B / (1.0 - x)) ** 2 - 1.0  # fourth quadrant, x = 1 − τ


@numba.njit(cache=True, error_model="numpy")
def _secular_slope(branch, x, A, B):
    """The derivative of :func:`_secular` in x."""
    if branch == 0:
        return -2.0 * (A * A / (1.0 + x) ** 3 + B * B / x ** 3)
    if branch == 1:
        return -2.0 * (A * A / x ** 3 + B * B / (1.0 + x) ** 3)
    if branch == 2:
        return 2.0 * (A * A / (1.0 - x) ** 3 - B * B / x ** 3)
    return 2.0 * (B * B / (1.0 - x) ** 3 - A * A / x ** 3)


@numba.njit(cache=True, error_model="numpy")
def _bisect(branch, lo, hi, A, B, ratio):
    """Geometric bisection of [lo, hi] for the root of a branch of :func:`_secular` (≥ 0
    at lo) until hi ≤ ``ratio`` lo or no midpoint is left between them; (lo, hi)."""
    for _ in range(300):
        if not hi > ratio * lo:
            break
        mid = math.sqrt(lo) * math.sqrt(hi)
        if not (lo < mid < hi):
            break
        if _secular(branch, mid, A, B) > 0.0:
            lo = mid
        else:
            hi = mid
    return lo, hi


# Newton steps tried before the bisection is left to finish alone (it converges in 5 or 6
# from a bracket [lo, 2 lo]; more only beside a double root, at the astroid's edge). The
# functions that take ``bisection_only`` find their roots and level points as before
# 2026-12-20 05:30 with it (the peer's, tests/previous_contour.py): bisection alone.
NEWTON_STEPS = 12


@numba.njit(cache=True, error_model="numpy")
def _root(branch, lo, hi, A, B, bisection_only):
    """The root in [lo, hi] (0 < lo ≤ hi) of a branch of :func:`_secular`, which is ≥ 0 at
    lo and decreasing and convex on the bracket. Geometric bisection until hi ≤ 2 lo (the
    bracket may span hundreds of binades), then Newton's method from the low end: on a
    convex decreasing function each step stays below the root and the steps converge
    quadratically, in 5 or 6 from there instead of the bisection's 50-odd; bisection
    finishes any that does not (a double root at the astroid's edge). At most
    :data:`NEWTON_STEPS` of them; none with ``bisection_only``."""
    lo, hi = _bisect(branch, lo, hi, A, B, 2.0)
    x = lo
    for _ in range(0 if bisection_only else NEWTON_STEPS):
        g = _secular(branch, x, A, B)
        if not g > 0.0:  # rounding has put x on the root, or a hair beyond it
            return x
        lo = x
        slope = _secular_slope(branch, x, A, B)
        nxt = x - g / slope
        if not (slope < 0.0 and nxt < hi):
            break
        if nxt <= x:  # no representable progress: x is the root to the last bit
            return x
        x = nxt
    lo, hi = _bisect(branch, lo, hi, A, B, 1.0)
    return math.sqrt(lo) * math.sqrt(hi)


@numba.njit(cache=True, error_model="numpy")
def critical_angles(R, da, db, gap, out, bisection_only):
    """Write candidate angles into ``out``: every critical point of F on the circle, and
    the four axis points; returns how many. ``gap`` is 1 − σ_a²/σ_b²; the roots by
    :func:`_root`."""
    n = 0
    for k in range(4):
        out[n] = 0.5 * math.pi * k
        n += 1
    sign_a = -1.0 if da < 0.0 else 1.0
    sign_b = -1.0 if db < 0.0 else 1.0
    if gap <= 0.0:  # isotropic: F depends on the angle to the mean only
        if da != 0.0 or db != 0.0:
            out[n] = math.atan2(db, da)
            out[n + 1] = out[n] + math.pi
            n += 2
        return n
    rho = 1.0 - gap
    A = abs(da) / (R * gap)
    B = rho * abs(db) / (R * gap)
    cs = np.empty((6, 2))  # (cos θ, sin θ) in the frame reflected to d_a, d_b ≥ 0
    m = 0
    if B > 0.0:
        v = _root(0, B, max(B, math.hypot(A, B)), A, B, bisection_only)
        cs[m, 0], cs[m, 1] = A / (1.0 + v), B / v
        m += 1
    elif A > 1.0:
        cs[m, 0], cs[m, 1] = 1.0, 0.0
        m += 1
    else:  # on the minor axis inside the evolute: a symmetric pair of minima
        cs[m, 0], cs[m, 1] = A, math.sqrt(max(0.0, 1.0 - A * A))
        cs[m + 1, 0], cs[m + 1, 1] = A, -cs[m, 1]
        m += 2
    if A > 0.0:
        w = _root(1, A, max(A, math.hypot(A, B)), A, B, bisection_only)
        cs[m, 0], cs[m, 1] = -A / w, -B / (1.0 + w)
        m += 1
    elif B > 1.0:
        cs[m, 0], cs[m, 1] = 0.0, -1.0
        m += 1
    else:
        cs[m, 0], cs[m, 1] = math.sqrt(max(0.0, 1.0 - B * B)), -B
        cs[m + 1, 0], cs[m + 1, 1] = -cs[m, 0], -B
        m += 2
    if A > 0.0 and B > 0.0:
        a3, b3 = A ** (2.0 / 3.0), B ** (2.0 / 3.0)
        if a3 + b3 < 1.0:  # inside the astroid: a second minimum and a maximum
            tau_m = b3 / (a3 + b3)
            sig_m = a3 / (a3 + b3)
            if B < tau_m:
                tau = _root(2, B, tau_m, A, B, bisection_only)
                cs[m, 0], cs[m, 1] = A / (1.0 - tau), -B / tau
                m += 1
            if A < sig_m:
                sig = _root(3, A, sig_m, A, B, bisection_only)
                cs[m, 0], cs[m, 1] = A / sig, -B / (1.0 - sig)
                m += 1
    for j in range(m):
        out[n] = math.atan2(sign_b * cs[j, 1], sign_a * cs[j, 0])
        n += 1
    return n


@numba.njit(cache=True, error_model="numpy")
def _level_point(inside, outside, level, R, sa, sb, da, db, bisection_only):
    """A point just beyond where F = ``level``, between ``inside`` (F ≤ level) and
    ``outside`` (F > level) on a stretch where F is monotone, within 1e-3 of its distance
    from ``inside`` (break points need not be exact).

    False position with the Illinois rule (the value kept at an end that stays is halved)
    on g = √(F − F(inside)) − √(level − F(inside)), which is nearly linear in θ beyond a
    minimum of F, where a window's ends are: a few steps where bisection took a dozen. A
    bisection step wherever false position would not shrink the bracket; bisection alone
    with ``bisection_only`` (:data:`NEWTON_STEPS`)."""
    start = inside
    if bisection_only:
        for _ in range(200):
            mid = 0.5 * (inside + outside)
            if mid == inside or mid == outside or abs(outside - inside) <= 1e-3 * abs(inside - start):
                break
            if mahalanobis(mid, R, sa, sb, da, db) <= level:
                inside = mid
            else:
                outside = mid
        return outside
    base = mahalanobis(inside, R, sa, sb, da, db)
    target = math.sqrt(max(level - base, 0.0))
    g_in = -target
    g_out = math.sqrt(max(mahalanobis(outside, R, sa, sb, da, db) - base, 0.0)) - target
    side = 0
    for _ in range(200):
        if abs(outside - inside) <= 1e-3 * abs(inside - start):
            break
        x = 0.5 * (inside + outside)
        if g_out > g_in:
            x = inside + (outside - inside) * (g_in / (g_in - g_out))
        if not (min(inside, outside) < x < max(inside, outside)):
            x = 0.5 * (inside + outside)
            if x == inside or x == outside:
                break
        f = mahalanobis(x, R, sa, sb, da, db)
        g = math.sqrt(max(f - base, 0.0)) - target
        if f <= level:
            inside, g_in = x, g
            if side < 0:
                g_out *= 0.5
            side = -1
        else:
            outside, g_out = x, g
            if side > 0:
                g_in *= 0.5
            side = 1
    return outside


# A window whose integral is bounded by NEGLIGIBLE times the main window's is left out
# (2⁻⁶⁰: adding it would move the sum by less than the main window's last bit); see
# :func:`_negligible`.
NEGLIGIBLE = 2.0 ** -60


@numba.njit(cache=True, error_model="numpy")
def _negligible(which, a, b, f_run, fmin, R, da, db, main):
    """Whether a run [a, b] whose lowest F is ``f_run`` can be left out beside the main
    run's integral ``main`` (|I0| for q, |I0| + |I1| for the gradient). On the run the q
    integrand e^{−(F − F_min)/2} (R − d·u)/F is at most e^{−(f_run − F_min)/2} (R + |d|)/f_run
    (e^{−F/2}/F falls with F), and each gradient component at most e^{−(f_run − F_min)/2};
    so the run's integral is at most (b − a) times that. A window whose peak lies just
    under the cut (the density there e^{−60} or less of the main one's) is not one the
    trapezoid rule certifies, its ends not fallen far below its own peak; it used to send
    every window of the case to the adaptive rule (about 100 µs a case instead of 5–25)."""
    if not (main > 0.0 and f_run > fmin and f_run > 0.0):
        return False
    peak = math.exp(-0.5 * (f_run - fmin))
    if which == 0:
        bound = (b - a) * peak * (R + math.hypot(da, db)) / f_run
    else:
        bound = (b - a) * peak * 2.0
    return bound <= NEGLIGIBLE * main


# ln of half the smallest subnormal double: a value below e^UNDERFLOW rounds to 0.
UNDERFLOW = -1075.0 * math.log(2.0)


@numba.njit(cache=True, error_model="numpy")
def _underflows(which, R, sa, sb, da, db, fmin):
    """Whether q (which = 0) or ∇p (which = 1) rounds to 0 whatever the integral: the
    caller multiplies it by R/(2π σ_a σ_b) e^{−F_min/2}, and it is at most 2π times the
    largest value of its integrand, (R + |d|)/F_min for q and 1 for each gradient
    component (F ≥ F_min on the circle). Where F_min is that large (a sharp belief whose
    mean is far from the circle across its minor axis, nearer along its major one than
    the far-field bound can tell), F − F_min also loses digits to rounding (about F_min
    ulps), and the rules that cannot certify such noise took 100 µs or more to return a value
    that the factor then turned into 0."""
    log_bound = math.log(R) - math.log(sa) - math.log(sb) - 0.5 * fmin
    if which == 0:
        if not fmin > 0.0:
            return False
        log_bound += math.log(R + math.hypot(da, db)) - math.log(fmin)
    return log_bound < UNDERFLOW


@numba.njit(cache=True, error_model="numpy")
def circle_points(R, sa, sb, da, db, gap, bisection_only):
    """(pts, values): the critical points of F and the axis points, in order along the
    circle from its largest F round to that point again, and F at each; F is monotone
    between consecutive points. (``bisection_only``: :data:`NEWTON_STEPS`.)

    At most ten points, so they are sorted in place, and F is evaluated once at each
    point before the turn of the circle; the points after it are moved by 2π and F is
    evaluated there again, as the stretches are integrated in those angles."""
    angles = np.empty(16)
    n = critical_angles(R, da, db, gap, angles, bisection_only)
    for j in range(n):
        angles[j] = angles[j] % _TWO_PI
    for j in range(1, n):  # insertion sort
        x = angles[j]
        i = j - 1
        while i >= 0 and angles[i] > x:
            angles[i + 1] = angles[i]
            i -= 1
        angles[i + 1] = x
    # start the circle at its largest F, so that no window is cut at θ = 0: a window cut
    # there has ends where the density has not fallen (not the trapezoid rule's premise),
    # and the adaptive rule was seen to misjudge such a pair of pieces (2e-8 relative)
    f = np.empty(n)
    first = 0
    for j in range(n):
        f[j] = mahalanobis(angles[j], R, sa, sb, da, db)
        if f[j] > f[first]:
            first = j
    pts, values = np.empty(n + 1), np.empty(n + 1)
    for j in range(n):
        if first + j < n:
            pts[j], values[j] = angles[first + j], f[first + j]
        else:
            pts[j] = angles[first + j - n] + _TWO_PI
            values[j] = mahalanobis(pts[j], R, sa, sb, da, db)
    pts[n] = pts[0] + _TWO_PI
    values[n] = mahalanobis(pts[n], R, sa, sb, da, db)
    return pts, values


@numba.njit(cache=True, error_model="numpy")
def stretch_points(piece, x0, x1, f0, f1, level, graded, R, sa, sb, da, db, bisection_only):
    """(k, f_low): the part of the monotone stretch [x0, x1] where F ≤ ``level``, as k
    break points in ascending order written into ``piece`` (6 long; with ``graded``, also
    where the density has fallen by e^-1, e^-4, e^-16, e^-64 from the stretch's low end),
    and F at that low end."""
    low, high, f_low = (x0, x1, f0) if f0 <= f1 else (x1, x0, f1)
    end = high if max(f0, f1) <= level else _level_point(low, high, level, R, sa, sb, da, db, bisection_only)
    piece[0] = low
    k = 1
    for step in (2.0, 8.0, 32.0, 128.0):
        target = f_low + step
        if not graded or target >= min(level, max(f0, f1)):
            break
        piece[k] = _level_point(low, high, target, R, sa, sb, da, db, bisection_only)
        k += 1
    piece[k] = end
    k += 1
    if f0 > f1:  # ascending order along θ
        for i in range(k // 2):
            piece[i], piece[k - 1 - i] = piece[k - 1 - i], piece[i]
    return k, f_low


@numba.njit(cache=True, error_model="numpy")
def stretch_piece(x0, x1, f0, f1, level, graded, R, sa, sb, da, db, bisection_only):
    """(piece, k, f_low) of :func:`stretch_points`, in an array of its own."""
    piece = np.empty(6)
    k, f_low = stretch_points(piece, x0, x1, f0, f1, level, graded, R, sa, sb, da, db, bisection_only)
    return piece, k, f_low


@numba.njit(cache=True, error_model="numpy")
def circle_runs(pts, values, level, graded, R, sa, sb, da, db):
    """The contiguous runs of windows where F ≤ ``level`` (:func:`circle_points`' stretches
    cut by :func:`stretch_piece`): (breaks, offsets, counts, lows, runs), run r holding the
    break points breaks[offsets[r]:offsets[r] + counts[r]], its lowest F lows[r]."""
    breaks = np.empty(8 * pts.shape[0] + 2)
    offsets = np.empty(pts.shape[0], dtype=np.int64)
    counts = np.empty(pts.shape[0], dtype=np.int64)
    lows = np.empty(pts.shape[0])
    piece = np.empty(6)
    runs = 0
    begin = used = 0  # the current run is breaks[begin:used]
    low_f = math.inf
    for j in range(pts.shape[0]):
        closes = j == pts.shape[0] - 1  # the circle's end closes the run so far
        if not closes:
            x0, x1 = pts[j], pts[j + 1]
            f0, f1 = values[j], values[j + 1]
            if x1 <= x0:
                continue
            closes = f0 > level and f1 > level  # and so does a gap
        contiguous = False
        if not closes:
            k, f_low = stretch_points(piece, x0, x1, f0, f1, level, graded, R, sa, sb, da, db, False)
            contiguous = used > begin and breaks[used - 1] == piece[0]
        if not contiguous:  # the run so far ends here (a lone point is dropped)
            if used - begin > 1:
                offsets[runs], counts[runs], lows[runs] = begin, used - begin, low_f
                runs += 1
                begin = used
            used = begin
            low_f = math.inf
        if closes:
            continue
        for i in range(1 if contiguous else 0, k):
            breaks[used] = piece[i]
            used += 1
        low_f = min(low_f, f_low)
    return breaks, offsets, counts, lows, runs


@numba.njit(cache=True, error_model="numpy")
def _integrate(which, R, sa, sb, da, db, gap, graded, q_from):
    """∮ of the q (which = 0) or gradient (which = 1) integrand over the windows where
    e^{−(F − F_min)/2} ≥ e^{−DROP}; returns (I0, I1, F_min, converged). Without
    ``graded`` each window is tried by the Gauss–Hermite and trapezoid rules alone (its
    ends and minima found, no inner break points); with it, also by the adaptive rule on
    graded break points; for q, a run whose lowest F is at most ``q_from`` skips the
    Gauss–Hermite rules (:data:`HERMITE_Q_FROM`). The contiguous runs of windows are found
    first; the run that holds F's minimum is integrated first, and another run whose bound
    is negligible beside it (:func:`_negligible`) is left out. The sum is taken in the
    runs' order along the circle."""
    pts, values = circle_points(R, sa, sb, da, db, gap, False)
    fmin = values.min()
    if _underflows(which, R, sa, sb, da, db, fmin):
        return 0.0, 0.0, fmin, True
    level = fmin + 2.0 * DROP
    params = np.array([R, sa, sb, da, db, fmin])
    hermite = hermite_tolerance(R, sa, fmin)
    breaks, offsets, counts, lows, runs = circle_runs(pts, values, level, graded, R, sa, sb, da, db)
    if runs == 0:
        return 0.0, 0.0, fmin, True
    main = 0
    for r in range(1, runs):
        if lows[r] < lows[main]:
            main = r
    main_run = breaks[offsets[main]:offsets[main] + counts[main]]
    first = _run(which, params, main_run, counts[main], graded, hermite, q_from)
    scale = abs(first[0]) if which == 0 else abs(first[0]) + abs(first[1])
    ok = first[3]
    total0 = total1 = 0.0
    for r in range(runs):  # summed in the runs' order along the circle
        if r == main:
            v0, v1 = first[0], first[1]
        else:
            run = breaks[offsets[r]:offsets[r] + counts[r]]
            if _negligible(which, run[0], run[counts[r] - 1], lows[r], fmin, R, da, db, scale):
                continue
            v = _run(which, params, run, counts[r], graded, hermite, q_from)
            v0, v1 = v[0], v[1]
            ok = ok and v[3]
        total0 += v0
        total1 += v1
    return total0, total1, fmin, ok


HERMITE_RTOL = 1e-13
HERMITE_MAX = 1e-11
# q's two Gauss–Hermite rules were never seen to agree on a run whose lowest F is at most
# this (0 of 32,397 such runs over the elongated, accuracy-domain and tracked sets of
# benchmarks/collision_probability.py, seed 2026; the lowest at which they were seen to
# agree, in a tracked case of another seed, is 11.55): the factor 1/F of the q integrand
# has its poles near the real axis there, and the rule of 20 nodes is far from that of
# 32. Such a run goes straight to the trapezoid rule, which is what certified it anyway:
# 52 evaluations of the integrand fewer, the same value.
HERMITE_Q_FROM = 10.0
# The integrand's rounding noise, relative, per unit of R/σ_a·√F (see hermite_tolerance).
NOISE = 2.2e-16


@numba.njit(cache=True, error_model="numpy")
def hermite_tolerance(R, sa, fmin):
    """How closely the two Gauss–Hermite rules must agree: HERMITE_RTOL, or the rounding
    noise of the integrand if that is larger. On the circle z_a = (R cos θ − d_a)/σ_a is a
    difference of terms of order R/σ_a, so it carries about ε R/σ_a of absolute error, and
    F = z_a² + z_b² about 2 √F ε R/σ_a; e^{−F/2} then carries √F ε R/σ_a of relative
    error, with F up to F_min + 2·DROP in the window. Two rules on different nodes differ
    by that much whatever their accuracy (a belief 10⁻³–10⁻⁴ of R across, as a tracker's,
    gives 10⁻¹²–10⁻¹¹), so a tolerance below it only sends every such window on to the
    trapezoid rule. It is capped at HERMITE_MAX, a hundred times below the accuracy
    promised: a noisier window is left to the trapezoid and adaptive rules."""
    return min(max(HERMITE_RTOL, NOISE * (R / sa) * math.sqrt(fmin + 2.0 * DROP)), HERMITE_MAX)


@numba.njit(cache=True, error_model="numpy")
def _unweighted(x, w):
    """The Gauss–Hermite weights times e^{x²/2}, for an integrand that carries its own
    Gaussian (by the compiled exp, so that each product is the one formed at every node
    before 2026-12-24, to the bit)."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = w[i] * math.exp(0.5 * x[i] * x[i])
    return out


_GH_WE = _unweighted(_GH_X, _GH_W)


@numba.njit(cache=True, error_model="numpy")
def _hermite(kind, centre, sigma, params, n0, n1):
    a = b = c = 0.0
    for i in range(n0, n1):
        x = _GH_X[i]
        v0, v1, v2 = integrand(kind, centre + sigma * x, params)
        w = _GH_WE[i] * sigma
        a += w * v0
        b += w * v1
        c += w * v2
    return a, b, c


@numba.njit(cache=True, error_model="numpy")
def _bump(which, params, breaks, count, tolerance, q_from):
    """The run as one Gaussian bump: two Gauss–Hermite rules centred on its lowest F,
    with the scale at which a Gaussian falls by DROP at the run's ends; (I0, I1, agreed
    within ``tolerance``, relative: :func:`hermite_tolerance`). Not tried (not agreed) for
    q when that lowest F is at most ``q_from`` (:data:`HERMITE_Q_FROM`)."""
    R, sa, sb, da, db = params[0], params[1], params[2], params[3], params[4]
    best, centre = math.inf, breaks[0]
    for j in range(count):
        f = mahalanobis(breaks[j], R, sa, sb, da, db)
        if f < best:
            best, centre = f, breaks[j]
    if which == 0 and best <= q_from:
        return 0.0, 0.0, False
    if not breaks[0] < centre < breaks[count - 1]:
        return 0.0, 0.0, False
    sigma = (breaks[count - 1] - breaks[0]) / (2.0 * math.sqrt(2.0 * DROP))
    kind = COMPLEMENT if which == 0 else GRADIENT
    c0, c1, c2 = _hermite(kind, centre, sigma, params, 0, 20)
    f0, f1, f2 = _hermite(kind, centre, sigma, params, 20, 52)
    scale = abs(f0) + abs(f1) + (1e-3 * abs(f2) if which == 1 else 0.0)
    agreed = max(abs(f0 - c0), abs(f1 - c1)) <= tolerance * scale and (
        which == 0 or abs(f2 - c2) <= tolerance * abs(f2))
    return f0, f1, agreed


@numba.njit(cache=True, error_model="numpy")
def _trapezoid(which, params, a, b):
    """(I0, I1, certified): the run [a, b] by the trapezoid rule in θ, halved until the
    error extrapolated from three nested rules is below ``TRAPEZOID_RTOL`` (as in
    :func:`papf.planning.rays._converged`) or ``TRAPEZOID_MAX`` intervals are reached.

    The integrand is an entire periodic function of θ that has fallen by e^{−DROP} at the
    run's ends (or the run is the whole circle; the caller checks), so the rule converges faster than
    geometrically there; the gradient's components are judged against
    |I0| + |I1| + 10⁻³ ∮ e^{−F/2} (a component that is 0 by symmetry), as by the
    adaptive rule."""
    kind = COMPLEMENT if which == 0 else GRADIENT
    n = TRAPEZOID_START
    step = (b - a) / n
    sums = np.zeros((3, 3))  # rows: the rules of n, n/2 and n/4 intervals; columns: components
    for k in range(n + 1):
        v0, v1, v2 = integrand(kind, a + k * step, params)
        w = 0.5 if k == 0 or k == n else 1.0
        for level, stride in ((0, 1), (1, 2), (2, 4)):
            if k % stride == 0:
                sums[level, 0] += w * v0
                sums[level, 1] += w * v1
                sums[level, 2] += w * v2
    t = np.empty((3, 3))  # t[0]: n/4 intervals, t[1]: n/2, t[2]: n
    for c in range(3):
        t[0, c], t[1, c], t[2, c] = sums[2, c] * 4.0 * step, sums[1, c] * 2.0 * step, sums[0, c] * step
    while True:
        scale = abs(t[2, 0]) + abs(t[2, 1]) + (1e-3 * abs(t[2, 2]) if which == 1 else 0.0)
        ok = scale > 0.0
        for c in range(2 if which == 1 else 1):
            d1, d2 = abs(t[1, c] - t[0, c]), abs(t[2, c] - t[1, c])
            if d2 > SANITY * scale:
                ok = False
            elif d2 >= d1:
                ok = ok and d2 <= TRAPEZOID_RTOL * scale
            else:
                ok = ok and d2 * (d2 / d1) ** 2 <= TRAPEZOID_RTOL * scale
        if ok:
            return t[2, 0], t[2, 1], True
        if 2 * n > TRAPEZOID_MAX:
            return t[2, 0], t[2, 1], False
        e0 = e1 = e2 = 0.0
        for k in range(n):
            v0, v1, v2 = integrand(kind, a + (k + 0.5) * step, params)
            e0 += v0
            e1 += v1
            e2 += v2
        n *= 2
        step *= 0.5
        for c, extra in ((0, e0), (1, e1), (2, e2)):
            t[0, c], t[1, c], t[2, c] = t[1, c], t[2, c], 0.5 * t[2, c] + extra * step


@numba.njit(cache=True, error_model="numpy")
def _run(which, params, breaks, count, graded, hermite, q_from):
    """(I0, I1, 0, certified) of one run: the Gauss–Hermite rules (agreeing within
    ``hermite``; for q tried from ``q_from``), else the trapezoid rule, else (``graded``)
    the adaptive rule."""
    bump = _bump(which, params, breaks, count, hermite, q_from)
    if bump[2]:
        return bump[0], bump[1], 0.0, True
    a, b = breaks[0], breaks[count - 1]
    R, sa, sb, da, db, fmin = params[0], params[1], params[2], params[3], params[4], params[5]
    level = fmin + 1.9 * DROP
    whole = b - a >= _TWO_PI * (1.0 - 1e-12)
    if whole or (mahalanobis(a, R, sa, sb, da, db) >= level and mahalanobis(b, R, sa, sb, da, db) >= level):
        # the ends are where the density has fallen by about e^{−DROP}, or the run is the
        # whole circle: the trapezoid rule's premise (a run cut at θ = 0 is not)
        t0, t1, ok = _trapezoid(which, params, a, b)
        if ok:
            return t0, t1, 0.0, True
    if not graded:
        return 0.0, 0.0, 0.0, False
    if which == 0:
        value, _, _, error = adaptive(COMPLEMENT, params, breaks, count, RTOL, 0.0)
        return value, 0.0, 0.0, error <= ACCEPT
    ga, gb, _, error = adaptive(GRADIENT, params, breaks, count, RTOL, 1e-3)
    return ga, gb, 0.0, error <= ACCEPT


@numba.njit(cache=True, error_model="numpy")
def complement(R, sa, sb, da, db, gap):
    """(q, converged) for a mean inside the disk, in the eigenframe (lengths of order 1)."""
    value, _, fmin, ok = _integrate(0, R, sa, sb, da, db, gap, False, HERMITE_Q_FROM)
    if not ok:
        value, _, fmin, ok = _integrate(0, R, sa, sb, da, db, gap, True, HERMITE_Q_FROM)
    return R / (_TWO_PI * sa * sb) * math.exp(-0.5 * fmin) * value, ok


@numba.njit(cache=True, error_model="numpy")
def gradient(R, sa, sb, da, db, gap):
    """(∂p/∂p_a, ∂p/∂p_b, converged): ∇_p p along the minor and major axes."""
    ga, gb, fmin, ok = _integrate(1, R, sa, sb, da, db, gap, False, HERMITE_Q_FROM)
    if not ok:
        ga, gb, fmin, ok = _integrate(1, R, sa, sb, da, db, gap, True, HERMITE_Q_FROM)
    scale = R / (_TWO_PI * sa * sb) * math.exp(-0.5 * fmin)
    return scale * ga, scale * gb, ok
