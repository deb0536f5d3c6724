"""Gradient, invariants (hypothesis) and input validation of eq. (12)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from papf.planning import collision_probability, collision_probability_gradient
from papf.planning.general import gradient_of_all
from papf.planning.collision import _prepare
from references import random_cases, rotated_covariances


def finite_difference_gradient(mu, cov, radius, h=1e-5):
    """∇ with respect to the vehicle position p: μ_δ = μ_o − p, so ∂/∂p = −∂/∂μ_δ."""
    mu = np.asarray(mu, float)
    grad = np.empty(2)
    for axis in range(2):
        step = np.zeros(2)
        step[axis] = h
        up = collision_probability(mu - step, cov, radius)
        down = collision_probability(mu + step, cov, radius)
        grad[axis] = (up - down) / (2 * h)
    return grad


@pytest.mark.parametrize(
    "mu, cov, radius",
    [
        ((6.0, 3.0), [[3.6, 1.2], [1.2, 2.4]], 5.0),
        ((2.0, -1.0), [[3.6, -1.2], [-1.2, 2.4]], 5.0),  # mean inside the danger zone
        ((0.3, 0.2), [[0.4, 0.1], [0.1, 0.2]], 0.5),
        ((8.0, 8.0), [[1.0, 0.0], [0.0, 1.0]], 5.0),
        ((0.2, 1.0), [[50.0, 0.0], [0.0, 0.005]], 2.0),  # condition 1e4: chord path
    ],
)
def test_gradient_matches_finite_differences(mu, cov, radius):
    grad = collision_probability_gradient(mu, cov, radius)
    fd = finite_difference_gradient(mu, cov, radius)
    assert grad == pytest.approx(fd, rel=1e-6, abs=1e-10)


def test_gradient_points_towards_the_obstacle():
    # moving the vehicle towards the obstacle mean raises p
    grad = collision_probability_gradient([4.0, 0.0], np.eye(2), 3.0)
    assert grad[0] > 0 and abs(grad[1]) < 1e-12


def test_gradient_is_zero_at_zero_offset():
    for cov in ([[3.6, 1.2], [1.2, 2.4]], [[50.0, 0.0], [0.0, 0.005]]):
        p, grad = collision_probability_gradient([0.0, 0.0], cov, 2.0, with_probability=True)
        assert np.all(np.abs(grad) < 1e-12)
        assert 0 < p < 1
        fd = finite_difference_gradient([0.0, 0.0], cov, 2.0)
        assert np.all(np.abs(fd) < 1e-7)


@pytest.mark.statistical
def test_fast_gradient_agrees_with_the_general_method():
    # two computations of ∇p: the circle integral by the trapezoid rule (fast path) and by
    # adaptive Gauss–Kronrod over the windows around the density's peaks on the circle
    rng = np.random.default_rng(3)
    _, mu, cov, radius = _prepare(*random_cases(rng, 20_000))
    p, fast = collision_probability_gradient(mu, cov, radius, with_probability=True)
    chord = gradient_of_all(mu, cov, radius)
    keep = p > 1e-12
    scale = np.linalg.norm(chord, axis=1) + 1e-3 * p / np.sqrt(np.linalg.eigvalsh(cov)[:, 1]) + 1e-300
    err = np.linalg.norm(fast - chord, axis=1) / scale
    assert err[keep].max() < 1e-7


def test_batch_shapes_broadcast():
    mu = np.zeros((4, 3, 2)) + [1.0, 2.0]
    cov = np.eye(2)
    radius = np.array([1.0, 2.0, 3.0])
    p = collision_probability(mu, cov, radius)
    assert p.shape == (4, 3)
    assert np.all(np.diff(p, axis=1) > 0)
    assert collision_probability_gradient(mu, cov, radius).shape == (4, 3, 2)
    assert np.ndim(collision_probability([1.0, 2.0], np.eye(2), 1.0)) == 0


covariances = st.tuples(
    st.floats(0.05, 5.0), st.floats(0.05, 5.0), st.floats(0.0, np.pi)
).map(lambda t: _cov(*t))


def _cov(sa, sb, angle):
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    cov = rot @ np.diag([sa**2, sb**2]) @ rot.T
    return 0.5 * (cov + cov.T)


offsets = st.tuples(st.floats(-15, 15), st.floats(-15, 15)).map(np.array)
radii = st.floats(0.05, 10.0)


@settings(max_examples=150, deadline=None)
@given(offsets, covariances, radii)
def test_probability_is_a_probability(mu, cov, radius):
    p = collision_probability(mu, cov, radius)
    q = collision_probability(mu, cov, radius, complement=True)
    assert 0.0 <= p <= 1.0 and 0.0 <= q <= 1.0
    assert p + q == pytest.approx(1.0, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(offsets, covariances, radii, st.floats(1.01, 3.0))
@example(np.zeros(2), _cov(0.5, 0.0546875, 0.0), 5.5, 2.0)  # p = 1 − 4e-28 by rays, 1 − 3e-107 by chords
def test_probability_grows_with_the_radius(mu, cov, radius, factor):
    # exactly so up to the accuracy promised (relative 1e-9; p and q come from different
    # rules for different radii, so p near 1 may differ by a few ulps the wrong way): p is
    # checked to 1e-12, and the small complement q = 1 − p to its relative accuracy
    small, large = radius, radius * factor
    assert collision_probability(mu, cov, large) >= collision_probability(mu, cov, small) - 1e-12
    q_small = collision_probability(mu, cov, small, complement=True)
    q_large = collision_probability(mu, cov, large, complement=True)
    assert q_large <= q_small * (1 + 1e-9) + 1e-300


@settings(max_examples=100, deadline=None)
@given(offsets, covariances, radii, st.floats(0.0, 2 * np.pi))
def test_probability_is_unchanged_by_rotating_the_frame(mu, cov, radius, angle):
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    p = collision_probability(mu, cov, radius)
    rotated = rot @ cov @ rot.T
    p_rot = collision_probability(rot @ mu, 0.5 * (rotated + rotated.T), radius)
    assert p_rot == pytest.approx(p, rel=1e-9, abs=1e-300)


@settings(max_examples=60, deadline=None)
@given(offsets.filter(lambda m: np.hypot(*m) > 0.05), covariances, radii)
def test_gradient_matches_finite_differences_everywhere(mu, cov, radius):
    grad = collision_probability_gradient(mu, cov, radius)
    fd = finite_difference_gradient(mu, cov, radius, h=1e-6 * max(radius, 1.0))
    scale = np.abs(grad).max() + 1e-12
    assert np.abs(grad - fd).max() <= 1e-5 * scale + 1e-9


# --- bad input -------------------------------------------------------------------------

PRINTED_O3 = [[3.6, -1.2], [-2.0, 2.4]]  # the paper's Σ of O3, not symmetric


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(cov=PRINTED_O3), "cov is not symmetric"),
        (dict(cov=[[1.0, 2.0], [2.0, 1.0]]), "cov is not positive definite"),
        (dict(cov=[[-1.0, 0.0], [0.0, 1.0]]), "cov is not positive definite"),
        (dict(cov=[[np.nan, 0.0], [0.0, 1.0]]), "cov holds NaN or infinite"),
        (dict(cov=[[np.inf, 0.0], [0.0, 1.0]]), "cov holds NaN or infinite"),
        (dict(cov=[1.0, 2.0]), r"cov must have shape \(\.\.\., 2, 2\)"),
        (dict(mu_rel=[1.0, np.nan]), "mu_rel holds NaN or infinite"),
        (dict(mu_rel=[1.0, 2.0, 3.0]), r"mu_rel must have shape \(\.\.\., 2\)"),
        (dict(mu_rel="near"), "mu_rel must be numeric"),
        (dict(radius=0.0), "radius must be positive"),
        (dict(radius=-2.0), "radius must be positive"),
        (dict(radius=np.nan), "radius holds NaN"),
        (dict(mu_rel=np.zeros((3, 2)), cov=np.tile(np.eye(2), (4, 1, 1))), "do not broadcast"),
    ],
)
@pytest.mark.parametrize("function", [collision_probability, collision_probability_gradient])
def test_bad_input_names_the_argument_and_the_defect(function, kwargs, message):
    args = dict(mu_rel=[1.0, 2.0], cov=np.eye(2), radius=1.0) | kwargs
    with pytest.raises(ValueError, match=message):
        function(args["mu_rel"], args["cov"], args["radius"])


def test_bad_entry_in_a_batch_is_located():
    cov = np.tile(np.eye(2), (3, 1, 1))
    cov[2] = PRINTED_O3
    with pytest.raises(ValueError, match=r"first at batch index \(2,\)"):
        collision_probability(np.zeros((3, 2)), cov, 1.0)


@pytest.mark.parametrize("radius_kind", ["scalar", "per case"])
def test_a_flat_batch_names_each_defect_as_its_checks_did(radius_kind):
    # (n, 2), (n, 2, 2) with one radius or (n,) radii is checked and computed in one
    # compiled call; each defect gets the message of the checks, then the kernel, that it
    # took before (_prepare, then _probability)
    from papf.planning.collision import _prepare, _probability

    good_mu, good_cov = np.array([[1.0, 2.0], [3.0, 1.0], [0.5, 0.0]]), np.tile(np.eye(2), (3, 1, 1))
    defects = [("mu", (1, 0), np.nan), ("cov", (2, 0, 1), 0.3), ("cov", (1, slice(None), slice(None)), [[1.0, 2.0], [2.0, 1.0]]),
               ("cov", (0, 1, 1), np.inf), ("radius", 2, -1.0), ("radius", 1, np.nan), ("radius", 0, 0.0),
               ("cov", (2, slice(None), slice(None)), [[1e-12, 0.0], [0.0, 1.0]])]  # beyond the certified span
    for which, where, value in defects:
        if radius_kind == "scalar" and which == "radius" and where != 0:
            continue
        mu, cov, radius = good_mu.copy(), good_cov.copy(), np.full(3, 1.0)
        {"mu": mu, "cov": cov, "radius": radius}[which][where] = value
        r = float(radius[0]) if radius_kind == "scalar" else radius
        with pytest.raises(ValueError) as now:
            collision_probability(mu, cov, r)
        with pytest.raises(ValueError) as before:
            _probability(*_prepare(mu, cov, r)[1:], False)
        assert str(now.value) == str(before.value), (which, where)
    got = collision_probability(good_mu, good_cov, 1.0)
    assert np.array_equal(got, _probability(*_prepare(good_mu, good_cov, 1.0)[1:], False))


def test_inputs_outside_the_flat_batch_dispatch_give_the_flat_batchs_values():
    # the flat batch is recognised by dtype identity (papf.planning.collision._F64); a
    # float64 array of the other byte order, a field of a structured array, float32 inputs
    # and lists take the general path, and must give the same values and the same errors
    from papf.planning import collision

    rng = np.random.default_rng(8)
    mu = rng.normal(0.0, 3.0, (6, 2))
    cov = rotated_covariances(rng.uniform(0.3, 1.0, 6), rng.uniform(1.0, 3.0, 6), rng.uniform(0, np.pi, 6))
    radius = rng.uniform(0.5, 4.0, 6)
    assert collision._flat_batch(mu, cov, radius) and collision._flat_batch(mu, cov, 2.0)
    want = collision_probability(mu, cov, radius)
    swapped = mu.astype(mu.dtype.newbyteorder()), cov.astype(cov.dtype.newbyteorder()), radius.astype(radius.dtype.newbyteorder())
    assert not collision._flat_batch(*swapped)
    assert np.array_equal(collision_probability(*swapped), want)
    fields = np.zeros(6, dtype=[("r", "f8"), ("k", "i4")])
    fields["r"] = radius
    assert np.array_equal(collision_probability(mu, cov, fields["r"]), want)
    assert np.array_equal(collision_probability(mu.tolist(), cov.tolist(), radius.tolist()), want)
    assert np.allclose(collision_probability(mu.astype(np.float32), cov.astype(np.float32), radius), want, rtol=1e-5)
    bad = swapped[2].copy()
    bad[3] = -1.0
    with pytest.raises(ValueError, match="radius must be positive") as general_path:
        collision_probability(swapped[0], swapped[1], bad)
    with pytest.raises(ValueError) as flat_path:
        collision_probability(mu, cov, np.where(np.arange(6) == 3, -1.0, radius))
    assert str(general_path.value) == str(flat_path.value)
