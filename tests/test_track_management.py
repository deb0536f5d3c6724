"""Track management that does not hurt good tracks (the defaults since issue 12; ``BEFORE``
in tests/tracking_accuracy.py is the rule before): every track stays associable, no NIS
restarts, confirmed tracks first, the clutter likelihood test."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from papf.pipeline.scenarios import ObstaclePrior, Scenario
from papf.tracking import KalmanTracker
from papf.tracking.measurements import range_bearing
from papf.tracking.sensors import Scan
from tracking_accuracy import BEFORE, accuracy

R = np.diag([0.25, math.radians(2.0) ** 2])


def _scan(truth, pose, t=0.0):
    z = range_bearing(np.asarray(truth, float).reshape(-1, 2), pose)
    return Scan(t, z, R, np.asarray(pose, float), np.zeros(len(z), int), 30.0, 2 * math.pi, 0.95, 0.5)


def test_a_track_whose_own_covariance_puts_its_margin_outside_the_coverage_stays_associable():
    # the frozen track: its obstacle is 27 m away, inside the 30 m range, but a broad
    # covariance (3σ capped at 4.5 m) puts the track's margin past the range, so under the
    # in-view rule it never takes its detections and stays where it started
    truth, prior = (27.0, 0.0), (26.0, 1.0)
    scenario = Scenario("frozen", (0.0, 0.0), (30.0, 0.0), (ObstaclePrior(prior, ((9.0, 0.0), (0.0, 9.0)), truth=truth),))
    pose = np.array([0.0, 0.0, 0.0])
    final = {}
    for label, params in (("in view only", {"in_view_only": True}), ("every track", {})):
        tracker = KalmanTracker(**params)
        tracker.reset(scenario, np.random.default_rng(0))
        for k in range(20):
            est = tracker.update(0.1 * k, pose, _scan([truth], pose, 0.1 * k))
        final[label] = float(np.hypot(*(est.means[est.confirmed][0] - truth)))
    assert final["in view only"] > 1.0  # frozen 1.4 m off
    assert final["every track"] < 0.3


def test_misses_are_counted_only_in_view_even_when_every_track_is_associated():
    # an obstacle far beyond the range: associable, but never missed, so never deleted
    scenario = Scenario("far", (0.0, 0.0), (30.0, 0.0), (ObstaclePrior((60.0, 0.0), ((1.0, 0.0), (0.0, 1.0))),))
    tracker = KalmanTracker()
    tracker.reset(scenario, np.random.default_rng(0))
    pose = np.array([0.0, 0.0, 0.0])
    for k in range(30):
        est = tracker.update(0.1 * k, pose, _scan(np.zeros((0, 2)), pose, 0.1 * k))
    assert len(est) == 1 and est.confirmed[0]


def test_the_clutter_test_keeps_a_prior_out_of_view_from_taking_clutter():
    # a broad prior 36 m away (its obstacle out of range: 3σ beyond it) and a clutter detection
    # at the edge of the coverage, inside its 99.9 % gate
    scenario = Scenario("edge", (0.0, 0.0), (30.0, 0.0), (ObstaclePrior((36.0, 0.0), ((4.0, 0.0), (0.0, 4.0))),))
    pose = np.array([0.0, 0.0, 0.0])
    clutter = Scan(0.0, np.array([[29.5, 0.0]]), R, pose, np.array([-1]), 30.0, 2 * math.pi, 0.95, 0.5)
    moved = {}
    for test in (False, True):
        tracker = KalmanTracker(clutter_test=test)
        tracker.reset(scenario, np.random.default_rng(0))
        est = tracker.update(0.0, pose, clutter)
        moved[test] = float(np.hypot(*(est.means[0] - (36.0, 0.0))))
    assert moved[False] > 1.0 and moved[True] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.statistical
@pytest.mark.parametrize("start", ["prior", "measurement"])
def test_managed_tracking_is_accurate_on_thirty_seeds_of_case_2(start):
    warnings.simplefilter("ignore", RuntimeWarning)
    managed = accuracy(range(30), start=start)
    assert max(managed["rmse_m"]) <= 0.12
    assert min(managed["coverage"]) >= 0.99
    assert managed["false_tracks"] <= 1 and managed["reset_tracks"] == 0
    if start == "prior":  # the rule before, on the same seeds: O3's prior is kept too long
        default = accuracy(range(30), start=start, **BEFORE)
        assert managed["rmse_m"][2] < 0.5 * default["rmse_m"][2]
        assert default["reset_tracks"] > 0
