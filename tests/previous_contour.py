"""q and ∇p around the danger circle (papf.planning.contour) as they were before the speed
issue's work of 2026-12-20: every window integrated (none left out by its bound), all of
them again by the adaptive rule when any one of them is not certified by the quick rules,
no check that the result rounds to 0, and, with ``rules_before``, the two Gauss–Hermite
rules held to agree within HERMITE_RTOL (10⁻¹³) however noisy the integrand. Kept as the
peer that ``benchmarks/collision_probability.py`` measures today's code beside, and that
``tests/test_collision_accuracy.py`` checks it against: with today's rules
(``rules_before`` false) the windows' handling alone differs, and the values are the same
bits. The circle's points and each stretch's break points are found by today's
functions (``contour.circle_points``, ``contour.stretch_piece``): with ``rules_before``
the critical points' roots and the level points by bisection alone, as they were
(``bisection_only``); with today's rules by today's Newton and false-position steps. In
both, q's Gauss–Hermite rules are tried on every run, as they were. ``HERMITE_EVERYWHERE``
is today's code with that alone undone (``contour.HERMITE_Q_FROM`` not applied).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning import contour, general

TWO_PI = 2.0 * math.pi
ALWAYS = -1.0  # a q_from below every F: the Gauss–Hermite rules tried on every run


@numba.njit(cache=True, error_model="numpy")
def _integrate(which, R, sa, sb, da, db, gap, graded, rules_before):
    """∮ of the q (which = 0) or gradient (which = 1) integrand over the windows where
    e^{−(F − F_min)/2} ≥ e^{−contour.DROP}; returns (I0, I1, F_min, converged). Without
    ``graded`` each window is tried by the Gauss–Hermite and trapezoid rules alone (its
    ends and minima found, no inner break points); with it, also by the adaptive rule on
    graded break points."""
    pts, values = contour.circle_points(R, sa, sb, da, db, gap, rules_before)
    fmin = values.min()
    level = fmin + 2.0 * contour.DROP
    params = np.array([R, sa, sb, da, db, fmin])
    hermite = contour.HERMITE_RTOL if rules_before else contour.hermite_tolerance(R, sa, fmin)
    breaks = np.empty(8 * pts.shape[0] + 2)
    count = 0
    total0 = total1 = 0.0
    ok = True
    for j in range(pts.shape[0] - 1):
        x0, x1 = pts[j], pts[j + 1]
        f0, f1 = values[j], values[j + 1]
        if x1 <= x0:
            continue
        if f0 > level and f1 > level:
            if count > 1:  # a gap ends the contiguous run of windows: integrate it
                r = contour._run(which, params, breaks, count, graded, hermite, ALWAYS)
                total0 += r[0]
                total1 += r[1]
                ok = ok and r[3]
            count = 0
            continue
        piece, k, _ = contour.stretch_piece(x0, x1, f0, f1, level, graded, R, sa, sb, da, db, rules_before)
        start = 0
        if count > 0 and breaks[count - 1] == piece[0]:
            start = 1
        else:
            if count > 1:
                r = contour._run(which, params, breaks, count, graded, hermite, ALWAYS)
                total0 += r[0]
                total1 += r[1]
                ok = ok and r[3]
            count = 0
        for i in range(start, k):
            breaks[count] = piece[i]
            count += 1
    if count > 1:
        r = contour._run(which, params, breaks, count, graded, hermite, ALWAYS)
        total0 += r[0]
        total1 += r[1]
        ok = ok and r[3]
    return total0, total1, fmin, ok


@numba.njit(cache=True, error_model="numpy")
def complement(R, sa, sb, da, db, gap, rules_before):
    """(q, converged) as papf.planning.contour.complement was."""
    value, _, fmin, ok = _integrate(0, R, sa, sb, da, db, gap, False, rules_before)
    if not ok:
        value, _, fmin, ok = _integrate(0, R, sa, sb, da, db, gap, True, rules_before)
    return R / (TWO_PI * sa * sb) * math.exp(-0.5 * fmin) * value, ok


@numba.njit(cache=True, error_model="numpy")
def gradient(R, sa, sb, da, db, gap, rules_before):
    """(∂p/∂p_a, ∂p/∂p_b, converged) as papf.planning.contour.gradient was."""
    ga, gb, fmin, ok = _integrate(1, R, sa, sb, da, db, gap, False, rules_before)
    if not ok:
        ga, gb, fmin, ok = _integrate(1, R, sa, sb, da, db, gap, True, rules_before)
    scale = R / (TWO_PI * sa * sb) * math.exp(-0.5 * fmin)
    return scale * ga, scale * gb, ok


@numba.njit(cache=True, error_model="numpy")
def complement_everywhere(R, sa, sb, da, db, gap):
    """(q, converged) as papf.planning.contour.complement, with q's Gauss–Hermite rules
    tried on every run (before HERMITE_Q_FROM)."""
    value, _, fmin, ok = contour._integrate(0, R, sa, sb, da, db, gap, False, ALWAYS)
    if not ok:
        value, _, fmin, ok = contour._integrate(0, R, sa, sb, da, db, gap, True, ALWAYS)
    return R / (TWO_PI * sa * sb) * math.exp(-0.5 * fmin) * value, ok


# versions of *_of_all: the code before 2026-12-20, its windows' handling with today's
# rules (and roots), today's papf.planning.contour, and today's with q's Gauss–Hermite
# rules tried on every run (the gradient's are: for it this is TODAY)
BEFORE, TODAYS_RULES, TODAY, HERMITE_EVERYWHERE = 0, 1, 2, 3


@numba.njit(cache=True, error_model="numpy")
def _frames(mu, cov, radius, i):
    return general._scaled_frame(mu[i, 0], mu[i, 1], cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 1], radius[i])


@numba.njit(cache=True, error_model="numpy")
def complement_of_all(mu, cov, radius, version):
    """q around the circle for every case of a flat batch whose mean is inside the disk
    (NaN elsewhere, or where it did not converge), by ``version`` (BEFORE, TODAYS_RULES,
    TODAY or HERMITE_EVERYWHERE), in one compiled loop."""
    n = radius.shape[0]
    out = np.empty(n)
    for i in range(n):
        k, R, sa, sb, uax, uay, da, db, gap, edge = _frames(mu, cov, radius, i)
        if not edge < 0.0:
            out[i] = math.nan
            continue
        if version == TODAY:
            q, ok = contour.complement(R, sa, sb, da, db, gap)
        elif version == HERMITE_EVERYWHERE:
            q, ok = complement_everywhere(R, sa, sb, da, db, gap)
        else:
            q, ok = complement(R, sa, sb, da, db, gap, version == BEFORE)
        out[i] = q if ok else math.nan
    return out


@numba.njit(cache=True, error_model="numpy")
def gradient_of_all(mu, cov, radius, version):
    """∇p along the eigenframe's axes around the circle for every case of a flat batch
    (NaN where it did not converge), as :func:`complement_of_all`."""
    n = radius.shape[0]
    out = np.empty((n, 2))
    for i in range(n):
        k, R, sa, sb, uax, uay, da, db, gap, edge = _frames(mu, cov, radius, i)
        if version == TODAY or version == HERMITE_EVERYWHERE:
            ga, gb, ok = contour.gradient(R, sa, sb, da, db, gap)
        else:
            ga, gb, ok = gradient(R, sa, sb, da, db, gap, version == BEFORE)
        out[i, 0] = ga if ok else math.nan
        out[i, 1] = gb if ok else math.nan
    return out


# The circle's points as they were found before 2026-12-24: sorted by np.sort, moved round
# the circle by np.concatenate and np.append, and F evaluated twice at each. Kept as the
# peer of today's contour.circle_points, which gives the same points and values to the bit
# (tests/test_collision_accuracy.py) in less time (benchmarks/collision_probability.py).


@numba.njit(cache=True, error_model="numpy")
def circle_points_before(R, sa, sb, da, db, gap):
    angles = np.empty(16)
    n = contour.critical_angles(R, da, db, gap, angles, False)
    for j in range(n):
        angles[j] = angles[j] % TWO_PI
    pts = np.sort(angles[:n])
    first, largest = 0, contour.mahalanobis(pts[0], R, sa, sb, da, db)
    for j in range(1, n):
        f = contour.mahalanobis(pts[j], R, sa, sb, da, db)
        if f > largest:
            first, largest = j, f
    pts = np.concatenate((pts[first:], pts[:first] + TWO_PI))
    pts = np.append(pts, pts[0] + TWO_PI)
    values = np.empty(pts.shape[0])
    for j in range(pts.shape[0]):
        values[j] = contour.mahalanobis(pts[j], R, sa, sb, da, db)
    return pts, values


@numba.njit(cache=True, error_model="numpy")
def circle_setup_of_all(mu, cov, radius, graded, before):
    """The circle's points (by today's contour.circle_points, or with ``before`` by
    :func:`circle_points_before`), then its runs at the gradient's level (F_min +
    2·contour.DROP, by contour.circle_runs), for every case of a flat batch; returns per
    case the number of points and of runs, and the sum of the points, F values and break
    points (a fingerprint; tests/test_collision_accuracy.py compares the points bit by bit)."""
    n = radius.shape[0]
    out = np.empty((n, 3))
    for i in range(n):
        k, R, sa, sb, uax, uay, da, db, gap, edge = _frames(mu, cov, radius, i)
        if before:
            pts, values = circle_points_before(R, sa, sb, da, db, gap)
        else:
            pts, values = contour.circle_points(R, sa, sb, da, db, gap, False)
        level = values.min() + 2.0 * contour.DROP
        breaks, offsets, counts, lows, runs = contour.circle_runs(pts, values, level, graded, R, sa, sb, da, db)
        total = pts.sum() + values.sum()
        for r in range(runs):
            total += lows[r] + breaks[offsets[r]:offsets[r] + counts[r]].sum()
        out[i, 0], out[i, 1], out[i, 2] = pts.shape[0], runs, total
    return out


@numba.njit(cache=True, error_model="numpy")
def hermite_before(kind, centre, sigma, params, n0, n1):
    """contour._hermite as it was before 2026-12-24: each weight times e^{x²/2} formed at
    every node (today's takes them from a table made once, contour._GH_WE)."""
    a = b = c = 0.0
    for i in range(n0, n1):
        x = contour._GH_X[i]
        v0, v1, v2 = contour.integrand(kind, centre + sigma * x, params)
        w = contour._GH_W[i] * math.exp(0.5 * x * x) * sigma
        a += w * v0
        b += w * v1
        c += w * v2
    return a, b, c


@numba.njit(cache=True, error_model="numpy")
def hermite_windows(mu, cov, radius):
    """Where the gradient's Gauss–Hermite rules are centred on every case of a flat batch:
    (n, 8) rows (centre, σ, R, σ_a, σ_b, d_a, d_b, F_min) of its main window (that of its
    lowest F, at the gradient's level), σ = 0 where there is none."""
    n = radius.shape[0]
    out = np.zeros((n, 8))
    for i in range(n):
        k, R, sa, sb, uax, uay, da, db, gap, edge = _frames(mu, cov, radius, i)
        pts, values = contour.circle_points(R, sa, sb, da, db, gap, False)
        fmin = values.min()
        breaks, offsets, counts, lows, runs = contour.circle_runs(pts, values, fmin + 2.0 * contour.DROP, False,
                                                                  R, sa, sb, da, db)
        if runs == 0:
            continue
        main = 0
        for r in range(1, runs):
            if lows[r] < lows[main]:
                main = r
        run = breaks[offsets[main]:offsets[main] + counts[main]]
        centre, best = run[0], math.inf
        for j in range(counts[main]):
            f = contour.mahalanobis(run[j], R, sa, sb, da, db)
            if f < best:
                best, centre = f, run[j]
        sigma = (run[counts[main] - 1] - run[0]) / (2.0 * math.sqrt(2.0 * contour.DROP))
        out[i, 0], out[i, 1] = centre, sigma
        out[i, 2], out[i, 3], out[i, 4], out[i, 5], out[i, 6], out[i, 7] = R, sa, sb, da, db, fmin
    return out


@numba.njit(cache=True, error_model="numpy")
def hermite_sums(windows, before):
    """Both Gauss–Hermite rules (20 and 32 nodes) of the gradient on each of
    :func:`hermite_windows`' windows, by today's contour._hermite or (``before``)
    :func:`hermite_before`: (n, 6), the three sums of each rule."""
    n = windows.shape[0]
    out = np.zeros((n, 6))
    for i in range(n):
        centre, sigma = windows[i, 0], windows[i, 1]
        params = windows[i, 2:8].copy()
        for rule in range(2):
            n0, n1 = (0, 20) if rule == 0 else (20, 52)
            if before:
                s = hermite_before(contour.GRADIENT, centre, sigma, params, n0, n1)
            else:
                s = contour._hermite(contour.GRADIENT, centre, sigma, params, n0, n1)
            out[i, 3 * rule], out[i, 3 * rule + 1], out[i, 3 * rule + 2] = s
    return out
