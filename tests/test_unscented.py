"""The UKF's compiled sums (papf.tracking.unscented) against filterpy's own: the sigma
points, both unscented transforms, the cross covariance and the inverse, one filter over
many steps, and tracked episodes beside filterpy's plain UKF (tests/references.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter, unscented_transform
from scipy.linalg import cholesky

from papf.pipeline import get_scenario, run_episode
from papf.planning.planners import ProbabilisticAPF
from papf.tracking import make_tracker
from papf.tracking.measurements import circular_mean, measurement_residual, point_range_bearing
from papf.tracking.unscented import SigmaPoints, UnscentedFilter, cross_covariance, inverse, transform


def _covariance(rng, n):
    A = rng.normal(size=(n, n))
    return (A @ A.T + rng.uniform(1e-6, 1.0) * np.eye(n)) * 10.0 ** rng.uniform(-6, 3)


@pytest.mark.parametrize("n", [2, 4])
def test_the_sigma_points_are_filterpys(n):
    # the 2-D state: the same bits (LAPACK's order); 4-D: to round-off
    rng = np.random.default_rng(n)
    kappa = max(3.0 - n, 0.0)
    ours, theirs = SigmaPoints(n, 1.0, 2.0, kappa), MerweScaledSigmaPoints(n, 1.0, 2.0, kappa, sqrt_method=cholesky)
    assert np.array_equal(ours.Wm, theirs.Wm) and np.array_equal(ours.Wc, theirs.Wc)
    for _ in range(2000):
        x, P = rng.normal(0, 20, n), _covariance(rng, n)
        got, want = ours.sigma_points(x, P), theirs.sigma_points(x, P)
        if n == 2:
            assert np.array_equal(got, want), (x, P)
        else:
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13 * np.abs(want).max())
    with pytest.raises(np.linalg.LinAlgError):  # not positive definite: filterpy's square root names it
        ours.sigma_points(np.zeros(n), -np.eye(n))


def test_the_unscented_transforms_and_cross_covariance_are_filterpys():
    rng = np.random.default_rng(3)
    points = MerweScaledSigmaPoints(2, 1.0, 2.0, 1.0)
    kf = UnscentedKalmanFilter(dim_x=2, dim_z=2, dt=1.0, hx=None, fx=None, points=points,
                               z_mean_fn=circular_mean, residual_z=measurement_residual)
    for k in range(3000):
        x, P = rng.normal(0, 20, 2), _covariance(rng, 2)
        sigmas = points.sigma_points(x, P)
        Q = _covariance(rng, 2) * 1e-3
        for got, want in zip(transform(sigmas, points.Wm, points.Wc, Q), unscented_transform(sigmas, points.Wm, points.Wc, Q)):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
        # detections of the sigma points, bearings near ±π half the time (the wrap), R added
        pose = np.array([*rng.normal(0, 20, 2), math.pi if k % 2 else rng.uniform(-math.pi, math.pi)])
        h = np.array([point_range_bearing(s[0], s[1], pose) for s in sigmas])
        R = np.diag([rng.uniform(0.01, 1.0), rng.uniform(1e-5, 1e-2)])
        zp, S = transform(h, points.Wm, points.Wc, R, circular_mean, measurement_residual)
        zp_want, S_want = unscented_transform(h, points.Wm, points.Wc, R, circular_mean, measurement_residual)
        np.testing.assert_allclose(zp, zp_want, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(S, S_want, rtol=1e-10, atol=1e-12 * np.abs(S_want).max())
        x_mean = points.Wm @ sigmas
        np.testing.assert_allclose(cross_covariance(sigmas, x_mean, h, zp_want, points.Wc),
                                   kf.cross_variance(x_mean, zp_want, sigmas, h), rtol=1e-10, atol=1e-12 * np.abs(P).max())
        np.testing.assert_allclose(inverse(S), np.linalg.inv(S), rtol=1e-10)
    # any other mean or residual is filterpy's own transform, and a singular S NumPy's error
    other = lambda a, b: a - b  # noqa: E731
    sigmas = points.sigma_points(np.ones(2), np.eye(2))
    assert np.array_equal(transform(sigmas, points.Wm, points.Wc, None, None, other)[1],
                          unscented_transform(sigmas, points.Wm, points.Wc, None, None, other)[1])
    with pytest.raises(np.linalg.LinAlgError):
        inverse(np.ones((2, 2)))


def test_one_filter_over_many_steps_follows_filterpys():
    # the constant-velocity state (4-D, a moving obstacle) seen from a moving sensor
    from papf.tracking.models import ConstantVelocityModel

    model, rng = ConstantVelocityModel(), np.random.default_rng(4)
    F, Q = model.F(0.1), model.Q(0.1)
    points = dict(n=4, alpha=1.0, beta=2.0, kappa=0.0)
    hx = lambda x, pose: np.array(point_range_bearing(x[0], x[1], pose))  # noqa: E731
    ours = UnscentedFilter(4, hx, SigmaPoints(**points))
    theirs = UnscentedKalmanFilter(dim_x=4, dim_z=2, dt=0.1, hx=hx, fx=lambda x, dt: F @ x,
                                   points=MerweScaledSigmaPoints(**points, sqrt_method=cholesky),
                                   z_mean_fn=circular_mean, residual_z=measurement_residual)
    ours.F = F
    for kf in (ours, theirs):
        kf.x, kf.P, kf.Q = np.array([10.0, 5.0, -1.0, 0.5]), np.diag([1.0, 0.8, 4.0, 4.0]), Q
    truth, R = np.array([10.0, 5.0, -1.0, 0.5]), np.diag([0.25, math.radians(2.0) ** 2])
    for k in range(300):
        truth = F @ truth
        pose = np.array([0.05 * k, 0.02 * k, 0.01 * k])
        z = np.array(point_range_bearing(truth[0], truth[1], pose)) + rng.normal(0, [0.5, math.radians(2.0)])
        for kf in (ours, theirs):
            kf.predict(dt=0.1)
            kf.update(z, R=R, pose=pose)
        np.testing.assert_allclose(ours.x, theirs.x, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(ours.P, theirs.P, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(ours.SI, theirs.SI, rtol=1e-8)


@pytest.mark.parametrize("case", ["paper-case2", "crossing"])
def test_tracked_episodes_follow_filterpys_plain_ukf(case):
    # the closed loop amplifies round-off (about 12 % a step on case 2 from step 20 on, so
    # over hundreds of steps two orders of summation end in different episodes): 60 steps
    # agree to far better than any tracking figure
    from references import filterpy_ukf

    from papf.tracking.filters import UKFFilter
    from papf.tracking.models import StaticModel

    assert type(UKFFilter(StaticModel(), [1.0, 2.0], np.eye(2)).kf) is UnscentedFilter
    with filterpy_ukf():
        assert type(UKFFilter(StaticModel(), [1.0, 2.0], np.eye(2)).kf) is UnscentedKalmanFilter
    scenario = get_scenario(case)
    now = run_episode(scenario, ProbabilisticAPF(), seed=3, tracker=make_tracker("ukf"), max_steps=60)
    with filterpy_ukf():
        before = run_episode(scenario, ProbabilisticAPF(), seed=3, tracker=make_tracker("ukf"), max_steps=60)
    assert now.steps.columns.equals(before.steps.columns) and len(now.steps) == len(before.steps) == 61
    numeric = now.steps.select_dtypes("number").columns
    np.testing.assert_allclose(now.steps[numeric].to_numpy(float), before.steps[numeric].to_numpy(float),
                               rtol=1e-8, atol=1e-10)
    assert now.summary["tracker_model"] == ("constant-velocity" if case == "crossing" else "static")


def test_the_peers_square_root_is_scipys():
    # tests/references.py scalar_cholesky, the UKF's square root before: the benchmark's
    # peer is the code path it was
    from references import scalar_cholesky

    rng = np.random.default_rng(9)
    for _ in range(5000):
        P = _covariance(rng, 2)
        assert np.array_equal(scalar_cholesky(P), cholesky(P)), P
