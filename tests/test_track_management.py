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
    # ANEES in its 95 % band on at least 90 % of the steps: a perfectly consistent filter
    # reaches 0.95 in only 77 % of 30-run sets, 0.90 in 86 % (benchmarks/anees_criterion.py)
    assert min(managed["anees_band"]) >= 0.90
    if start == "prior":  # the rule before, on the same seeds (the first 15): O3's prior is kept too long
        default = accuracy(range(15), start=start, **BEFORE)
        sums = managed["run_sums"][:15, 2]  # (squared error, count) of O3 in the same 15 worlds
        assert np.sqrt(sums[:, 0].sum() / sums[:, 1].sum()) < 0.5 * default["rmse_m"][2]
        assert default["reset_tracks"] > 0


def test_negative_information_keeps_a_prior_whose_obstacle_is_just_beyond_the_range_from_taking_clutter():
    # a broad prior 28 m away (likely in view, by its own covariance) whose obstacle is at
    # 33 m, beyond the 30 m range: twenty scans see nothing near it, then clutter appears
    # inside its gate, at 29 m
    scenario = Scenario("beyond", (0.0, 0.0), (30.0, 0.0),
                        (ObstaclePrior((28.0, 0.0), ((4.0, 0.0), (0.0, 4.0)), truth=(33.0, 0.0)),))
    pose = np.array([0.0, 0.0, 0.0])
    moved = {}
    for negative in (False, True):
        tracker = KalmanTracker(negative_information=negative)
        tracker.reset(scenario, np.random.default_rng(0))
        for k in range(20):
            tracker.update(0.1 * k, pose, _scan(np.zeros((0, 2)), pose, 0.1 * k))
        clutter = Scan(2.0, np.array([[29.0, 0.03]]), R, pose, np.array([-1]), 30.0, 2 * math.pi, 0.95, 0.5)
        est = tracker.update(2.0, pose, clutter)
        moved[negative] = float(np.hypot(*(est.means[0] - (28.0, 0.0))))
    assert moved[False] > 0.5  # taken: the prior believes its obstacle in view
    assert moved[True] == pytest.approx(0.0, abs=1e-9)  # twenty misses say it is not
    with pytest.raises(ValueError, match="needs clutter_test"):
        KalmanTracker(negative_information=True, clutter_test=False)


def test_the_chance_of_being_inside_after_misses_is_the_weighted_normal_mass():
    from papf.tracking.negative_information import inside_after_misses

    rng = np.random.default_rng(0)
    s = rng.standard_normal(1_000_000)
    for edge, misses, pd in ((0.5, [0.3], 0.95), (1.0, [0.5, 0.8, -0.3], 0.9), (2.0, [], 0.95)):
        w = np.prod([1 - pd * (s <= a) for a in misses], axis=0) if misses else np.ones_like(s)
        assert inside_after_misses(edge, misses, pd) == pytest.approx(np.sum(w * (s <= edge)) / w.sum(), abs=3e-3)
