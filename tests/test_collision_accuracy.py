"""Accuracy of eq. (12) against independent references (issue: relative error <= 1e-9 for
1e-12 <= p <= 1 - 1e-9, condition numbers to 1e4, radius 0.01σ to 100σ, zero offset)."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest

from papf.planning import collision_probability, collision_probability_gradient
from papf.planning.general import probability_of_all
from papf.planning.collision import _prepare
from references import (
    isotropic_probability,
    major_axis_probability,
    monte_carlo_probability,
    random_cases,
)

RTOL = 1e-9


def in_domain(p):
    return (p >= 1e-12) & (p <= 1 - 1e-9)


def _eigenframes(m, c, r):
    """Each case of a flat batch in its scaled eigenframe (papf.planning.general._scaled_frame):
    (i, R, σ_a, σ_b, d_a, d_b, gap, edge), a case at a time."""
    from papf.planning import general

    for i in range(len(r)):
        _, R, sa, sb, _, _, da, db, gap, edge = general._scaled_frame(m[i, 0], m[i, 1], c[i, 0, 0], c[i, 0, 1],
                                                                      c[i, 1, 1], r[i])
        yield i, R, sa, sb, da, db, gap, edge


@pytest.mark.parametrize("complement", [False, True])
def test_isotropic_matches_noncentral_chi_square(complement):
    # exact reference; radius from 0.01σ to 100σ, offsets from zero to far outside
    checked = 0
    for sigma in (0.3, 1.0, 2.5):
        for ratio in (0.01, 0.1, 0.5, 1.0, 2.0, 5.0, 20.0, 100.0):
            radius = ratio * sigma
            for offset in (0.0, 0.3 * radius, 0.99 * radius, radius, 1.5 * radius, radius + 3 * sigma, radius + 6 * sigma):
                p = isotropic_probability(offset, sigma, radius)
                if not in_domain(p):
                    continue
                want = isotropic_probability(offset, sigma, radius, complement=complement)
                mu = np.array([offset * 0.6, offset * 0.8])
                got = collision_probability(mu, sigma**2 * np.eye(2), radius, complement=complement)
                assert got == pytest.approx(want, rel=RTOL, abs=0.0), (sigma, ratio, offset)
                checked += 1
    assert checked > 100


def test_zero_offset_isotropic_is_closed_form():
    # hand-computed: P(|δ| <= R) = 1 - exp(-R²/2σ²) when μ_δ = 0
    for sigma, radius in [(1.0, 1.0), (2.0, 0.02), (0.5, 3.0)]:
        want = -np.expm1(-(radius**2) / (2 * sigma**2))
        assert collision_probability([0.0, 0.0], sigma**2 * np.eye(2), radius) == pytest.approx(want, rel=1e-12)
        q = collision_probability([0.0, 0.0], sigma**2 * np.eye(2), radius, complement=True)
        assert q == pytest.approx(np.exp(-(radius**2) / (2 * sigma**2)), rel=1e-12, abs=0.0)


def test_complement_keeps_its_digits_when_p_is_close_to_one():
    # q = 1e-9 .. 1e-6 would lose most digits as 1 - p in floating point
    sigma = 1.0
    for radius in (7.0, 6.5, 6.0, 5.5):
        want = isotropic_probability(0.0, sigma, radius, complement=True)
        got = collision_probability([0.0, 0.0], np.eye(2), radius, complement=True)
        assert got == pytest.approx(want, rel=RTOL, abs=0.0)
        assert 1e-11 < want < 1e-6


def test_general_covariances_match_scipy_quad_along_the_other_axis():
    rng = np.random.default_rng(2026)
    mu, cov, radius = random_cases(rng, 600)
    sigma_minor = np.sqrt(np.linalg.eigvalsh(cov)[:, 0])
    # scipy's quad is itself reliable only up to about R = 50 σ_minor (checked with mpmath
    # below for the rest of the range)
    mu, cov, radius = (a[radius <= 50 * sigma_minor] for a in (mu, cov, radius))
    p = collision_probability(mu, cov, radius)
    q = collision_probability(mu, cov, radius, complement=True)
    checked = 0
    for i in np.flatnonzero(in_domain(p)):
        assert p[i] == pytest.approx(major_axis_probability(mu[i], cov[i], radius[i]), rel=RTOL, abs=0.0)
        assert q[i] == pytest.approx(major_axis_probability(mu[i], cov[i], radius[i], complement=True), rel=RTOL, abs=0.0)
        checked += 1
    assert checked > 200


def _mp_minor_axis(mu, cov, radius, complement):
    """30-digit reference: mpmath quadrature of the minor-axis form, split finely."""
    mpmath.mp.dps = 30
    evals, evecs = np.linalg.eigh(cov)
    sa, sb = (mpmath.sqrt(mpmath.mpf(float(v))) for v in evals)
    da, db = mpmath.mpf(float(mu @ evecs[:, 0])), abs(mpmath.mpf(float(mu @ evecs[:, 1])))
    R = mpmath.mpf(float(radius))

    def f(t):
        h = mpmath.sqrt(max(R * R - t * t, 0))
        hi, lo = mpmath.ncdf((h - db) / sb), mpmath.ncdf((-h - db) / sb)
        return mpmath.npdf(t, da, sa) * ((1 - hi + lo) if complement else (hi - lo))

    lo_t, hi_t = max(-R, da - 12 * sa), min(R, da + 12 * sa)
    points = sorted({-R, R, *(lo_t + (hi_t - lo_t) * k / 60 for k in range(61))}) if lo_t < hi_t else [-R, R]
    value = mpmath.quad(f, points)
    if complement:
        value += mpmath.ncdf((-R - da) / sa) + mpmath.ncdf((da - R) / sa)
    return float(value)


@pytest.mark.parametrize(
    "condition, ratio, offset, complement",
    [
        (1e4, 100.0, 0.0, False), (1e4, 100.0, 0.5, True), (1e3, 80.0, 0.9, False),
        (50.0, 100.0, 0.99, False), (50.0, 100.0, 0.99, True), (1.0, 100.0, 1.01, False),
        (1e4, 60.0, 1.2, False), (300.0, 90.0, 0.3, True),
    ],
)
def test_hard_cases_match_30_digit_mpmath(condition, ratio, offset, complement):
    # R up to 100 σ_minor, where fixed rules fail (docs/collision-probability.md, point 1)
    sa = 0.05
    sb = sa * np.sqrt(condition)
    angle = 0.7
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    cov = rot @ np.diag([sb**2, sa**2]) @ rot.T
    cov = 0.5 * (cov + cov.T)
    radius = ratio * sa
    mu = offset * radius * np.array([np.cos(1.1), np.sin(1.1)])
    want = _mp_minor_axis(mu, cov, radius, complement)
    p = collision_probability(mu, cov, radius)
    assert in_domain(p)
    assert collision_probability(mu, cov, radius, complement=complement) == pytest.approx(want, rel=RTOL, abs=0.0)


@pytest.mark.parametrize(
    "mu, cov, radius",
    [
        ((12 - 6, 9 - 6), [[3.6, 1.2], [1.2, 2.4]], 5.0),  # the paper's O1 seen from (6, 6)
        ((3.0, -1.0), [[3.6, -1.2], [-1.2, 2.4]], 5.0),
        ((1.0, 0.5), [[4.0, 1.9], [1.9, 1.0]], 1.5),
        ((0.0, 0.0), [[0.5, 0.0], [0.0, 5.0]], 1.0),
    ],
)
def test_monte_carlo_within_four_standard_errors(mu, cov, radius):
    rng = np.random.default_rng(7)
    estimate, se = monte_carlo_probability(np.array(mu), np.array(cov), radius, rng, 2_000_000)
    assert abs(collision_probability(mu, cov, radius) - estimate) <= 4 * se


@pytest.mark.statistical
@pytest.mark.parametrize("cases", ["domain", "elongated"])
def test_fast_path_and_chord_method_agree_on_a_large_sample(cases):
    # two independent formulations (rays from the mean; the general method: chords along the
    # minor axis, and the contour for q near 1) over
    # 2e5 cases of the whole domain, and 2e5 of the speed issue's elongated set (condition
    # numbers to 1e3, the ray rule's up to 50); every case the fast path certifies must agree
    from references import elongated_cases

    rng = np.random.default_rng(11 if cases == "domain" else 12)
    _, mu, cov, radius = _prepare(*(random_cases if cases == "domain" else elongated_cases)(rng, 200_000))
    for complement in (False, True):
        fast = collision_probability(mu, cov, radius, complement=complement)
        chord = probability_of_all(mu, cov, radius, complement)
        p = chord if not complement else probability_of_all(mu, cov, radius, False)
        keep = in_domain(p)
        rel = np.abs(fast[keep] / chord[keep] - 1)
        assert rel.max() <= RTOL, np.sort(rel)[-5:]


@pytest.mark.statistical
def test_chord_rule_agrees_with_the_rule_it_replaced():
    # issue 15 replaced the chord rule's golden-section search, bisections and adaptive
    # Gauss-Kronrod by a slope search, Newton steps and the trapezoid rule in s; on the
    # accuracy domain, the elongated domain and the tracked regime, p and q must agree
    # with the previous rule (tests/previous_chords.py, ~1e-15 from mpmath where checked)
    # far inside the 1e-9 promised: q is taken as 1 - p up to p = 0.99
    from previous_chords import previous_collision_probability
    from references import elongated_cases, tracked_cases

    rng = np.random.default_rng(23)
    batches = (random_cases(rng, 40_000), elongated_cases(rng, 40_000), tracked_cases(rng, 10_000))
    for mu, cov, radius in batches:
        p = collision_probability(mu, cov, radius)
        for complement in (False, True):
            now = collision_probability(mu, cov, radius, complement=complement)
            before = previous_collision_probability(mu, cov, radius, complement=complement)
            keep = in_domain(p)
            assert np.isfinite(before[keep]).all()
            rel = np.abs(now[keep] / before[keep] - 1)
            assert rel.max() <= 1e-10, np.sort(rel)[-5:]


def test_complement_whose_window_wraps_round_angle_zero():
    # q for a mean inside the disk whose window around the least Mahalanobis distance on
    # the circle spans θ = 0 of the eigenframe: the contour method cut it there and the
    # adaptive rule returned 2.2e-8 too much (found by comparing issue 15's rules with the
    # previous ones); the circle now starts at its largest F
    mu = np.array([1.600029803094751, 2.3665047714604843])
    cov = np.array([[0.5135082611909061, -0.003432302476829284], [-0.003432302476829284, 0.5626749787111072]])
    radius = 6.697963561606814
    # (collision_probability takes this case by the ray rule; the general method, which
    # takes such q where the ray rule does not certify, is called alone)
    want = _mp_minor_axis(mu, cov, radius, True)
    _, m, c, r = _prepare(mu[None], cov[None], radius)
    assert probability_of_all(m, c, r, False)[0] > 0.99  # q is integrated directly
    assert probability_of_all(m, c, r, True)[0] == pytest.approx(want, rel=RTOL, abs=0.0)
    assert collision_probability(mu, cov, radius, complement=True) == pytest.approx(want, rel=RTOL, abs=0.0)


def test_the_general_method_goes_straight_to_q_where_a_bound_puts_p_above_0995_with_the_same_bits():
    """Where the mean is inside the disk and its boundary at least √(2 ln 200) σ_major away,
    the general method integrates q only (p > 0.995 by the far-field bound), instead of
    integrating p first and then discarding it for q: the same values, bit for bit, as the
    code path before (tests/references.py previous_general_probability), on both sides of
    that bound and of p = 0.99, for sharp to broad and round to elongated beliefs."""
    from papf.planning.general import SURELY_INSIDE

    from references import previous_general_probability, rotated_covariances

    rng = np.random.default_rng(1215)
    n = 6000
    radius = rng.uniform(0.5, 10.0, n)
    sa = radius / 10 ** rng.uniform(0.2, 3.0, n)
    sb = sa * np.sqrt(10 ** rng.uniform(0.0, 4.0, n))
    cov = rotated_covariances(sa, sb, rng.uniform(0, np.pi, n))
    gap = sb * rng.uniform(0.0, 6.0, n)  # the boundary's distance from the mean, in σ_major
    distance = np.clip(radius - gap, 0.0, None)
    bearing = rng.uniform(0, 2 * np.pi, n)
    mu = np.stack([distance * np.cos(bearing), distance * np.sin(bearing)], axis=-1)
    _, m, c, r = _prepare(mu, cov, radius)
    now = probability_of_all(m, c, r, False)
    before = previous_general_probability(m, c, r)
    shortcut = (distance < radius) & ((radius - distance) ** 2 >= 2.0 * sb**2 * SURELY_INSIDE)
    assert 1500 < shortcut.sum() < n - 1500  # both sides of the bound are well covered
    assert ((before > 0.99) & ~shortcut).sum() > 300  # and p > 0.99 without the shortcut
    assert np.all(before[shortcut] > 0.995)
    np.testing.assert_array_equal(now, before)


def test_q_is_integrated_at_once_where_a_rectangle_in_the_disk_bounds_it_below_0_0099_with_the_same_bits():
    """An elongated belief whose mean is inside the disk, the circle 2-3 σ_major away along
    its major axis: p is about 0.99-0.999, the far-field bound (q ≤ e^{-ρ²/2}, 0.015 at
    2.9 σ_major) cannot tell that p > 0.99, and the general method integrated p along the
    chords only to discard it and integrate q around the circle (about 20 µs, the slowest
    cases of the benchmark's sets). The mass outside a rectangle inscribed in the disk
    (papf.planning.general.complement_bound) bounds q closely there (a median 1.23 times q
    where q is 1e-4 to 0.02 here); where it is below 0.0099, q is integrated at once.
    Checked on 6,000 cases of another seed: the bound is never below q, it certifies 1,058
    cases the far-field bound does not (372 it does), and p is the same bits as the code
    path that always integrated p first (tests/references.py previous_general_probability)."""
    from papf.planning import general

    from references import previous_general_probability, rotated_covariances

    rng = np.random.default_rng(1223)
    n = 6000
    radius = rng.uniform(0.5, 10.0, n)
    sb = radius / rng.uniform(1.5, 4.5, n)  # the circle 1.5-4.5 σ_major from the centre
    sa = sb / np.sqrt(10 ** rng.uniform(0.5, 4.0, n))
    cov = rotated_covariances(sa, sb, theta := rng.uniform(0, np.pi, n))
    # the mean off the centre by up to 1 σ_major along the major axis and 60 σ_minor across
    along, across = sb * rng.uniform(-1.0, 1.0, n), sa * rng.uniform(-60.0, 60.0, n)
    major = np.stack([np.cos(theta), np.sin(theta)], axis=-1)  # rotated_covariances' major axis
    minor = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
    mu = along[:, None] * major + across[:, None] * minor
    _, m, c, r = _prepare(mu, cov, radius)
    q = probability_of_all(m, c, r, True)
    bounds, old_rule = np.full(n, np.inf), np.zeros(n, bool)
    for i, R, a, b, da, db, _, edge in _eigenframes(m, c, r):
        if edge < 0.0:
            bounds[i] = general.complement_bound(R, a, b, da, db, edge)
            old_rule[i] = edge * edge >= 2.0 * b * b * general.SURELY_INSIDE
    inside = np.isfinite(bounds)
    assert np.all(bounds[inside] >= q[inside] * (1.0 - 1e-9))
    near = inside & (q > 1e-4) & (q < 0.02)  # where it decides
    assert np.median(bounds[near] / q[near]) <= 1.5
    certified = inside & (bounds <= general.SURELY_INSIDE_Q)
    assert (certified & ~old_rule).sum() >= 800
    np.testing.assert_array_equal(probability_of_all(m, c, r, False), previous_general_probability(m, c, r))


def test_a_window_whose_peak_is_negligible_is_bounded_and_left_out_with_the_same_bits():
    """Where F, the squared Mahalanobis distance along the circle, has a second minimum
    just under the windows' cut (the density there e^{-60} or less of the main window's),
    that window's ends have not fallen far below its own peak: the Gauss–Hermite and
    trapezoid rules did not certify it, and every window of the case was integrated again
    by the adaptive rule (about 100 µs instead of 5-30). Its integral is bounded and left
    out instead (papf.planning.contour._negligible): the quick rules now certify those
    cases, q and ∇p are the same bits as the code before with today's rules
    (tests/previous_contour.py, TODAYS_RULES) on every case of the batch, and q is within
    1e-9 of 30-digit mpmath where it is used and promised (0.99 < p <= 1 - 1e-9)."""
    import previous_contour
    from papf.planning import contour

    from references import tracked_cases

    rng = np.random.default_rng(1220)
    domain = tuple(np.ascontiguousarray(a) for a in random_cases(rng, 6000))
    for cases in (domain, tracked_cases(rng, 6000)):
        m, c, r = (np.ascontiguousarray(a) for a in cases)
        fixed = {0: [], 1: []}
        for i, R, sa, sb, da, db, gap, edge in _eigenframes(m, c, r):
            for which in (0, 1) if edge < 0.0 else (1,):
                before = previous_contour._integrate(which, R, sa, sb, da, db, gap, False, False)[3]
                now = contour._integrate(which, R, sa, sb, da, db, gap, False, contour.HERMITE_Q_FROM)[3]
                assert now or not before  # nothing the quick rules certified is lost
                if now and not before:
                    fixed[which].append(i)
        assert len(fixed[1]) >= 15  # the gradient's quick rules now certify these
        today, rules = previous_contour.TODAY, previous_contour.TODAYS_RULES
        np.testing.assert_array_equal(previous_contour.complement_of_all(m, c, r, today),
                                      previous_contour.complement_of_all(m, c, r, rules))
        now, before = (previous_contour.gradient_of_all(m, c, r, version) for version in (today, rules))
        finite = np.isfinite(before).all(axis=1)  # and where it did not converge, the result rounds to 0
        np.testing.assert_array_equal(now[finite], before[finite])
        assert np.all(now[~finite] == 0.0)
        if cases is domain:
            fixed_q = fixed[0]
    m, c, r = domain
    # where q is used (p > 0.99) and promised its accuracy (p <= 1 - 1e-9)
    used = [i for i in fixed_q if 0.99 < probability_of_all(m[i:i + 1], c[i:i + 1], r[i:i + 1])[0] <= 1 - 1e-9]
    assert len(used) >= 4
    for i in used[:4]:
        want = _mp_minor_axis(m[i], c[i], r[i], True)
        assert probability_of_all(m[i:i + 1], c[i:i + 1], r[i:i + 1], True)[0] == pytest.approx(want, rel=RTOL, abs=0.0)


def test_q_skips_the_gauss_hermite_rules_where_they_never_agree_with_the_same_bits():
    """q's integrand around the circle, e^{-F/2} (R - d·u)/F, has the factor 1/F, whose
    poles come near the real axis when a run's lowest F is small: there the Gauss-Hermite
    rules of 20 and 32 nodes were never seen to agree (0 of 32,397 runs with lowest F <= 10
    in the sets of benchmarks/collision_probability.py, seed 2026), and each such run paid
    their 52 evaluations before the trapezoid rule certified it. Such a run now goes
    straight to the trapezoid rule (papf.planning.contour.HERMITE_Q_FROM). On other cases
    (seed 1221; the elongated, accuracy-domain and tracked sets): the rules, tried on such
    runs, never agree; not tried, they report no agreement and no value; and q is the same
    bits as today's code with the rules tried on every run (tests/previous_contour.py
    HERMITE_EVERYWHERE)."""
    import previous_contour
    from papf.planning import contour

    from references import elongated_cases, tracked_cases

    rng = np.random.default_rng(1221)
    low_runs = 0
    for cases in (elongated_cases(rng, 3000), random_cases(rng, 3000), tracked_cases(rng, 3000)):
        m, c, r = (np.ascontiguousarray(a) for a in cases)
        for i, R, sa, sb, da, db, gap, edge in _eigenframes(m, c, r):
            if not edge < 0.0:
                continue
            pts, values = contour.circle_points(R, sa, sb, da, db, gap, False)
            fmin = values.min()
            breaks, offsets, counts, lows, runs = contour.circle_runs(pts, values, fmin + 2.0 * contour.DROP, False,
                                                                      R, sa, sb, da, db)
            params = np.array([R, sa, sb, da, db, fmin])
            tolerance = contour.hermite_tolerance(R, sa, fmin)
            for k in range(runs):
                if lows[k] > contour.HERMITE_Q_FROM:
                    continue
                run = breaks[offsets[k]:offsets[k] + counts[k]]
                low_runs += 1
                assert not contour._bump(0, params, run, counts[k], tolerance, previous_contour.ALWAYS)[2]
                assert contour._bump(0, params, run, counts[k], tolerance, contour.HERMITE_Q_FROM) == (0.0, 0.0, False)
        np.testing.assert_array_equal(previous_contour.complement_of_all(m, c, r, previous_contour.TODAY),
                                      previous_contour.complement_of_all(m, c, r, previous_contour.HERMITE_EVERYWHERE))
    assert low_runs >= 2000


def test_the_circles_points_and_the_gauss_hermite_sums_are_the_same_bits_as_before_they_were_trimmed():
    """The circle's points are sorted in place and F evaluated once at each point before
    the circle's turn (contour.circle_points), where the code before sorted with np.sort,
    moved them round the circle with np.concatenate and np.append and evaluated F twice
    (tests/previous_contour.py circle_points_before): about a quarter of the circle's setup
    (benchmarks/collision_probability.py, "circle setup"). The Gauss–Hermite rules take
    their weights times e^{x²/2} from a table made once by the same compiled exp
    (contour._GH_WE), where they formed that product at every node
    (previous_contour.hermite_before). On 9,000 cases of another seed (elongated, accuracy
    domain, tracked) the points and their F are those of the code before, bit for bit, so
    are the windows found from them, and so are both rules' sums on each case's main
    window."""
    from papf.planning import contour

    import previous_contour
    from references import elongated_cases, tracked_cases

    rng = np.random.default_rng(1226)
    points = 0
    for cases in (elongated_cases(rng, 3000), random_cases(rng, 3000), tracked_cases(rng, 3000)):
        m, c, r = (np.ascontiguousarray(a) for a in cases)
        for i, R, sa, sb, da, db, gap, _ in _eigenframes(m, c, r):
            pts, values = contour.circle_points(R, sa, sb, da, db, gap, False)
            pts_before, values_before = previous_contour.circle_points_before(R, sa, sb, da, db, gap)
            np.testing.assert_array_equal(pts, pts_before)
            np.testing.assert_array_equal(values, values_before)
            points += len(pts)
        np.testing.assert_array_equal(previous_contour.circle_setup_of_all(m, c, r, True, False),
                                      previous_contour.circle_setup_of_all(m, c, r, True, True))
        windows = previous_contour.hermite_windows(m, c, r)
        sums = previous_contour.hermite_sums(windows, False)
        np.testing.assert_array_equal(sums, previous_contour.hermite_sums(windows, True))
        assert np.count_nonzero(sums[:, 2]) >= 0.9 * len(r)  # each rule's ∮ e^{-F/2}: a main window found
    assert points >= 9000 * 8


def test_the_critical_points_found_by_newton_steps_are_the_bisections_to_rounding():
    """Every critical point of F on the circle is the root of a branch of Eberly's secular
    function, decreasing and convex on its bracket. Geometric bisection took 50-odd steps
    for each, 3.4 µs for the four of a case with a second minimum, a quarter of the time
    around the circle of the slowest cases; Newton's steps from the bracket's low end, once
    bisection has brought it within a factor 2 (papf.planning.contour._root), take 5 or 6.
    The window's ends and graded break points, found by bisection to 1e-3 of their distance
    from the stretch's low end, are now found by false position (contour._level_point).
    On 9,000 cases of another seed the angles are the bisection's (bisection_only, the code
    before) within 1e-10 rad, and the level points within 2e-3 of that distance of the
    bisection's, each beyond its level; at the edges of the domain, a bracket spanning a thousand
    binades and double roots at the astroid's edge, each root is a root to rounding
    (the secular function within 4 ulps of 0) and within the double root's own
    conditioning of the bisection's."""
    from papf.planning import contour

    from references import elongated_cases, tracked_cases

    rng = np.random.default_rng(1222)
    roots = level_points = 0
    for cases in (elongated_cases(rng, 3000), random_cases(rng, 3000), tracked_cases(rng, 3000)):
        m, c, r = cases
        for i, R, sa, sb, da, db, gap, _ in _eigenframes(m, c, r):
            now, before = np.empty(16), np.empty(16)
            n = contour.critical_angles(R, da, db, gap, now, False)
            assert contour.critical_angles(R, da, db, gap, before, True) == n
            difference = np.abs(np.angle(np.exp(1j * (now[:n] - before[:n]))))
            assert difference.max() <= 1e-10, i
            roots += n - 4  # less the four axis points
            if i % 10 == 0:  # and the level points (window ends, graded breaks) by false position
                pts, values = contour.circle_points(R, sa, sb, da, db, gap, False)
                level = values.min() + 2.0 * contour.DROP
                for j in range(len(pts) - 1):
                    if pts[j + 1] <= pts[j] or min(values[j], values[j + 1]) > level:
                        continue
                    args = (pts[j], pts[j + 1], values[j], values[j + 1], level, True, R, sa, sb, da, db)
                    fast, k, f_low = contour.stretch_piece(*args, False)
                    slow, k_slow, _ = contour.stretch_piece(*args, True)
                    low = pts[j] if values[j] <= values[j + 1] else pts[j + 1]
                    assert k == k_slow and np.all(np.abs(fast[:k] - slow[:k]) <= 2e-3 * np.abs(slow[:k] - low) + 1e-15)
                    away = sorted((abs(t - low), contour.mahalanobis(t, R, sa, sb, da, db)) for t in fast[:k] if t != low)
                    ends = [f for _, f in away]  # F at the graded breaks, then at the window's end
                    targets = [f_low + step for step in (2.0, 8.0, 32.0, 128.0)][:len(ends) - 1] + [level]
                    assert all(f > t or t >= max(values[j], values[j + 1]) for f, t in zip(ends, targets))
                    level_points += len(ends)
    assert roots >= 15_000 and level_points >= 2000
    eps = np.finfo(float).eps
    for B in (1e-300, 1e-200, 1e-30, 1e-8):  # brackets [B, ~0.5] across up to 1000 binades
        top = math.hypot(0.5, B)
        x, y = contour._root(0, B, top, 0.5, B, False), contour._root(0, B, top, 0.5, B, True)
        assert abs(contour._secular(0, x, 0.5, B)) <= 4 * eps and x == pytest.approx(y, rel=1e-14)
    A = 0.3
    for gap in (1e-3, 1e-6, 1e-9, 1e-12, 1e-15):  # inside the astroid by ``gap``: a double root as it closes
        a3 = A ** (2.0 / 3.0)
        b3 = 1.0 - gap - a3
        B, top = b3 ** 1.5, b3 / (a3 + b3)
        x, y = contour._root(2, B, top, A, B, False), contour._root(2, B, top, A, B, True)
        assert B <= x <= top and abs(contour._secular(2, x, A, B)) <= 4 * eps
        assert x == pytest.approx(y, rel=1e-7)  # a double root is known to about sqrt(eps) = 1.5e-8


def test_a_gradient_that_rounds_to_zero_is_not_integrated():
    """A sharp belief (condition number 5e5, σ 0.56 mm across and 0.39 m along) whose
    nearest point of the circle, in its own metric, is some 3,200 σ_minor away, while the
    circle is only about 5 σ_major away: the far-field bound (by σ_major) does not see that
    ∇p is e^{−5·10^6} = 0. Around the circle F − F_min then carries about 10^7 ulps of
    rounding, which the quick rules could not certify, and the adaptive rule took
    100 µs or more to return a value that the factor e^{−F_min/2} turned into 0 (tracked-regime
    cases of tests/references.py). Now the bound on the result is checked first."""
    import previous_contour
    from papf.planning import contour, general

    mu = np.array([-5.306082776100314, -3.80310031853874])  # case 1630 of tracked_cases(default_rng(2026), 20000)
    cov = np.array([[0.015394350993906973, -0.04611308980077377], [-0.04611308980077377, 0.1381327963832909]])
    R = 4.472212143543908
    _, Rs, a, b, _, _, da, db, gap, _ = general._scaled_frame(mu[0], mu[1], cov[0, 0], cov[0, 1], cov[1, 1], R)
    assert not previous_contour._integrate(1, Rs, a, b, da, db, gap, False, True)[3]  # the quick rules fail on the noise
    assert previous_contour.gradient(Rs, a, b, da, db, gap, True)[:2] == (0.0, 0.0)  # the adaptive rule's value, times 0
    I0, I1, fmin, ok = contour._integrate(1, Rs, a, b, da, db, gap, False, contour.HERMITE_Q_FROM)
    assert ok and (I0, I1) == (0.0, 0.0) and fmin > 1e7
    np.testing.assert_array_equal(collision_probability_gradient(mu, cov, R), [0.0, 0.0])


def test_the_gradient_at_the_disks_centre_is_zero_at_once():
    """With the mean at the disk's centre p(c + δ) = p(c − δ), so ∇p = 0. Around the circle
    its two components are sums that cancel to rounding noise, which the quick rules do not
    certify against their near-zero scale: for a near-round belief some 30 σ inside the
    disk (two such cases in 5,045 of the benchmark's elongated set, seed 7) the adaptive
    rule took 100–160 µs a case. The general method now returns 0 there at once
    (papf.planning.general.gradient_case), and so does the ray rule (papf.planning.rays,
    which returned ~1e-17 before). It is the limit of its neighbours: off the centre by δ
    and 2δ, on a belief of condition number 100, |∇p| doubles within 1 %."""
    from papf.planning import contour, general

    # the slower of the two, as the benchmark's generator drew it (tests/references.elongated_cases)
    cov = np.array([[2.391752386889681, 0.003954922260600739], [0.003954922260600739, 2.4551452634841175]])
    R = 45.69912199315282
    _, Rs, a, b, _, _, da, db, gap, _ = general._scaled_frame(0.0, 0.0, cov[0, 0], cov[0, 1], cov[1, 1], R)
    assert (da, db) == (0.0, 0.0)
    assert not contour._integrate(1, Rs, a, b, da, db, gap, False, contour.HERMITE_Q_FROM)[3]
    np.testing.assert_array_equal(collision_probability_gradient(np.zeros(2), cov, R), [0.0, 0.0])
    cov = np.array([[0.01, 0.0], [0.0, 1.0]])  # condition number 100: the general method
    R = 1.5
    np.testing.assert_array_equal(collision_probability_gradient(np.zeros(2), cov, R), [0.0, 0.0])
    for direction in (np.array([1.0, 0.0]), np.array([0.6, 0.8])):
        small, twice = (np.linalg.norm(collision_probability_gradient(k * 1e-4 * direction, cov, R))
                        for k in (1.0, 2.0))
        assert small > 0.0 and twice / small == pytest.approx(2.0, rel=0.01)


def test_the_gauss_hermite_rules_agree_within_the_integrands_own_rounding_noise():
    """A tracker's belief is 10^-3-10^-4 of R across, so e^{-F/2} on the circle carries
    about sqrt(F) eps R/sigma_minor of relative rounding noise (10^-12-10^-11): two
    Gauss-Hermite rules on different nodes differ by that much, and held to 10^-13 they
    sent nearly every such window on to the trapezoid rule (2 to 5 times the work). They
    are now held to that noise (papf.planning.contour.hermite_tolerance), capped at
    10^-11, a hundred times below the accuracy promised; a round belief keeps 10^-13. Here
    the windows of 200 tracked-regime cases: the rules agree within the new tolerance on
    most of them (against under 60 % within 10^-13), and the value they agree on is the
    trapezoid rule's within ten times that tolerance. (Accuracy against mpmath in the tracked regime is
    tests/test_collision_extremes.py's, unchanged.)"""
    from papf.planning import contour

    from references import tracked_cases

    assert contour.hermite_tolerance(10.0, 1.0, 5.0) == contour.HERMITE_RTOL
    assert contour.hermite_tolerance(1e5, 1.0, 1500.0) == contour.HERMITE_MAX == 1e-11
    mu, cov, r = tracked_cases(np.random.default_rng(1220), 200)
    agreed_now = agreed_before = windows = 0
    worst = 0.0
    for i, R, sa, sb, da, db, gap, _ in _eigenframes(mu, cov, r):
        angles = np.empty(16)
        n = contour.critical_angles(R, da, db, gap, angles, False)
        centre = min(angles[:n], key=lambda t: contour.mahalanobis(t, R, sa, sb, da, db))
        fmin = contour.mahalanobis(centre, R, sa, sb, da, db)
        level = fmin + 2.0 * contour.DROP
        a = contour._level_point(centre, centre - 0.5, level, R, sa, sb, da, db, False)
        b = contour._level_point(centre, centre + 0.5, level, R, sa, sb, da, db, False)
        params = np.array([R, sa, sb, da, db, fmin])
        breaks = np.array([a, centre, b])
        tolerance = contour.hermite_tolerance(R, sa, fmin)
        now = contour._bump(1, params, breaks, 3, tolerance, contour.HERMITE_Q_FROM)
        before = contour._bump(1, params, breaks, 3, contour.HERMITE_RTOL, contour.HERMITE_Q_FROM)
        windows += 1
        agreed_now += now[2]
        agreed_before += before[2]
        if now[2]:
            t0, t1, ok = contour._trapezoid(1, params, a, b)
            if ok:
                worst = max(worst, (abs(now[0] - t0) + abs(now[1] - t1)) / (tolerance * (abs(t0) + abs(t1))))
    assert agreed_now >= 0.85 * windows and agreed_before <= 0.6 * windows and worst <= 10.0


def _chord_cases(rng, n):
    """The eigenframe (R, σ_a, σ_b, d_a, d_b), a row each, of the chord cases of three
    batches of ``n`` (references.chord_cases): elongated, accuracy domain, tracked."""
    from references import chord_cases, elongated_cases, tracked_cases

    batches = (elongated_cases(rng, n), random_cases(rng, n), tracked_cases(rng, n))
    return np.concatenate([np.column_stack(chord_cases(*b)) for b in batches])


def test_the_chord_rules_mode_and_window_hold_with_the_curvature_bound():
    """ln f = ln φ_a + ln D(h(t)) has (ln f)'' ≤ −1/σ_a², so one slope g bounds the maximum
    (at most g²σ_a²/2 higher, within g σ_a²), which the mode search now uses to stop and to
    take its second point, and the window's search starts REACH σ_a from the mode instead
    of beyond the bracket (papf.planning.chords, 2026-12-20). On some 8,000 chord cases of
    another seed: the mode is within MODE_LOSS of the maximum (found by bisecting the
    slope's sign to rounding); each window end is a chord end or an outer bound (ln f at it
    below the level), no farther than REACH σ_a from the mode."""
    import numba

    from papf.planning import chords

    @numba.njit
    def true_maximum(lo, hi, R, sa, sb, da, db):
        a, b = lo, hi
        for _ in range(200):  # the slope decreases: bisect its sign
            mid = 0.5 * (a + b)
            if not a < mid < b:
                break
            if chords._log_f_slope(mid, R, sa, sb, da, db)[1] > 0.0:
                a = mid
            else:
                b = mid
        best = -math.inf
        for t in (lo, a, b, hi):
            best = max(best, chords._log_f_slope(t, R, sa, sb, da, db)[0])
        return best

    cases = _chord_cases(np.random.default_rng(1224), 6000)
    assert len(cases) >= 8000
    inside = 0
    for R, sa, sb, da, db in cases:
        lo, hi = chords.bracket(R, da)
        t_mode, peak = chords._mode(lo, hi, R, sa, sb, da, db)
        assert lo <= t_mode <= hi and peak >= true_maximum(lo, hi, R, sa, sb, da, db) - chords.MODE_LOSS
        t_lo, t_hi = chords.window(t_mode, peak, lo, hi, R, sa, sb, da, db)
        for end, chord_end in ((t_lo, -R), (t_hi, R)):
            assert abs(end - t_mode) <= chords.REACH * sa * (1 + 1e-12) or end == chord_end
            if end != chord_end:
                assert chords._log_f_slope(end, R, sa, sb, da, db)[0] <= peak - chords.DROP + 1e-9
                inside += 1
    assert inside >= 2000


@pytest.mark.statistical
def test_the_chord_rule_agrees_with_the_rule_before_its_curvature_bounds():
    """The chord rule with the curvature-bounded mode and window and the trapezoid rule from
    20 intervals against the rule before (tests/previous_chord_rule.py: a bracket search from
    both ends, windows from beyond the bracket, 8 intervals up): on some 20,000 chord cases
    of another seed, both certify every case. Where p ≤ 0.99, the value the general method
    returns (and q = 1 − p from it), p agrees within 1e-11 and q within 1e-10 (the rules'
    tolerance is 1e-13, or the integrand's noise of R/σ_a ulps); over all cases within
    2e-12 on 99.9 % of them and within 1e-9 on all. The largest differences, 1e-10 to 2e-10,
    are tracked-regime cases with p > 0.99 whose chords end at a cliff (as in the next
    test), where either rule can be off by that much, and where the general method
    integrates q around the circle instead."""
    import numba

    from papf.planning import chords
    from previous_chord_rule import chord_probability

    @numba.njit
    def both(cases, out):
        for i in range(cases.shape[0]):
            R, sa, sb, da, db = cases[i, 0], cases[i, 1], cases[i, 2], cases[i, 3], cases[i, 4]
            out[i, 0], out[i, 1] = chords.probability(R, sa, sb, da, db)
            out[i, 2], out[i, 3] = chord_probability(R, sa, sb, da, db)

    cases = _chord_cases(np.random.default_rng(1225), 18_000)  # 15,000 before the ray rule took more (2026-12-24)
    assert len(cases) >= 20_000
    out = np.empty((len(cases), 4))
    both(cases, out)
    assert out[:, 1].all() and out[:, 3].all()
    keep = out[:, 2] >= 1e-300
    rel = np.abs(out[keep, 0] / out[keep, 2] - 1)
    assert rel.max() <= 1e-9 and np.quantile(rel, 0.999) <= 2e-12, np.sort(rel)[-5:]
    returned = keep & (out[:, 2] <= 0.99)
    assert returned.sum() >= 15_000
    assert np.max(np.abs(out[returned, 0] / out[returned, 2] - 1)) <= 1e-11
    assert np.max(np.abs(out[returned, 0] - out[returned, 2]) / (1 - out[returned, 2])) <= 1e-10


def test_a_chord_cut_short_by_a_cliff_costs_no_accuracy_where_p_is_above_099():
    """A tracked belief (σ 0.49 and 0.84 m, R/σ_a = 7,100) whose chords end at a cliff: along
    the minor axis D(h(t)) falls from 1 to 0 within 0.05 m at t = 3457.0, 5.9 σ_a from the
    mean, and q = 1.95e-9. No trapezoid rule in s of a few dozen nodes resolves that cliff,
    and the nested rules can agree before they do: the chord rule's p is 7.5e-11 off here
    (the rule before, tests/previous_chord_rule.py, 3.1e-10), within the 1e-9 promised but
    not within its rules' tolerance. It does not reach the caller: with p above 0.99 the
    general method integrates q around the circle (papf.planning.contour), and p = 1 − q.
    Both are checked against the 40-digit value; the chord rule's p within 1e-9, the
    returned q within 1e-9 of q."""
    from papf.planning import chords

    case = (3462.616415206706, 0.48804797472721295, 0.8419266367985653, 3454.157322335982, 196.34673496287792)
    mpmath.mp.dps = 40
    R, sa, sb, da, db = (mpmath.mpf(x) for x in case)

    def outside(t):  # φ_a(t) P(|Y| > h(t)), Y ~ N(d_b, σ_b²)
        if abs(t) >= R:
            return mpmath.npdf(t, da, sa)
        h = mpmath.sqrt((R - t) * (R + t))
        return mpmath.npdf(t, da, sa) * (mpmath.ncdf((-h - db) / sb) + mpmath.ncdf((db - h) / sb))

    cliff = mpmath.sqrt(R * R - db * db)
    points = sorted([da - 20 * sa, da - 5 * sa, da, da + 2 * sa, cliff - 0.3, cliff - 0.05, cliff, cliff + 0.05,
                     cliff + 0.3, R, da + 20 * sa])
    q_want = mpmath.quad(outside, points, maxdegree=12)
    p_chord, ok = chords.probability(*case)
    assert ok and abs(p_chord / float(1 - q_want) - 1) <= 1e-9 and p_chord > 0.99
    # the same case through the general method, in the frame it was found in (axes x, y)
    mu, cov = np.array([[case[3], case[4]]]), np.array([[[case[1] ** 2, 0.0], [0.0, case[2] ** 2]]])
    q = probability_of_all(mu, cov, np.array([case[0]]), True)[0]
    assert q == pytest.approx(float(q_want), rel=1e-9, abs=0.0)


def _mp_chord_probability(R, sa, sb, da, db, dps=40):
    """p = ∫ φ_a(t) P(|Y| ≤ h(t)) dt in mpmath, split finely around the mean and at the
    cliff h = |d_b| where it lies near the mean."""
    mpmath.mp.dps = dps
    R, sa, sb, da, db = (mpmath.mpf(float(x)) for x in (R, sa, sb, da, abs(db)))

    def f(t):
        h = mpmath.sqrt(max((R - t) * (R + t), 0))
        return mpmath.npdf(t, da, sa) * (mpmath.ncdf((h - db) / sb) - mpmath.ncdf((-h - db) / sb))

    lo, hi = max(-R, da - 12 * sa), min(R, da + 12 * sa)
    points = {lo + (hi - lo) * k / 48 for k in range(49)}
    if db < R:
        cut = mpmath.sqrt((R - db) * (R + db))
        points |= {x for x in (cut, -cut) if lo < x < hi}
    return mpmath.quad(f, sorted(points))


def test_interior_chord_cases_are_taken_by_two_gauss_hermite_rules():
    """Where the chord's weight φ_a is centred at least 9 σ_a inside both chord ends and D
    has no cliff near its mean (papf.planning.chords.interior), p = E[D(h(T))] is taken by
    Gauss–Hermite rules of 10 and 16 nodes when they agree (chords.by_hermite, 2026-12-24),
    without the mode's search and the window. On the chord cases of another seed: a
    quarter of the elongated and accuracy-domain cases and most tracked ones are interior;
    the rules agree on at least 85 % of those (92 % here; the others are mostly tracked
    beliefs whose D falls steeply across the weight) and the chord rule returns their
    value; where p ≤
    0.99 (the value the general method returns, and q = 1 − p from it) it is the window
    rules' value within 1e-11, and q within 1e-10; p is within 1e-12 of 40-digit mpmath on
    a sample. The cliff case of the test above is not interior, and a D that falls by
    orders of magnitude across the weight makes the rules disagree."""
    import numba

    from papf.planning import chords

    @numba.njit
    def both(cases, out):
        for i in range(cases.shape[0]):
            R, sa, sb, da, db = cases[i, 0], cases[i, 1], cases[i, 2], cases[i, 3], cases[i, 4]
            out[i, 0] = chords.interior(R, sa, sb, da, db)
            out[i, 1], out[i, 2], _ = chords.by_hermite(R, sa, sb, da, db) if out[i, 0] else (math.nan, False, 0.0)
            out[i, 3], out[i, 4] = chords.probability(R, sa, sb, da, db)
            p, ok, t_mode, t_lo, t_hi, peak = chords.by_trapezoid(R, sa, sb, da, db)
            if not ok:
                p, ok = chords.adaptive_on_window(t_mode, t_lo, t_hi, peak, R, sa, sb, da, db)
            out[i, 5], out[i, 6] = p, ok

    cases = _chord_cases(np.random.default_rng(1227), 4000)
    out = np.empty((len(cases), 7))
    both(cases, out)
    interior, agreed = out[:, 0] > 0, out[:, 2] > 0
    assert interior.sum() >= 0.3 * len(cases) and agreed.sum() >= 0.85 * interior.sum()
    assert out[:, 4].all() and out[:, 6].all()
    np.testing.assert_array_equal(out[agreed, 3], out[agreed, 1])  # the rule's value is returned
    p, window_p = out[agreed, 1], out[agreed, 5]
    returned = window_p <= 0.99
    assert returned.sum() >= 1000
    assert np.max(np.abs(p[returned] / window_p[returned] - 1)) <= 1e-11
    assert np.max(np.abs(p[returned] - window_p[returned]) / (1 - window_p[returned])) <= 1e-10
    for i in np.random.default_rng(1228).choice(np.flatnonzero(agreed), size=16, replace=False):
        assert abs(out[i, 1] / _mp_chord_probability(*cases[i]) - 1) <= 1e-12, cases[i]
    cliff = (3462.616415206706, 0.48804797472721295, 0.8419266367985653, 3454.157322335982, 196.34673496287792)
    assert not chords.interior(*cliff)
    # the mean's projection 20 σ_b beyond the chords: D falls from e^{-200} by e^{-9} across ±3 σ_a
    far = (50.0, 1.0, 2.0, 0.0, 90.0)
    assert chords.interior(*far) and not chords.by_hermite(*far)[1]
    p_far, ok = chords.probability(*far)
    assert ok and p_far == pytest.approx(float(_mp_chord_probability(*far)), rel=1e-12, abs=0.0)


def test_q_is_one_minus_the_chords_gauss_hermite_value_where_its_error_estimate_is_within_1e_10_of_q():
    """Where p > 0.99 and the chord rule's Gauss–Hermite rules agree on an interior case with
    a difference (or rounding noise) within 1e-10 of q, the general method takes q = 1 − p
    from them instead of integrating q around the circle (general.complement_from_chords,
    2026-12-24). On elongated beliefs inside the disk of another seed, their circle 1.5–4.5
    σ_major away: hundreds of cases with q from below 1e-4 to 0.0099 take it, and q is the
    circle's within 1e-11 on every one (both within 1e-9 of 40-digit mpmath on a sample of
    them, the chords' value within 1e-11); a case whose error estimate is above 1e-10 of q
    (a smaller q) still goes around the circle, and none that the general method does not
    try, its bound on q being below the chords' noise floor over 1e-10, would have been
    certified."""
    from papf.planning import contour, general

    from references import rotated_covariances

    rng = np.random.default_rng(1229)
    n = 4000
    radius = rng.uniform(0.5, 10.0, n)
    sb = radius / rng.uniform(1.5, 4.5, n)
    sa = sb / np.sqrt(10 ** rng.uniform(0.5, 4.0, n))
    cov = rotated_covariances(sa, sb, theta := rng.uniform(0, np.pi, n))
    along, across = sb * rng.uniform(-1.0, 1.0, n), sa * rng.uniform(-60.0, 60.0, n)
    major = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    minor = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
    mu = along[:, None] * major + across[:, None] * minor
    _, m, c, r = _prepare(mu, cov, radius)
    q = probability_of_all(m, c, r, True)
    taken, circle, chords_q, frames = [], [], [], []
    for i, R, a, b, da, db, gap, edge in _eigenframes(m, c, r):
        p_chords, by_chords = general.complement_from_chords(R, a, b, da, db)
        if by_chords:
            taken.append(i)
            chords_q.append(1.0 - p_chords)
            circle.append(contour.complement(R, a, b, da, db, gap)[0])
            frames.append((R, a, b, da, db))
    taken, circle, chords_q = np.array(taken), np.array(circle), np.array(chords_q)
    assert len(taken) >= 300 and q[taken].min() < 1e-4 and q[taken].max() > 0.009
    np.testing.assert_array_equal(q[taken], chords_q)  # the value returned is 1 − p from the chords
    assert np.max(np.abs(chords_q / circle - 1)) <= 1e-11
    for k in np.random.default_rng(1230).choice(len(taken), size=10, replace=False):
        want = 1 - _mp_chord_probability(*frames[k])
        assert abs(chords_q[k] / want - 1) <= 1e-11 and abs(circle[k] / want - 1) <= 1e-9, frames[k]
    # cases the rules agree on for p (within 1e-13 of it) but not for q (q too small against
    # their error estimate): around the circle
    declined = 0
    for i, R, a, b, da, db, gap, edge in _eigenframes(m, c, r):
        if edge < 0.0 and general.chords.interior(R, a, b, da, db):
            p_h, agreed, difference = general.chords.by_hermite(R, a, b, da, db)
            error = max(difference, general.chords.NOISE * (R / a) * p_h)  # at least the rounding noise
            if agreed and p_h > 0.99 and error > 1e-10 * (1.0 - p_h):
                assert not general.complement_from_chords(R, a, b, da, db)[1]
                assert q[i] == contour.complement(R, a, b, da, db, gap)[0]
                declined += 1
    assert declined >= 100
    # where complement_bound puts q below the chords' noise floor over 1e-10, the general
    # method does not try them (probability_case): no case it skips would have been certified
    skipped = 0
    for i, R, a, b, da, db, gap, edge in _eigenframes(m, c, r):
        if edge < 0.0:
            bound = general.complement_bound(R, a, b, da, db, edge)
            if general.COMPLEMENT_RTOL * bound < general.chords.NOISE * (R / a) * general.COMPLEMENT_FROM:
                assert not general.complement_from_chords(R, a, b, da, db)[1]
                skipped += 1
    assert skipped >= 100


def test_an_elongated_belief_inside_the_disk_is_taken_by_the_chords_gauss_hermite_rules_in_the_ray_rule():
    """The ray rule's p (not q) of a mean inside the disk, condition number at least
    rays.HERMITE_CONDITION (4), is first offered to the chord rule's Gauss–Hermite rules
    (general.interior_probability, 2026-12-24), where its own angular rule needs 130–290
    nodes. On elongated cases of another seed: hundreds are taken, each the rules' value
    exactly, within 1e-11 of the ray rule's own sum and within 1e-12 of 40-digit mpmath on
    a sample; q keeps the ray rule's sum, and so does p below that condition number."""
    import numba

    from references import elongated_cases

    from papf.planning import general, rays

    @numba.njit
    def disk_rule(m, c, r, complement, out):  # the ray rule's own sum for a mean inside
        for i in range(r.shape[0]):
            sxx, sxy, syy = c[i, 0, 0], c[i, 0, 1], c[i, 1, 1]
            mm, k00, k01, k11 = rays._frame(m[i, 0], m[i, 1], sxx, sxy, syy, True)
            norm = 1.0 / (2.0 * math.pi * math.sqrt(sxx * syy - sxy * sxy))  # as rays.probability forms it
            value, ok = rays._disk(r[i], mm, k00, k01, k11, complement, rays.P_FLOOR / norm)
            out[i] = min(max(value * norm, 0.0), 1.0) if ok else math.nan

    _, m, c, r = _prepare(*elongated_cases(np.random.default_rng(1229), 20_000, max_condition=50.0))
    p, p_ok = np.empty(len(r)), np.empty(len(r), bool)
    q, q_ok = np.empty(len(r)), np.empty(len(r), bool)
    rays.probability(m, c, r, False, p, p_ok)
    rays.probability(m, c, r, True, q, q_ok)
    lam_max = 0.5 * (c[:, 0, 0] + c[:, 1, 1]) + np.hypot(0.5 * (c[:, 0, 0] - c[:, 1, 1]), c[:, 0, 1])
    det = c[:, 0, 0] * c[:, 1, 1] - c[:, 0, 1] ** 2
    gap = np.hypot(m[:, 0], m[:, 1]) - r
    inside = p_ok & q_ok & (gap < 0) & (gap * gap <= 2.0 * lam_max * rays.FAR_EXPONENT)
    hermite = np.zeros((len(r), 2))
    for i in np.flatnonzero(inside):
        hermite[i] = general.interior_probability(*m[i], c[i, 0, 0], c[i, 0, 1], c[i, 1, 1], r[i])
    elongated = inside & (lam_max**2 >= rays.HERMITE_CONDITION * det)
    taken = elongated & (hermite[:, 1] > 0)
    assert taken.sum() >= 500
    np.testing.assert_array_equal(p[taken], np.minimum(hermite[taken, 0], 1.0))  # (a sum of weights may round above 1)
    own_p, own_q = np.empty(len(r)), np.empty(len(r))
    disk_rule(m, c, r, False, own_p)
    disk_rule(m, c, r, True, own_q)
    assert np.max(np.abs(p[taken] / own_p[taken] - 1)) <= 1e-11
    np.testing.assert_array_equal(q[inside], own_q[inside])  # q: the ray rule's own sum
    round_ = inside & ~elongated
    assert round_.sum() >= 500
    np.testing.assert_array_equal(p[round_], own_p[round_])
    for i in np.random.default_rng(1230).choice(np.flatnonzero(taken), size=6, replace=False):
        _, R, sa, sb, _, _, da, db, _, _ = general._scaled_frame(*m[i], c[i, 0, 0], c[i, 0, 1], c[i, 1, 1], r[i])
        assert abs(p[i] / _mp_chord_probability(R, sa, sb, da, db) - 1) <= 1e-12, i


def test_the_chord_offsets_from_one_sine_and_one_cosine_keep_the_half_angle_forms_digits():
    """integrands.chord_offsets forms R − h = R sin² s/(1 + cos s) and R ∓ t = R cos² s/(1 ± sin s)
    (2026-12-24) instead of the half-angle sines: t − d_a, h and h − |d_b| are within a few
    ulps of R of the half-angle form's on chords over the whole circle (both are differences
    of terms of order R, so that is each form's own rounding), and within 4 ulps of R of
    40-digit mpmath at chord ends where t → ±R and h → 0, where the plain 1 − sin s loses
    every digit."""
    from references import half_angle_chord_offsets

    from papf.planning.integrands import chord_offsets

    before = half_angle_chord_offsets()
    rng = np.random.default_rng(1231)
    eps = np.finfo(float).eps
    worst = 0.0
    for _ in range(20_000):
        R = 10 ** rng.uniform(-2, 3)
        s = rng.uniform(-0.5, 0.5) * math.pi
        da, db = rng.uniform(-1.2, 1.2) * R, rng.uniform(-1.5, 1.5) * R
        now, then = chord_offsets(s, R, da, db), before(s, R, da, db)
        worst = max(worst, max(abs(a - b) for a, b in zip(now, then)) / (eps * R))
    assert worst <= 8.0, worst
    mpmath.mp.dps = 40
    for s in (0.5 * math.pi - 1e-9, -0.5 * math.pi + 3e-7, 1e-12, 1.2, -1.5):
        for R, da, db in ((3.0, 2.9999, 0.2), (3.0, -2.9999999, 2.99), (50.0, 0.0, 49.9)):
            x = mpmath.mpf(s)
            want = (R * mpmath.sin(x) - da, R * mpmath.cos(x), R * mpmath.cos(x) - abs(db))
            got = chord_offsets(s, R, da, db)
            for g, w in zip(got, want):
                assert abs(g - float(w)) <= 4 * eps * R, (s, R, da, db, g, w)
    # near a chord end the offsets are R(π/2 − s)²/2 and R(π/2 − s), a few ulps of themselves
    s = 0.5 * math.pi - 1e-6
    t_minus_da, h, _ = chord_offsets(s, 1.0, 1.0, 0.0)
    x = mpmath.mpf(s)
    assert abs(t_minus_da / float(mpmath.sin(x) - 1) - 1) <= 1e-14
    assert abs(h / float(mpmath.cos(x)) - 1) <= 1e-15


@pytest.mark.parametrize("mu, cov, radius", [
    # the mean 1.1 outside the circle (the cone): the 32-node sum within 1.1e-10, the 64-node
    # one 8.6e-10 off, the 128-node one exact; certified at 64 nodes when SANITY was 1e-9
    ([-87.10763015718959, -9.505849032345886], [[14.532232457146634, 2.5847775608844072], [2.5847775608844072, 3.907762945368046]],
     86.52427791185919),
    # means inside (the disk's sum): 1.0e-10 and 3.1e-11 off at 64 nodes when SANITY was 1e-9
    ([20.815124157242145, 56.588141014978085], [[20.932525548627517, 3.412297799325819], [3.412297799325819, 4.340569632274266]],
     70.99815713513583),
    ([4.7699010276445835, 10.68404491991378], [[3.7164141334145757, -0.5410524159323971], [-0.5410524159323971, 28.350122365218304]],
     18.134330198484406),
])
def test_the_ray_rule_does_not_pass_off_a_coarse_sum_that_is_accurate_by_luck(mu, cov, radius):
    """Three cases of the benchmark's batches (seeds 2026 and 99) whose trapezoid sums do
    not converge monotonically: a coarser sum happens to be closer than the next one, whose
    difference from it then looked like a geometric rate's last step. The ray rule now
    certifies them only where its sums agree to 1e-10 (rays.SANITY), within 1e-12 of 20-digit
    mpmath."""
    from references import mp_major_axis_probability

    from papf.planning import rays

    m, c, r = np.array([mu]), np.array([cov]), np.array([radius])
    out, certified = np.empty(1), np.empty(1, bool)
    rays.probability(m, c, r, False, out, certified)
    want = mp_major_axis_probability(np.array(mu), np.array(cov), radius, dps=20)
    assert certified[0]
    assert abs(out[0] / want - 1) <= 1e-12, (out[0], want)
    assert abs(collision_probability(np.array(mu), np.array(cov), radius) / want - 1) <= 1e-12


def test_the_ray_rule_takes_elongated_beliefs_outside_the_disk_up_to_condition_1e3():
    """The cone (mean outside the disk) is tried up to condition number 10³ where R ≤ 20
    σ_minor (rays.MAX_CONE_CONDITION, MAX_CONE_RATIO, 2026-12-24; 50 before). On 20,000
    such cases of another seed, a needle in angle among them (the major axis at the disk):
    every one is certified and within 1e-11 of the chord rule (1.8e-12 on 2·10⁶ when
    measured); and a belief past either limit, or with its mean inside, still goes to the
    general method."""
    from references import chord_rule_of_cases, cone_cases, mp_major_axis_probability

    from papf.planning import rays

    by_chords = chord_rule_of_cases()

    mu, cov, radius = cone_cases(np.random.default_rng(1232), 20_000)
    out, certified = np.empty(len(radius)), np.empty(len(radius), bool)
    rays.probability(mu, cov, radius, False, out, certified)
    want = np.empty(len(radius))
    by_chords(mu, cov, radius, want)
    assert certified.all()
    keep = want >= 1e-12
    assert keep.sum() >= 10_000
    assert np.max(np.abs(out[keep] / want[keep] - 1)) <= 1e-11
    q, q_certified = np.empty(len(radius)), np.empty(len(radius), bool)
    rays.probability(mu, cov, radius, True, q, q_certified)
    assert q_certified.all() and np.max(np.abs(q - (1.0 - out))) <= 1e-15
    # the needle itself: a 1:1000 belief 0.01 σ_minor outside, its major axis at the centre
    cov = np.array([[1.0, 0.0], [0.0, 1e-3]])  # σ_major 1 along x, σ_minor 0.0316
    for distance, r in ((0.2 + 1e-2 * 0.0316, 0.2), (0.6, 0.5), (5.0, 0.6)):
        for m, c in ((np.array([[distance, 0.0]]), cov[None]), (np.array([[0.0, -distance]]), cov[None, ::-1, ::-1])):
            rays.probability(m, np.ascontiguousarray(c), np.array([r]), False, out[:1], certified[:1])
            reference = mp_major_axis_probability(m[0], c[0], r, dps=20)
            assert reference > 1e-12 and certified[0], (distance, r)
            assert abs(out[0] / reference - 1) <= 1e-11, (distance, r, out[0], reference)
    for c, m, r in ((np.array([[1.0, 0.0], [0.0, 5e-4]]), [0.0, 1.0], 0.5),  # condition 2000
                    (np.array([[1.0, 0.0], [0.0, 1e-2]]), [0.0, 4.0], 3.0),  # R = 30 σ_minor
                    (np.array([[1.0, 0.0], [0.0, 1e-2]]), [0.0, 0.5], 1.0)):  # the mean inside
        rays.probability(np.array([m]), c[None], np.array([r]), False, out[:1], certified[:1])
        assert not certified[0]


def test_the_ray_rule_is_the_same_in_any_units_and_holds_tiny_p_to_an_absolute_floor():
    """The ray rule accepted its sums within 1e-22 of their unnormalised scale (rays.ATOL),
    a floor of 1e-22/(2π√|Σ|) on p in the caller's units: the same beliefs gave p 1.6 %
    apart in metres and in micrometres (σ of about 1e-6), and 7.6 % at 1e-12, for p above
    1e-12; and below the floor a p could be off by its whole size. Since 2026-12-24 the
    floor is on p itself (rays.P_FLOOR, 1e-24): on elongated cases of another seed, scaled
    by 10⁻³⁰ to 10³⁰, p ≥ 1e-12 is the same within 1e-11; p from 1e-15 up is within 1e-10
    of the general method (which keeps relative accuracy down to the smallest normal
    double) and a smaller p within 1e-23 of it (the floor bounds the error estimate, not the
    error: 5e-24 was measured), also through collision_probability; and
    where the strip bound (rays._strip_exponent) gives 0 at once, p rounds to 0."""
    from references import elongated_cases

    from papf.planning import rays

    mu, cov, radius = elongated_cases(np.random.default_rng(1233), 40_000)
    p = collision_probability(mu, cov, radius)
    keep = p >= 1e-12
    for scale in (1e-30, 1e-6, 1e6, 1e30):
        scaled = collision_probability(mu * scale, cov * scale**2, radius * scale)
        assert np.max(np.abs(scaled[keep] / p[keep] - 1)) <= 1e-11, scale  # the inputs' own rounding, amplified near the edge
    _, m, c, r = _prepare(mu, cov, radius)
    out, certified = np.empty(len(r)), np.empty(len(r), bool)
    rays.probability(m, c, r, False, out, certified)
    reference = probability_of_all(m, c, r, False)
    above = certified & (reference >= 1e-15)
    below = certified & (reference < 1e-15)
    assert below.sum() >= 2000
    assert np.max(np.abs(out[above] / reference[above] - 1)) <= 1e-10
    assert np.max(np.abs(out[below] - reference[below])) <= 10 * rays.P_FLOOR
    small = reference < 1e-15
    assert np.max(np.abs(p[small] - reference[small])) <= 10 * rays.P_FLOOR
    lam_max = 0.5 * (c[:, 0, 0] + c[:, 1, 1]) + np.hypot(0.5 * (c[:, 0, 0] - c[:, 1, 1]), c[:, 0, 1])
    gap = np.hypot(m[:, 0], m[:, 1]) - r
    strip = np.zeros(len(r))
    for i in np.flatnonzero(certified & (gap > 0) & (gap * gap <= 2.0 * lam_max * rays.FAR_EXPONENT)):
        mm, k00, k01, _ = rays._frame(m[i, 0], m[i, 1], c[i, 0, 0], c[i, 0, 1], c[i, 1, 1], False)
        strip[i] = rays._strip_exponent(r[i], mm, k00, k01)
    zero = strip > rays.FAR_EXPONENT  # beyond the far field's reach, by the strip bound
    assert zero.sum() >= 500
    assert np.all(out[zero] == 0.0) and np.all(reference[zero] < 1e-320)
