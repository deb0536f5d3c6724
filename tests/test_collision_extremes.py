"""eq. (12) over the whole regime a tracker can reach, and the limits beyond it.

Certified: relative error <= 1e-9 for p and for q = 1 - p (p + q = 1) wherever
(|mu_rel| + R)/sigma_minor <= planning.general.MAX_SPAN (1e5), at any condition number
the determinant of the entries resolves (tested to 1e12), R down to 1e-300 sigma; and
everywhere in the far field (p exactly 0 or 1). Elsewhere a ValueError names the limit.
The references are computed at 20-30 digits from the exact float inputs
(tests/references.py): the radial form of the noncentral chi-square for isotropic Sigma,
and a major-axis integral for the others.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import ndtr

from papf.planning import collision_probability, collision_probability_gradient
from papf.planning.general import MAX_SPAN
from references import mp_isotropic_probability, mp_major_axis_probability, rotated_covariances

RTOL = 1e-9


def relative_error(got, want):
    return abs(got / want - 1.0) if want > 0 else abs(got)


def needle(sa, sb, angle=0.3):
    return rotated_covariances(np.array([sa]), np.array([sb]), np.array([angle]))[0]


def test_sharp_isotropic_belief_millimetres_outside_the_circle():
    # the case: Σ = 1e-6 I, the mean 5 mm outside a 10 m circle (R/σ = 1e4);
    # it used to give 6.3e-27 where the noncentral χ² gives 2.87e-7
    mu, cov = np.array([10.005, 0.0]), 1e-6 * np.eye(2)
    for m in (mu, mu[::-1].copy(), np.array([10.005, 0.0]) @ [[np.cos(1.0), np.sin(1.0)], [-np.sin(1.0), np.cos(1.0)]]):
        want = mp_isotropic_probability(m, 1e-3, 10.0)
        assert want == pytest.approx(2.8657726e-7, rel=1e-6)
        assert relative_error(collision_probability(m, cov, 10.0), want) <= RTOL
        q = collision_probability(m, cov, 10.0, complement=True)
        assert relative_error(q, mp_isotropic_probability(m, 1e-3, 10.0, complement=True)) <= RTOL


@pytest.mark.parametrize("mu, sa, sb", [
    ((0.0, 4.0), 1e-4, 0.5), ((4.0, 0.0), 1e-4, 0.5), ((3.0, 3.9), 1e-4, 0.5), ((4.99, 0.3), 1e-4, 0.5),
    ((4.0, 0.0), 2e-4, 0.05), ((2.0, -4.5), 2e-4, 0.05), ((0.0, 4.0), 0.05, 0.5),
])
def test_needle_thin_beliefs_inside_the_circle(mu, sa, sb):
    # condition numbers 100 to 2.5e7, R/σ_minor up to 5e4: it used to return p ≈ 1e-40 and
    # q = 0 for obstacles inside the circle with certainty
    cov = needle(sa, sb)
    for complement in (False, True):
        want = mp_major_axis_probability(np.array(mu), cov, 5.0, complement=complement, dps=20)
        got = collision_probability(np.array(mu), cov, 5.0, complement=complement)
        assert relative_error(got, want) <= RTOL, (got, want)
    p = collision_probability(np.array(mu), cov, 5.0)
    q = collision_probability(np.array(mu), cov, 5.0, complement=True)
    assert p + q == pytest.approx(1.0, abs=4e-16)


def test_a_planner_sees_a_sharp_elongated_obstacle_ahead():
    # the PAPF facing such an obstacle 4 m ahead saw p = 0 and drove on
    from papf.planning.planners import ProbabilisticAPF

    cov = needle(1e-4, 0.5, angle=0.0)
    p = collision_probability(np.array([[4.0, 0.0]]), cov[None], 5.0)
    assert p[0] == pytest.approx(ndtr(2.0) - ndtr(-18.0), rel=1e-9)  # across the needle: the chord |x| <= 5
    command = ProbabilisticAPF().command(np.zeros(2), 0.0, np.array([30.0, 0.0]), np.array([[4.0, 0.0]]),
                                         cov[None], np.random.default_rng(0))
    assert abs(command.heading) > 0.5  # it turns away instead of heading at the goal through it


@pytest.mark.parametrize("mu", [(0.3, -0.2), (0.3, 0.3), (-0.1, 0.45)])
def test_correlation_within_1e_10_of_one(mu):
    # ρ = 1 − 1e-10 (condition number 2e10): it used to give 6e-278 for 0.435
    r = 1.0 - 1e-10
    cov = np.array([[1.0, r], [r, 1.0]])
    for complement in (False, True):
        want = mp_major_axis_probability(np.array(mu), cov, 0.5, complement=complement, dps=20)
        assert relative_error(collision_probability(np.array(mu), cov, 0.5, complement=complement), want) <= RTOL


def test_tiny_radius_and_huge_covariances_are_not_division_errors():
    # a radius of 1e-250 σ (it raised ZeroDivisionError below 1e-200 σ): p = πR²N(0) to
    # second order, exactly representable here; and a Σ whose determinant overflows
    mu, cov = np.array([0.3, -0.4]), np.array([[2.0, 0.5], [0.5, 1.0]])
    radius = 1e-250
    density = np.exp(-0.5 * mu @ np.linalg.solve(cov, mu)) / (2 * np.pi * np.sqrt(np.linalg.det(cov)))
    assert relative_error(collision_probability(mu, cov, radius), np.pi * radius**2 * density) <= RTOL
    assert collision_probability(mu, cov, radius, complement=True) == 1.0
    big = cov * 1e300
    scaled = collision_probability(mu * 1e150, big, 5.0 * 1e150)
    assert relative_error(scaled, collision_probability(mu, cov, 5.0)) <= RTOL
    tiny = collision_probability(mu * 1e-150, cov * 1e-300, 5.0 * 1e-150)
    assert relative_error(tiny, collision_probability(mu, cov, 5.0)) <= RTOL
    assert np.all(np.isfinite(collision_probability_gradient(mu * 1e150, big, 5.0 * 1e150)))


def test_beyond_the_certified_domain_is_a_value_error_naming_the_limit():
    cov = 1e-12 * np.eye(2)  # σ = 1 µm, R = 10 m: R/σ = 1e7
    with pytest.raises(ValueError, match=r"certified for \(\|mu_rel\| \+ radius\)/sigma_minor <= 100000"):
        collision_probability(np.array([10.000001, 0.0]), cov, 10.0)
    with pytest.raises(ValueError, match="sigma_minor"):
        collision_probability_gradient(np.array([10.000001, 0.0]), cov, 10.0)
    # the far field is exact whatever the ratio: 0 outside, 1 inside
    assert collision_probability(np.array([10.001, 0.0]), cov, 10.0) == 0.0
    assert collision_probability(np.array([9.999, 0.0]), cov, 10.0) == 1.0
    assert collision_probability(np.array([9.999, 0.0]), cov, 10.0, complement=True) == 0.0
    assert np.all(collision_probability_gradient(np.array([10.001, 0.0]), cov, 10.0) == 0.0)


def test_two_thousand_tracked_regime_cases_in_one_batch():
    # it took 605 s and 13.7 GB; every case must now come back (the time is a benchmark's)
    rng = np.random.default_rng(5)
    n = 2000
    sigma = 10.0 / 1e4
    angle = rng.uniform(0, 2 * np.pi, n)
    offset = 10.0 + rng.uniform(-8, 8, n) * sigma
    mu = np.stack([offset * np.cos(angle), offset * np.sin(angle)], axis=1)
    p = collision_probability(mu, np.broadcast_to(sigma**2 * np.eye(2), (n, 2, 2)), 10.0)
    assert np.all((p >= 0) & (p <= 1))
    for i in rng.choice(n, 5, replace=False):
        assert relative_error(p[i], mp_isotropic_probability(mu[i], sigma, 10.0)) <= RTOL


def _isotropic_fuzz_case(rng):
    """A case of the isotropic domain: R/σ log-uniform in [1e-300, 1e12] (or, half the
    time, in [1e3, 1e12]), the mean within
    8σ of the edge (or at a random offset), σ of random scale."""
    sigma = 10 ** rng.uniform(-3, 3)
    ratio = 10 ** (rng.uniform(-300, 12) if rng.random() < 0.5 else rng.uniform(3, 12))  # the tracked regime often
    radius = ratio * sigma
    kind = rng.integers(3)
    if kind == 0:
        distance = radius + rng.uniform(-8, 8) * sigma
    elif kind == 1:
        distance = rng.uniform(0, 3) * max(radius, sigma)
    else:
        distance = radius * (1 + 10 ** rng.uniform(-16, 0) * rng.choice([-1, 1]))
    distance = abs(distance)
    angle = rng.uniform(0, 2 * np.pi)
    return np.array([distance * np.cos(angle), distance * np.sin(angle)]), sigma, radius


@pytest.mark.statistical
def test_isotropic_fuzz_over_the_whole_domain():
    rng = np.random.default_rng(2027)
    checked = refused = 0
    for _ in range(40):  # 31 in the certified domain and 9 beyond it
        mu, sigma, radius = _isotropic_fuzz_case(rng)
        cov = sigma**2 * np.eye(2)
        span = (np.hypot(*mu) + radius) / sigma
        try:
            p = collision_probability(mu, cov, radius)
            q = collision_probability(mu, cov, radius, complement=True)
        except ValueError as err:
            assert span > MAX_SPAN and "certified" in str(err)
            refused += 1
            continue
        assert p + q == pytest.approx(1.0, abs=4e-16)
        for value, complement in ((p, False), (q, True)):
            want = mp_isotropic_probability(mu, sigma, radius, complement=complement)
            if want >= 1e-300:
                assert relative_error(value, want) <= RTOL, (mu, sigma, radius, complement, value, want)
            else:
                assert value <= 1e-299
        checked += 1
    assert checked >= 25 and refused >= 3  # both sides of the limit were exercised


@pytest.mark.statistical
def test_anisotropic_fuzz_to_condition_1e12():
    rng = np.random.default_rng(2028)
    for _ in range(8):
        sb = 10 ** rng.uniform(-1, 1)
        sa = sb / 10 ** rng.uniform(0, 6)  # condition number up to 1e12
        cov = needle(sa, sb, rng.uniform(0, np.pi))
        radius = sa * 10 ** rng.uniform(-1, 4.5)
        distance = abs(radius + rng.normal() * 3 * sb) if rng.random() < 0.7 else rng.uniform(0, radius)
        angle = rng.uniform(0, 2 * np.pi)
        mu = distance * np.array([np.cos(angle), np.sin(angle)])
        try:
            values = [collision_probability(mu, cov, radius, complement=c) for c in (False, True)]
        except ValueError as err:
            assert (distance + radius) / sa > MAX_SPAN and "certified" in str(err)
            continue
        for value, complement in zip(values, (False, True)):
            want = mp_major_axis_probability(mu, cov, radius, complement=complement, dps=20)
            if want >= 1e-300:
                assert relative_error(value, want) <= RTOL, (mu, cov.tolist(), radius, complement, value, want)
