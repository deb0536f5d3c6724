"""Sensor, measurement geometry, filters, association and track management."""

from __future__ import annotations

import math

import numpy as np
import pytest

from papf.pipeline import ObstaclePrior, Scenario, get_scenario, run_episode
from papf.planning.planners import ProbabilisticAPF
from papf.tracking import TRACKERS, EstimateSet, KalmanTracker, RangeBearingSensor, Scan, Tracker, make_tracker
from papf.tracking.association import GNNAssociator
from papf.tracking.filters import FILTERS, repair_covariance
from papf.tracking.measurements import (
    converted_covariance,
    measurement_residual,
    polar_to_cartesian,
    range_bearing,
    range_bearing_jacobian,
    wrap_angle,
)
from papf.tracking.models import ConstantVelocityModel, StaticModel

POSE = np.array([1.0, 2.0, 0.5])
R = np.diag([0.25, math.radians(2.0) ** 2])


def scan_of(z, pose=POSE, origin=None, max_range=30.0, fov=2 * math.pi):
    z = np.asarray(z, float).reshape(-1, 2)
    origin = np.zeros(len(z), int) if origin is None else np.asarray(origin)
    return Scan(0.0, z, R, np.asarray(pose, float), origin, max_range, fov)


# --- geometry -------------------------------------------------------------------------

def test_range_bearing_hand_computed():
    z = range_bearing([[4.0, 6.0]], POSE)[0]
    assert z[0] == pytest.approx(5.0)
    assert z[1] == pytest.approx(math.atan2(4, 3) - 0.5)
    assert polar_to_cartesian(z, POSE)[0] == pytest.approx([4.0, 6.0])


def test_jacobian_matches_finite_differences():
    x = np.array([7.0, -3.0])
    H = range_bearing_jacobian(x, POSE)[0]
    h = 1e-6
    fd = np.stack([(range_bearing(x + d, POSE)[0] - range_bearing(x - d, POSE)[0]) / (2 * h)
                   for d in (np.array([h, 0]), np.array([0, h]))], axis=1)
    assert H == pytest.approx(fd, rel=1e-6)


def test_converted_covariance_is_j_r_jt():
    z = np.array([[10.0, 0.0]])
    cov = converted_covariance(z, R, np.zeros(3))[0]
    assert cov == pytest.approx(np.diag([0.25, 100 * R[1, 1]]))
    assert np.all(np.linalg.eigvalsh(converted_covariance([[0.0, 1.0]], R, POSE)[0]) > 0)  # zero range: still PD


def test_wrap_angle():
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)


# --- sensor ---------------------------------------------------------------------------

def test_sensor_measures_the_truth_within_its_noise():
    sensor = RangeBearingSensor(sigma_range=1e-9, sigma_bearing=1e-9, detection_probability=1.0, clutter_rate=0.0)
    truth = np.array([[4.0, 6.0], [40.0, 0.0]])  # the second is out of range
    scan = sensor.measure(1.5, POSE, truth, np.random.default_rng(0))
    assert scan.z == pytest.approx(range_bearing(truth[:1], POSE), abs=1e-6)
    assert list(scan.origin) == [0]
    assert scan.pose == pytest.approx(POSE) and scan.R == pytest.approx(sensor.noise) and scan.time == 1.5


def test_field_of_view_is_relative_to_the_heading():
    sensor = RangeBearingSensor(field_of_view=math.radians(90), detection_probability=1.0, clutter_rate=0.0)
    ahead, behind = np.array([[10.0, 0.0]]), np.array([[-10.0, 0.0]])
    rng = np.random.default_rng(1)
    assert len(sensor.measure(0, np.zeros(3), ahead, rng).z) == 1
    assert len(sensor.measure(0, np.zeros(3), behind, rng).z) == 0
    assert len(sensor.measure(0, np.array([0, 0, math.pi]), behind, rng).z) == 1


def test_detection_probability_and_clutter_rate():
    sensor = RangeBearingSensor(detection_probability=0.7, clutter_rate=2.0)
    rng = np.random.default_rng(2)
    scans = [sensor.measure(0, np.zeros(3), [[5.0, 5.0]], rng) for _ in range(4000)]
    detected = np.mean([np.sum(s.origin == 0) for s in scans])
    clutter = np.array([np.sum(s.origin < 0) for s in scans])
    assert abs(detected - 0.7) < 4 * math.sqrt(0.7 * 0.3 / 4000)
    assert abs(clutter.mean() - 2.0) < 4 * math.sqrt(2.0 / 4000)
    far = np.concatenate([s.z[s.origin < 0, 0] for s in scans])
    assert far.max() <= 30.0 and np.mean(far <= 15.0) == pytest.approx(0.25, abs=0.03)  # uniform in area


def test_scan_period_and_parameters():
    sensor = RangeBearingSensor(scan_period=3)
    assert [sensor.scans_at(k) for k in range(4)] == [True, False, False, True]
    for kwargs, message in [(dict(sigma_range=0.0), "sigma_range"), (dict(field_of_view=7.0), "field_of_view"),
                            (dict(detection_probability=1.5), "detection_probability"),
                            (dict(clutter_rate=-1.0), "clutter_rate"), (dict(scan_period=0), "scan_period")]:
        with pytest.raises(ValueError, match=message):
            RangeBearingSensor(**kwargs)


# --- filters --------------------------------------------------------------------------

@pytest.mark.parametrize("kind", sorted(FILTERS))
def test_filters_update_towards_the_measurement_and_stay_positive_definite(kind):
    x0, P0 = np.array([10.0, 5.0]), np.diag([4.0, 4.0])
    f = FILTERS[kind](StaticModel(), x0, P0)
    f.predict(0.1)
    truth = np.array([11.0, 6.0])
    nis, repaired = f.update(range_bearing(truth, POSE)[0], POSE, R)
    assert np.linalg.norm(f.mean - truth) < np.linalg.norm(x0 - truth) / 3
    assert np.all(np.linalg.eigvalsh(f.cov) > 0) and f.cov == pytest.approx(f.cov.T)
    assert nis >= 0 and not repaired


def test_ekf_matches_the_kalman_equations_by_hand():
    x0, P0 = np.array([10.0, 5.0]), np.diag([2.0, 1.0])
    f = FILTERS["ekf"](StaticModel(), x0, P0)
    z = np.array([11.5, math.atan2(4.0, 9.0) - 0.5 + 0.01])
    f.update(z, POSE, R)
    H = range_bearing_jacobian(x0, POSE)[0]
    S = H @ P0 @ H.T + R
    K = P0 @ H.T @ np.linalg.inv(S)
    y = z - range_bearing(x0, POSE)[0]
    assert f.mean == pytest.approx(x0 + K @ y)
    assert f.cov == pytest.approx((np.eye(2) - K @ H) @ P0, rel=1e-9)


def test_repair_covariance_symmetrises_and_floors():
    fixed, repaired = repair_covariance(np.array([[1.0, 0.2], [0.1, 1.0]]))
    assert repaired and fixed == pytest.approx(fixed.T)
    fixed, repaired = repair_covariance(np.array([[1.0, 2.0], [2.0, 1.0]]))
    assert repaired and np.all(np.linalg.eigvalsh(fixed) > 0)
    same, repaired = repair_covariance(np.eye(2))
    assert not repaired and same == pytest.approx(np.eye(2))


def test_the_compiled_settling_of_a_2d_update_gives_the_bits_of_repair_and_mixture():
    # settled_2x2 (one compiled call after an update of a 2-D state) against
    # repair_covariance followed by moment_matched, on covariances slightly asymmetric or
    # not, weights below 1 or not; one that needs the eigenvalue floor is left to them
    from papf.tracking.filters import moment_matched, settled_2x2

    rng = np.random.default_rng(3)
    for _ in range(500):
        A = rng.normal(size=(2, 2))
        P = A @ A.T + 0.01 * np.eye(2)
        if rng.random() < 0.5:
            P[0, 1] += rng.normal() * 1e-8  # round-off asymmetry, or beyond it
        x0, x1 = rng.normal(size=2), rng.normal(size=2)
        B = rng.normal(size=(2, 2))
        P0 = B @ B.T + 0.1 * np.eye(2)
        weight = 1.0 if rng.random() < 0.3 else float(rng.uniform(0.01, 1.0))
        x, S, asym, ok = settled_2x2(P, x0, P0, x1, weight)
        want, repaired = repair_covariance(P)
        if weight < 1.0:
            want_x, want = moment_matched(x0, P0, x1, want, weight)
        else:
            want_x = x1
        assert ok and asym == repaired
        np.testing.assert_array_equal(S, want)
        np.testing.assert_array_equal(x, want_x)
    _, _, _, ok = settled_2x2(np.array([[1.0, 2.0], [2.0, 1.0]]), np.zeros(2), np.eye(2), np.zeros(2), 0.5)
    assert not ok


def test_constant_velocity_model():
    model = ConstantVelocityModel(q=0.1)
    F = model.F(0.5)
    assert F @ np.array([0, 0, 1.0, 2.0]) == pytest.approx([0.5, 1.0, 1.0, 2.0])
    Q = model.Q(0.5)
    assert Q == pytest.approx(Q.T) and np.all(np.linalg.eigvalsh(Q) > 0)
    x, P = model.initial([1.0, 2.0], np.eye(2))
    assert x.shape == (4,) and P.shape == (4, 4)


# --- association ----------------------------------------------------------------------

def test_gnn_is_global_not_greedy():
    assoc = GNNAssociator()
    means = np.array([[10.0, 0.0], [10.0, 1.2]])
    covs = np.tile(np.eye(2) * 0.5, (2, 1, 1))
    z = range_bearing(np.array([[10.0, 0.55], [10.0, 1.6]]), np.zeros(3))
    pairs, missed, free = assoc.associate(means, covs, z, R, np.zeros(3))
    assert sorted(pairs) == [(0, 0), (1, 1)] and missed == [] and free == []


def test_gate_keeps_far_detections_out():
    assoc = GNNAssociator()
    pairs, missed, free = assoc.associate(np.array([[10.0, 0.0]]), np.array([np.eye(2) * 0.1]),
                                          range_bearing(np.array([[10.0, 8.0]]), np.zeros(3)), R, np.zeros(3))
    assert pairs == [] and missed == [0] and free == [0]


# --- track management -----------------------------------------------------------------

def _scenario(*truths, start=(0.0, 0.0)):
    return Scenario("t", start, (30.0, 0.0), tuple(ObstaclePrior(t, ((1.0, 0.0), (0.0, 1.0)), truth=t) for t in truths))


def test_tracks_from_measurements_are_confirmed_m_of_n():
    tracker = KalmanTracker(start="measurement")
    tracker.reset(_scenario(), np.random.default_rng(0))
    truth = np.array([[8.0, 3.0]])
    z = range_bearing(truth, POSE)
    statuses = []
    for k in range(4):
        est = tracker.update(0.1 * k, POSE, scan_of(z))
        statuses.append(est.confirmed.tolist())
    assert statuses[0] == [False] and statuses[2] == [False] and statuses[3] == [True]  # 4 of 6


def test_a_clutter_track_dies_and_an_unseen_static_obstacle_is_kept():
    tracker = KalmanTracker(start="prior")
    scenario = _scenario((10.0, 0.0))
    tracker.reset(scenario, np.random.default_rng(0))
    behind = np.array([0.0, 0.0, math.pi])  # the obstacle is behind a 90° field of view
    tracker.update(0.0, behind, scan_of([[5.0, 0.3]], pose=behind, origin=[-1], fov=math.pi / 2))
    for k in range(1, 20):
        est = tracker.update(0.1 * k, behind, scan_of(np.zeros((0, 2)), pose=behind, fov=math.pi / 2))
    assert len(est) == 1 and est.confirmed.all()  # the clutter track is gone, the obstacle kept
    assert est.means[0] == pytest.approx([10.0, 0.0])


def test_a_confirmed_track_missed_in_view_is_deleted():
    tracker = KalmanTracker(start="prior", delete_after=4)
    tracker.reset(_scenario((10.0, 0.0)), np.random.default_rng(0))
    for k in range(5):
        est = tracker.update(0.1 * k, np.zeros(3), scan_of(np.zeros((0, 2)), pose=np.zeros(3)))
    assert len(est) == 0


def test_bad_measurements_are_dropped_and_counted():
    tracker = KalmanTracker()
    tracker.reset(_scenario((10.0, 0.0)), np.random.default_rng(0))
    z = np.array([[np.nan, 0.1], [np.inf, 0.0], [0.0, 0.0], [10.0, -0.5]])  # last: a valid detection
    est = tracker.update(0.0, POSE, scan_of(z, origin=[0, 0, 0, 0]))
    assert tracker.diagnostics()["dropped_measurements"] == 3
    assert np.all(np.isfinite(est.means)) and np.all(np.isfinite(est.covs))


def test_unknown_names_list_the_known_ones():
    with pytest.raises(ValueError, match="unknown tracker 'kf'; known: oracle, ekf, ukf, converted-kf"):
        make_tracker("kf")
    with pytest.raises(ValueError, match="unknown filter 'pf'; known: ekf, ukf, converted-kf"):
        KalmanTracker(filter="pf")
    with pytest.raises(ValueError, match="tracker 'ekf'"):
        make_tracker("ekf", colour="red")


# --- conformance suite over every registered tracker -------------------------------------

@pytest.mark.parametrize("name", sorted(TRACKERS))
class TestTrackerConformance:
    def test_meets_the_protocol_and_returns_estimates(self, name):
        tracker = make_tracker(name)
        assert isinstance(tracker, Tracker)
        scenario = get_scenario("paper-case2")
        rng = np.random.default_rng(3)
        tracker.reset(scenario, rng)
        sensor = RangeBearingSensor()
        truth = scenario.draw_truth(rng)
        for k in range(30):
            pose = np.array([0.3 * k, 0.3 * k, math.pi / 4])
            est = tracker.update(0.1 * k, pose, sensor.measure(0.1 * k, pose, truth, rng))
            assert isinstance(est, EstimateSet)
            n = len(est)
            assert est.means.shape == (n, 2) and est.covs.shape == (n, 2, 2)
            assert est.confirmed.shape == est.labels.shape == est.last_update.shape == (n,)
            assert len(set(est.track_ids.tolist())) == n
            assert np.all(np.linalg.eigvalsh(est.covs) > 0)
        means, covs = est.for_planner()
        assert len(means) == int(est.confirmed.sum()) >= 3

    @pytest.mark.parametrize("time, pose, message", [
        (float("nan"), np.zeros(3), "tracker time must be a finite number"),
        (0.1, np.array([0.0, np.nan, 0.0]), "sensor pose must be three finite numbers"),
        (0.1, np.zeros(2), "sensor pose must be three finite numbers"),
    ])
    def test_a_nan_pose_or_time_is_a_value_error(self, name, time, pose, message):
        tracker = make_tracker(name)
        tracker.reset(get_scenario("paper-case1"), np.random.default_rng(0))
        with pytest.raises(ValueError, match=message):
            tracker.update(time, pose, None)

    def test_a_malformed_scan_is_a_value_error(self, name):
        tracker = make_tracker(name)
        tracker.reset(get_scenario("paper-case1"), np.random.default_rng(0))
        scan = scan_of([[5.0, 0.2], [6.0, 0.1]], pose=np.zeros(3), origin=[-1, -1])
        short = type(scan)(scan.time, scan.z, scan.R, scan.pose, np.array([-1]), scan.max_range, scan.field_of_view)
        with pytest.raises(ValueError, match=r"scan.origin must hold one entry per detection \(2\)"):
            tracker.update(0.0, np.zeros(3), short)

    def test_reset_starts_afresh(self, name):
        tracker = make_tracker(name)
        scenario = get_scenario("paper-case1")
        tracker.reset(scenario, np.random.default_rng(0))
        first = tracker.update(0.0, np.zeros(3), scan_of([[5.0, 0.2]], pose=np.zeros(3), origin=[-1]))
        tracker.reset(scenario, np.random.default_rng(0))
        again = tracker.update(0.0, np.zeros(3), scan_of([[5.0, 0.2]], pose=np.zeros(3), origin=[-1]))
        assert np.array_equal(first.track_ids, again.track_ids)

    def test_runs_in_the_closed_loop(self, name):
        episode = run_episode(get_scenario("paper-case1"), ProbabilisticAPF(), seed=0, tracker=make_tracker(name),
                              max_steps=60)
        for column in ("min_clearance_m", "entered_danger_zone", "pos_rmse_m", "nees_mean", "nis_mean",
                       "dropped_measurements", "repaired_covariances"):
            assert column in episode.summary
        assert {"truth_x_1", "est_x_1", "est_sxx_1", "tracks"} <= set(episode.steps)


def test_perfect_sensor_converges_to_the_truth():
    sensor = RangeBearingSensor(sigma_range=1e-4, sigma_bearing=1e-6, clutter_rate=0.0, detection_probability=1.0)
    for name in ("ekf", "ukf", "converted-kf"):
        episode = run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=4, tracker=make_tracker(name),
                              sensor=sensor, max_steps=150)
        last = episode.steps.iloc[-1]
        for i in (1, 2):
            assert math.hypot(last[f"est_x_{i}"] - last[f"truth_x_{i}"], last[f"est_y_{i}"] - last[f"truth_y_{i}"]) < 1e-3


def test_truth_is_drawn_from_the_prior_and_shared_across_planners():
    from papf.planning.planners import ClassicAPF
    scenario = get_scenario("paper-case2")
    a = run_episode(scenario, ProbabilisticAPF(), seed=9, tracker=make_tracker("ekf"), max_steps=5).steps
    b = run_episode(scenario, ClassicAPF(), seed=9, tracker=make_tracker("ekf"), max_steps=5).steps
    c = run_episode(scenario, ClassicAPF(), seed=10, tracker=make_tracker("ekf"), max_steps=5).steps
    assert a["truth_x_1"].iloc[0] == b["truth_x_1"].iloc[0] != c["truth_x_1"].iloc[0]
    fixed = Scenario("f", (0.0, 0.0), (30.0, 30.0), (ObstaclePrior((12.0, 9.0), ((1.0, 0.0), (0.0, 1.0)), truth=(13.0, 9.5)),))
    assert run_episode(fixed, ProbabilisticAPF(), seed=1, max_steps=3).steps["truth_x_1"].iloc[0] == 13.0


def test_constant_velocity_model_runs_in_every_filter():
    for name in ("ekf", "ukf", "converted-kf"):
        tracker = make_tracker(name, model=ConstantVelocityModel())
        episode = run_episode(get_scenario("paper-case1"), ProbabilisticAPF(), seed=1, tracker=tracker, max_steps=80)
        assert episode.summary["pos_rmse_m"] < 1.0


def test_repaired_covariances_are_counted(monkeypatch):
    import papf.tracking.trackers as trackers_module

    class Repairing(FILTERS["ekf"]):  # noqa: D401 - a stand-in that reports a repair
        def update(self, z, pose, R, weight=1.0):
            nis, _ = super().update(z, pose, R, weight)
            return nis, True

    monkeypatch.setattr(trackers_module, "FILTERS", trackers_module.FILTERS | {"ekf": Repairing})  # registries are read-only
    tracker = KalmanTracker()
    tracker.reset(_scenario((10.0, 0.0)), np.random.default_rng(0))
    tracker.update(0.0, POSE, scan_of(range_bearing(np.array([[10.0, 0.0]]), POSE)))
    assert tracker.diagnostics()["repaired_covariances"] == 1


def test_moving_obstacles_move_and_are_tracked_with_velocity():
    from papf.pipeline.scenarios import MOVING_SCENARIOS

    assert set(MOVING_SCENARIOS) == {"crossing", "head-on", "overtaking", "mixed"}
    scenario = get_scenario("crossing")
    episode = run_episode(scenario, ProbabilisticAPF(), seed=2, tracker=make_tracker("ekf", model="constant-velocity"),
                          max_steps=200)
    steps = episode.steps
    assert steps["truth_y_1"].iloc[100] - steps["truth_y_1"].iloc[0] == pytest.approx(20.0, abs=4.0)  # 2 ± 0.14 m/s
    assert steps["truth_x_1"].iloc[100] == pytest.approx(steps["truth_x_1"].iloc[0], abs=1.0)
    tracker = make_tracker("ekf", model="constant-velocity")
    tracker.reset(scenario, np.random.default_rng(0))
    est = tracker.estimates()
    assert est.velocities[0] == pytest.approx([0.0, 2.0]) and est.velocity_covs.shape == (1, 2, 2)
    last = episode.steps.iloc[-1]
    assert math.hypot(last["est_x_1"] - last["truth_x_1"], last["est_y_1"] - last["truth_y_1"]) < 1.0
    # the estimates carry the full state and its covariance: the filter's own x and P
    followed = make_tracker("ekf", model="constant-velocity")
    run_episode(scenario, ProbabilisticAPF(), seed=2, tracker=followed, max_steps=200)
    est, track = followed.estimates(), followed._tracks[0]
    assert est.state_covs.shape == (len(est), 4, 4)
    assert est.states[0] == pytest.approx(track.filter.mean)
    assert est.state_covs[0] == pytest.approx(track.filter.cov)
    assert np.any(est.state_covs[0, :2, 2:] != 0)  # position and velocity are correlated


@pytest.mark.parametrize("filter_name", ["ekf", "ukf"])
def test_both_filters_track_position_and_velocity_with_the_constant_velocity_model(filter_name):
    scenario = get_scenario("crossing")
    tracker = make_tracker(filter_name, model="constant-velocity")
    episode = run_episode(scenario, ProbabilisticAPF(), seed=4, tracker=tracker, max_steps=250)
    steps = episode.steps
    true_velocity = np.array([steps["truth_x_1"].iloc[-1] - steps["truth_x_1"].iloc[-2],
                              steps["truth_y_1"].iloc[-1] - steps["truth_y_1"].iloc[-2]]) / 0.1
    est = tracker.estimates()
    truth = steps[["truth_x_1", "truth_y_1"]].iloc[-1].to_numpy()
    track = int(np.argmin(np.hypot(*(est.means - truth).T)))  # the track on the obstacle (not clutter)
    assert np.hypot(*(est.means[track] - truth)) < 1.0
    assert np.hypot(*(est.velocities[track] - true_velocity)) < 0.5
    assert est.state_covs.shape == (len(est), 4, 4)
    assert np.all(np.linalg.eigvalsh(est.state_covs[track]) > 0)


def test_oracle_carries_the_prior_forward():
    tracker = make_tracker("oracle")
    scenario = get_scenario("head-on")
    tracker.reset(scenario, np.random.default_rng(0))
    est = tracker.update(10.0, np.zeros(3), None)
    assert est.means[0] == pytest.approx([40.0, 0.5])
    assert est.covs[0] == pytest.approx(np.eye(2) * (0.5 + 100 * 0.02))
    assert est.velocities[0] == pytest.approx([-2.0, 0.0]) and est.cross_covs[0] == pytest.approx(np.eye(2) * 0.2)


def test_velocity_covariance_must_be_positive_semidefinite():
    with pytest.raises(ValueError, match="velocity_cov is not positive semi-definite"):
        ObstaclePrior((0.0, 0.0), ((1.0, 0.0), (0.0, 1.0)), velocity=(1.0, 0.0), velocity_cov=((1.0, 2.0), (2.0, 1.0)))
    with pytest.raises(ValueError, match="velocity_cov is not symmetric"):
        ObstaclePrior((0.0, 0.0), ((1.0, 0.0), (0.0, 1.0)), velocity_cov=((1.0, 0.5), (0.0, 1.0)))
    with pytest.raises(ValueError, match="acceleration_noise"):
        ObstaclePrior((0.0, 0.0), ((1.0, 0.0), (0.0, 1.0)), acceleration_noise=-1.0)
    ObstaclePrior((0.0, 0.0), ((1.0, 0.0), (0.0, 1.0)), velocity_cov=((0.0, 0.0), (0.0, 0.0)))  # zero is allowed
    with pytest.raises(ValueError, match="unknown model 'jerk'"):
        make_tracker("ekf", model="jerk")


def test_velocity_aware_planner_gives_way_earlier_to_a_crossing_obstacle():
    from papf.planning.planners import VelocityAwarePAPF

    # an obstacle 12 m ahead-right, coming across at 1 m/s: now it is far (p ≈ 0), but in
    # a few seconds it will be on the path; only the velocity-aware planner turns already
    means, covs = np.array([[12.0, -8.0]]), np.array([np.eye(2) * 0.5])
    args = (np.zeros(2), 0.0, np.array([40.0, 0.0]), means, covs, np.random.default_rng(0))
    static = ProbabilisticAPF().command(*args)
    moving = VelocityAwarePAPF(horizon=10.0).command(*args, velocities=np.array([[0.0, 1.0]]),
                                                     velocity_covs=np.zeros((1, 2, 2)), cross_covs=np.zeros((1, 2, 2)))
    assert abs(static.heading) < 0.05
    assert abs(moving.heading) > abs(static.heading) + 0.05
    assert moving.probabilities[0] == pytest.approx(static.probabilities[0])  # the present risk, for the table


def test_velocity_aware_planner_still_repels_an_obstacle_dead_ahead():
    from papf.planning.planners import VelocityAwarePAPF
    from papf.planning.registry import make_planner

    # heading straight at a static obstacle: the worst predicted time is the one at which
    # the vehicle would be on it, where the gradient of p vanishes; the present repulsion
    # must still push the vehicle back, at least as hard as the paper's exact PAPF does
    means, covs = np.array([[6.0, 0.0]]), np.array([np.eye(2) * 0.5])
    goal = np.array([40.0, 0.0])
    args = (np.zeros(2), 0.0, goal, means, covs, np.random.default_rng(0))
    attraction = 0.2 * goal
    planner = VelocityAwarePAPF(horizon=10.0)
    exact = make_planner("papf-exact").command(*args).force - attraction
    ahead = planner.command(*args, velocities=np.zeros((1, 2)), velocity_covs=np.zeros((1, 2, 2)),
                            cross_covs=np.zeros((1, 2, 2))).force - attraction
    assert exact[0] < 0 and ahead[0] <= exact[0] * (1 - 1e-9)


def test_velocity_aware_planner_predicts_with_the_vehicles_own_speed():
    from papf.pipeline.vehicles import UnicycleVehicle
    from papf.planning.planners import VelocityAwarePAPF

    seen = []

    class Spy(VelocityAwarePAPF):
        def command(self, *args, own_speed=None, **kwargs):
            seen.append(own_speed)
            return super().command(*args, own_speed=own_speed, **kwargs)

    run_episode(get_scenario("crossing"), Spy(), seed=0, vehicle=UnicycleVehicle(speed=2.5, max_turn_rate=1.0),
                max_steps=5)
    assert seen and all(s == 2.5 for s in seen)
    # a faster own speed predicts the vehicle further along its heading: more risk ahead
    means, covs = np.array([[12.0, 0.0]]), np.array([np.eye(2) * 0.5])
    args = (np.zeros(2), 0.0, np.array([40.0, 0.0]), means, covs, np.random.default_rng(0))
    slow = VelocityAwarePAPF().command(*args, own_speed=0.5).force
    fast = VelocityAwarePAPF().command(*args, own_speed=2.0).force
    assert fast[0] < slow[0]
    assert VelocityAwarePAPF(speed=2.0).command(*args, own_speed=0.5).force == pytest.approx(fast)


def test_risk_sampling_predicts_moving_obstacles_along_its_rollouts():
    from papf.planning.planners import RiskSampling

    # an obstacle 2 m ahead and 6 m to the right, coming across at 3 m/s: where it is now the
    # straight heading is admissible, but 2 s from now it would be on the path
    means, covs = np.array([[2.0, -6.0]]), np.array([np.eye(2) * 0.1])
    args = (np.zeros(2), 0.0, np.array([40.0, 0.0]), means, covs, np.random.default_rng(0))
    planner = RiskSampling()
    static = planner.command(*args)
    moving = planner.command(*args, velocities=np.array([[0.0, 3.0]]), velocity_covs=np.zeros((1, 2, 2)),
                             cross_covs=np.zeros((1, 2, 2)), own_speed=1.0)
    assert static.heading == pytest.approx(0.0)
    assert abs(moving.heading) > 0.1
    still = planner.command(*args, velocities=np.zeros((1, 2)), velocity_covs=np.zeros((1, 2, 2)),
                            cross_covs=np.zeros((1, 2, 2)))
    assert still.heading == static.heading  # zero velocity is the static case


def test_the_default_model_follows_the_scenario_and_the_row_records_it():
    # a static model on 2 m/s obstacles was silent; "auto" takes constant velocity there
    moving = run_episode(get_scenario("crossing"), ProbabilisticAPF(), seed=1, tracker=make_tracker("ekf"), max_steps=30)
    assert moving.summary["tracker_model"] == "constant-velocity"
    static = run_episode(get_scenario("paper-case1"), ProbabilisticAPF(), seed=1, tracker=make_tracker("ekf"), max_steps=30)
    assert static.summary["tracker_model"] == "static"
    asked = run_episode(get_scenario("crossing"), ProbabilisticAPF(), seed=1, tracker=make_tracker("ekf", model="static"),
                        max_steps=30)
    assert asked.summary["tracker_model"] == "static"
    oracle = run_episode(get_scenario("crossing"), ProbabilisticAPF(), seed=1, max_steps=30)
    assert oracle.summary["tracker_model"] == "prior"


def test_the_scalar_residual_gives_the_bits_of_the_array_form():
    # filterpy's UKF passes one (2,) sigma point at a time: the scalar path must wrap the
    # bearing exactly as NumPy does, at ±π and its multiples too
    from references import numpy_residual

    rng = np.random.default_rng(8)
    edges = [math.pi, -math.pi, 0.0, -0.0, 3 * math.pi, -3 * math.pi, 2 * math.pi, np.nextafter(math.pi, 4.0)]
    bearings = np.concatenate([rng.uniform(-12.0, 12.0, 5000), rng.normal(0.0, 1e-12, 500), edges])
    for b in bearings:
        a, z = np.array([rng.uniform(0, 40), b]), np.array([rng.uniform(0, 40), rng.uniform(-4, 4)])
        got, want = measurement_residual(a, z), numpy_residual(a, z)
        assert got.dtype == want.dtype and got.shape == want.shape == (2,)
        assert np.array_equal(got.view(np.int64), want.view(np.int64)), (a, z, got, want)
    rows = rng.normal(0, 5, (7, 2))  # the array form for every other shape
    assert np.array_equal(measurement_residual(rows, rows[0]), numpy_residual(rows, rows[0]))


def test_the_compiled_sensor_gives_the_scans_of_the_numpy_one():
    # the same draws in the same order and the same bits, but for arctan2: numba takes it
    # from the C library, and NumPy 2.x may take it from its own SIMD routines, which
    # round differently in the last bit on some inputs (NumPy 2.4.6 does). So a detection's bearing is the same bits wherever the two arctan2 of
    # its obstacle agree, and within a few ulps of the wrap's intermediate (b + π, below
    # 16 in magnitude: 4e-15) where they do not; ranges, clutter, origins and the
    # generator's state are the same bits. Fields of view, clutter, low P_d, short range,
    # no obstacles, obstacles behind and at the edge of the view.
    from references import numpy_measure

    world = np.random.default_rng(13)
    for params in ({}, {"field_of_view": math.radians(120)}, {"clutter_rate": 3.0, "detection_probability": 0.5},
                   {"max_range": 10.0, "sigma_range": 2.0}):
        sensor = RangeBearingSensor(**params)
        ours, theirs = np.random.default_rng(5), np.random.default_rng(5)
        for k in range(500):
            truth = world.normal(0, 20, (world.integers(0, 6), 2))
            pose = np.array([*world.normal(0, 5, 2), world.uniform(-4, 4)])
            a, b = sensor.measure(0.1 * k, pose, truth, ours), numpy_measure(sensor, 0.1 * k, pose, truth, theirs)
            assert a.z.shape == b.z.shape and np.array_equal(a.z[:, 0].view(np.int64), b.z[:, 0].view(np.int64))
            assert a.origin.dtype == b.origin.dtype and np.array_equal(a.origin, b.origin)
            assert np.array_equal(a.R, b.R) and np.array_equal(a.pose, b.pose)
            for row, i in enumerate(a.origin):
                dx, dy = truth[i] - pose[:2] if i >= 0 else (1.0, 0.0)
                if i < 0 or math.atan2(dy, dx) == np.arctan2(dy, dx):  # clutter, or the two arctan2 agree
                    assert a.z[row, 1].view(np.int64) == b.z[row, 1].view(np.int64)
                else:
                    assert abs(a.z[row, 1] - b.z[row, 1]) <= 4e-15
        assert ours.bit_generator.state == theirs.bit_generator.state
