"""Track management that does not hurt good tracks (the defaults since issue 12; ``BEFORE``
in tests/tracking_accuracy.py is the rule before): every track stays associable, no NIS
restarts, confirmed tracks first, the clutter likelihood test."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from papf.pipeline.scenarios import ObstaclePrior, Scenario, get_scenario
from papf.tracking import KalmanTracker, RangeBearingSensor
from papf.tracking.measurements import range_bearing
from papf.tracking.sensors import Scan
from tracking_accuracy import BEFORE, accuracy, batch_map_summary, beside_batch_map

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
        tracker = KalmanTracker(clutter_test=test, soft_update=False)  # the test alone, hard updates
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


@pytest.mark.statistical
def test_the_tracker_is_as_consistent_as_the_best_estimate_of_the_same_scans():
    # beside the batch MAP estimate from the prior and every true detection of each
    # obstacle up to each step (no association, no clutter: the best those scans allow),
    # on seeds other than the README's (benchmarks/optimal_estimate_peer.py runs 0-59):
    # the EKF's ANEES is in band on as many sampled steps (within 0.05), its RMSE within
    # 10 %, and the two estimates a few millimetres apart by the median (the posterior
    # σ is about 2 cm), so what the ANEES criterion misses is the scans', not the tracker's
    out, gap = batch_map_summary(beside_batch_map(range(60, 90), get_scenario("paper-case2"), RangeBearingSensor()))
    (ekf_rmse, ekf_band, _), (best_rmse, best_band, _) = out["EKF"], out["batch MAP"]
    assert np.all(ekf_band >= best_band - 0.05), (ekf_band, best_band)
    assert np.all(ekf_rmse <= 1.1 * best_rmse), (ekf_rmse, best_rmse)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        assert np.all(np.nanmedian(gap, axis=(0, 1)) <= 0.005), np.nanmedian(gap, axis=(0, 1))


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


def test_the_moment_matched_mixture_has_the_mixtures_mean_and_covariance():
    from papf.tracking.filters import moment_matched

    rng = np.random.default_rng(3)
    for _ in range(20):
        x0, x1 = rng.normal(size=2), rng.normal(size=2)
        A, B = rng.normal(size=(2, 2)), rng.normal(size=(2, 2))
        P0, P1 = A @ A.T + 0.1 * np.eye(2), B @ B.T + 0.1 * np.eye(2)
        w = rng.uniform()
        mean = (1 - w) * x0 + w * x1  # the mixture's moments, term by term
        second = (1 - w) * (P0 + np.outer(x0, x0)) + w * (P1 + np.outer(x1, x1))
        x, P = moment_matched(x0, P0, x1, P1, w)
        np.testing.assert_allclose(x, mean, rtol=0, atol=1e-12)
        np.testing.assert_allclose(P, second - np.outer(mean, mean), rtol=0, atol=1e-12)


def test_association_weights_are_pda_weights_of_one_validated_detection():
    from papf.tracking.gating import association_weights, innovation_distances

    rng = np.random.default_rng(5)
    means = rng.uniform(5, 25, (3, 2))
    covs = np.array([[[2.0, 0.3], [0.3, 1.0]], [[0.01, 0.0], [0.0, 0.02]], [[4.0, -1.0], [-1.0, 3.0]]])
    pose = np.array([1.0, -2.0, 0.4])
    z = range_bearing(means + rng.normal(0, 1.0, (3, 2)), pose)
    detection, clutter = np.array([0.3, 0.95, 0.0]), np.array([0.004, 0.01, 0.02])
    pairs = [(0, 0), (1, 1), (2, 2), (0, 1)]
    d2, log_det = innovation_distances(means, covs, z, R, pose)
    weights = association_weights(pairs, means, covs, z, R, pose, detection, clutter, 0.999)
    for (t, d), w in zip(pairs, weights):
        # Bar-Shalom's form: β = L / (1 − P P_G + L), L = P N(y; 0, S) / λ
        L = detection[t] * math.exp(-0.5 * d2[t, d]) / (2 * math.pi * math.exp(0.5 * log_det[t])) / clutter[d]
        assert w == pytest.approx(L / (1 - detection[t] * 0.999 + L), rel=1e-12, abs=0.0)
    assert weights[2] == 0.0  # an obstacle that cannot be detected: the detection is clutter
    no_clutter = association_weights(pairs, means, covs, z, R, pose, detection, np.zeros(3), 0.999)
    assert (no_clutter[:2] == 1.0).all()
    assert association_weights([], means, covs, z, R, pose, detection, clutter, 0.999).shape == (0,)


@pytest.mark.parametrize("filter_name", ["ekf", "ukf", "converted-kf"])
def test_a_prior_that_took_an_ambiguous_clutter_detection_stays_broad_enough_to_find_its_obstacle(filter_name):
    # a broad prior 33 m away, its obstacle at 29 m inside the 30 m range: the first scan
    # misses the obstacle and holds one clutter detection at the edge, near the prior but
    # 4 m from the obstacle; the clutter test admits it (the likelier reading), with odds
    # of about 3:1. The hard update collapses the prior onto the clutter; the soft update
    # (PDA, the mixture of "clutter" and "obstacle") keeps the doubt in the covariance, so
    # the obstacle's own detections then pull the track to it three times faster
    truth, prior, clutter = (29.0, -2.5), (33.0, 0.0), (29.7, 0.06)
    scenario = Scenario("edge", (0.0, 0.0), (30.0, 0.0), (ObstaclePrior(prior, ((4.0, 0.0), (0.0, 4.0)), truth=truth),))
    pose = np.zeros(3)
    error = {}
    for soft in (False, True):
        tracker = KalmanTracker(filter=filter_name, soft_update=soft)
        tracker.reset(scenario, np.random.default_rng(0))
        est = tracker.update(0.0, pose, Scan(0.0, np.array([clutter]), R, pose, np.array([-1]), 30.0, 2 * math.pi, 0.95, 0.5))
        assert float(np.hypot(*(est.means[0] - prior))) > 2.0  # taken either way
        for k in range(1, 5):
            est = tracker.update(0.1 * k, pose, _scan([truth], pose, 0.1 * k))
        error[soft] = float(np.hypot(*(est.means[0] - truth)))
    assert error[True] < 0.5 * error[False]


def test_ospa_and_gospa_by_hand_and_from_one_assignment():
    from papf.pipeline.metrics import gospa, ospa, ospa_and_gospa

    truth = np.array([[0.0, 0.0], [10.0, 0.0]])
    # one estimate 3 m from the first obstacle, none near the second: c = 5, p = 2
    means = np.array([[3.0, 0.0]])
    assert ospa(truth, means) == pytest.approx(math.sqrt((9 + 25) / 2))
    assert gospa(truth, means) == pytest.approx(math.sqrt(9 + 25 / 2))
    # a pair beyond the cut-off costs c^p in OSPA, and a miss plus a false track in GOSPA
    far = np.array([[3.0, 0.0], [10.0, 40.0]])
    assert ospa(truth, far) == pytest.approx(math.sqrt((9 + 25) / 2))
    assert gospa(truth, far) == pytest.approx(math.sqrt(9 + 25))
    assert ospa(truth[:0], means[:0]) == 0.0 and ospa(truth, means[:0]) == 5.0
    assert gospa(truth, means[:0]) == pytest.approx(math.sqrt(25 / 2 * 2))
    rng = np.random.default_rng(4)
    for _ in range(300):
        t, m = rng.normal(0, 6, (rng.integers(0, 5), 2)), rng.normal(0, 6, (rng.integers(0, 5), 2))
        assert ospa_and_gospa(t, m) == (ospa(t, m), gospa(t, m))
        # the definitions, with SciPy's assignment: the compiled one finds the same least cost
        if len(t) and len(m):
            from scipy.optimize import linear_sum_assignment

            cost = np.minimum(np.hypot(t[:, None, 0] - m[None, :, 0], t[:, None, 1] - m[None, :, 1]), 5.0) ** 2
            rows, cols = linear_sum_assignment(cost)
            total, gap = cost[rows, cols].sum(), abs(len(t) - len(m))
            assert ospa(t, m) == pytest.approx(math.sqrt((total + 25 * gap) / max(len(t), len(m))), rel=1e-14)
            assert gospa(t, m) == pytest.approx(math.sqrt(total + 25 / 2 * gap), rel=1e-14)
