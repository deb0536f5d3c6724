"""The compiled association geometry (papf.tracking.gating) against the NumPy code path it
replaced (tests/references.py): the same numbers to round-off, the same decisions, and the
same tracks over an episode."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from papf.pipeline import get_scenario, run_episode
from papf.planning.planners import ProbabilisticAPF
from papf.tracking import make_tracker
from papf.tracking.association import GNNAssociator
from papf.tracking.gating import innovation_distances, surely_in_view, view_probabilities
from papf.tracking.measurements import converted_covariance, point_converted, polar_to_cartesian
from papf.tracking.sensors import Scan
from references import numpy_associate_gated, numpy_code_path, numpy_innovation_distances, numpy_view_probability


def random_tracks(rng, n, m):
    means = rng.uniform(-30, 30, (n, 2))
    a = rng.normal(size=(n, 2, 2)) * rng.uniform(0.01, 2.0, (n, 1, 1))
    covs = a @ np.swapaxes(a, 1, 2) + 1e-4 * np.eye(2)
    pose = np.array([*rng.uniform(-5, 5, 2), rng.uniform(-4, 4)])
    z = np.stack([rng.uniform(0, 45, m), rng.uniform(-math.pi, math.pi, m)], axis=-1)
    R = np.diag([rng.uniform(0.01, 1.0), rng.uniform(1e-4, 0.01)])
    return means, covs, z, R, pose


@pytest.mark.parametrize("seed", range(20))
def test_compiled_innovations_and_coverage_match_numpy(seed):
    rng = np.random.default_rng(seed)
    means, covs, z, R, pose = random_tracks(rng, int(rng.integers(1, 12)), int(rng.integers(1, 9)))
    d2, log_det = innovation_distances(means, covs, z, R, pose)
    ref_d2, ref_log_det = numpy_innovation_distances(means, covs, z, R, pose)
    assert np.allclose(d2, ref_d2, rtol=1e-12, atol=0) and np.allclose(log_det, ref_log_det, rtol=1e-12, atol=1e-12)
    for fov in (2 * math.pi, math.radians(120)):
        got = view_probabilities(means, covs, pose, 30.0, fov)
        assert np.allclose(got, numpy_view_probability(means, covs, pose, 30.0, fov), rtol=1e-12, atol=1e-300)
        # surely in view: the scan's in_view with margins of 3 σ_major, capped at 15 % of the range
        scan = Scan(0.0, z, R, pose, np.full(len(z), -1), 30.0, fov)
        margins = np.minimum(3.0 * np.sqrt(np.linalg.eigvalsh(covs)[:, 1]), 0.15 * 30.0)
        assert (surely_in_view(means, covs, pose, 30.0, fov) == scan.in_view(means, margins)).all()


@pytest.mark.parametrize("seed", range(40))
def test_compiled_association_takes_the_same_decisions(seed):
    rng = np.random.default_rng(100 + seed)
    n, m = int(rng.integers(0, 8)), int(rng.integers(0, 8))
    means, covs, z, R, pose = random_tracks(rng, n, m)
    # detections near the tracks, so that gates hold some and contend for some
    near = rng.random(m) < 0.7
    if n:
        for j in np.flatnonzero(near):
            t = means[rng.integers(n)] + rng.normal(0, 0.5, 2) - pose[:2]
            z[j] = (math.hypot(*t), math.remainder(math.atan2(t[1], t[0]) - pose[2], 2 * math.pi))
    eligible, first = rng.random(n) < 0.8, rng.random(n) < 0.6
    detection, clutter = rng.uniform(0, 1, n), rng.uniform(0, 0.05, m)
    gnn = GNNAssociator()
    for kwargs in ({}, {"eligible": eligible, "first": first}, {"first": first, "detection": detection, "clutter": clutter}):
        got = gnn.associate_gated(means, covs, z, R, pose, **kwargs)
        want = numpy_associate_gated(gnn.gate, means, covs, z, R, pose, **kwargs)
        assert got[:3] == want[:3] and (got[3] == want[3]).all()


def test_a_tracker_on_the_numpy_code_path_keeps_the_same_tracks():
    associator, convert = numpy_code_path()

    class NumpyScans:  # the sensor, its scans given the NumPy view probability
        def __init__(self):
            from papf.tracking import RangeBearingSensor
            self.sensor = RangeBearingSensor()

        def scans_at(self, k):
            return self.sensor.scans_at(k)

        def measure(self, *args):
            return convert(self.sensor.measure(*args))

    scenario = get_scenario("paper-case2")
    compiled = run_episode(scenario, ProbabilisticAPF(), seed=4, tracker=make_tracker("ekf"), max_steps=300)
    numpy = run_episode(scenario, ProbabilisticAPF(), seed=4, tracker=make_tracker("ekf", associator=associator),
                        sensor=NumpyScans(), max_steps=300)
    assert compiled.summary["steps"] == numpy.summary["steps"] == 300
    pd.testing.assert_frame_equal(compiled.steps, numpy.steps, rtol=1e-9, atol=1e-12)
    assert compiled.summary["outcome"] == numpy.summary["outcome"]
    for key in ("pos_rmse_m", "nis_mean", "ospa_m", "gospa_m", "track_breaks"):
        assert compiled.summary[key] == pytest.approx(numpy.summary[key], rel=1e-9, nan_ok=True), key


def test_one_detection_converted_in_scalars_equals_the_array_form():
    rng = np.random.default_rng(7)
    R = np.diag([0.25, math.radians(2) ** 2])
    for _ in range(200):
        z, pose = np.array([rng.uniform(0, 40), rng.uniform(-math.pi, math.pi)]), rng.normal(size=3) * 5
        point, cov = point_converted(z, R, pose)
        assert np.allclose(point, polar_to_cartesian(z, pose)[0], rtol=1e-14, atol=1e-13)
        assert np.allclose(cov, converted_covariance(z, R, pose)[0], rtol=1e-13, atol=1e-18)
