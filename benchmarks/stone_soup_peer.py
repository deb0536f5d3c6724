"""papf's EKF tracker beside a standard Stone Soup tracker, on identical scans.

The peer: Stone Soup's EKF (``ExtendedKalmanPredictor``/``ExtendedKalmanUpdater`` with
``CartesianToBearingRange`` placed at each scan's pose), a random-walk static model with
papf's q, ``DistanceHypothesiser`` with the Mahalanobis distance and the same 99.9 % gate,
``GNNWith2DAssignment``, ``UpdateTimeStepsDeleter`` (6 scans), a
``MultiMeasurementInitiator`` (3 points), and tracks started at the same priors. Both run in
this process on the same pre-made scans of the benchmark field of
``benchmarks/tracker_steps.py`` (3 and 30 obstacles); the figure is the time of one tracker
step, and the ratio says how many times faster papf is (the floor the tracking issue sets
is ten), for the default EKF and for the track management before issue 12 (``BEFORE`` in tests/tracking_accuracy.py). Also printed: the final position error of both, as a check that both track.

Needs the peer extra: ``pip install 'papf[peer]'`` (``make bench`` installs it).
Run: ``.venv/bin/python benchmarks/stone_soup_peer.py``.
"""

from __future__ import annotations

import datetime
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from tracker_steps import BEFORE, field  # noqa: E402

from papf.tracking import RangeBearingSensor, make_tracker  # noqa: E402

try:
    from stonesoup.dataassociator.neighbour import GNNWith2DAssignment
    from stonesoup.deleter.time import UpdateTimeStepsDeleter
    from stonesoup.hypothesiser.distance import DistanceHypothesiser
    from stonesoup.initiator.simple import MultiMeasurementInitiator
    from stonesoup.measures import Mahalanobis
    from stonesoup.models.measurement.nonlinear import CartesianToBearingRange
    from stonesoup.models.transition.linear import CombinedLinearGaussianTransitionModel, RandomWalk
    from stonesoup.predictor.kalman import ExtendedKalmanPredictor
    from stonesoup.tracker.simple import MultiTargetTracker
    from stonesoup.types.angle import Bearing
    from stonesoup.types.array import CovarianceMatrix, StateVector
    from stonesoup.types.detection import Detection
    from stonesoup.types.state import GaussianState
    from stonesoup.types.track import Track
    from stonesoup.updater.kalman import ExtendedKalmanUpdater
except ImportError:  # said, not skipped silently
    sys.exit("benchmarks/stone_soup_peer.py needs Stone Soup: pip install 'papf[peer]'")

GATE = math.sqrt(13.815510557964274)  # the 99.9 % quantile of χ²₂, as a distance
EPOCH = datetime.datetime(2026, 1, 1)


def scans(n, steps):
    rng = np.random.default_rng(n)
    scenario = field(n, rng)
    truth = scenario.draw_truth(rng)
    sensor = RangeBearingSensor()
    poses = [np.array([0.05 * k, 0.05 * k, math.pi / 4]) for k in range(steps)]
    return scenario, truth, poses, [sensor.measure(0.1 * k, poses[k], truth, rng) for k in range(steps)]


def stone_soup_detections(scan, when):
    x, y, heading = scan.pose
    model = CartesianToBearingRange(ndim_state=2, mapping=(0, 1), noise_covar=CovarianceMatrix(np.diag(
        [scan.R[1, 1], scan.R[0, 0]])), translation_offset=StateVector([[x], [y]]),
        rotation_offset=StateVector([[0.0], [0.0], [heading]]))
    return {Detection(StateVector([[Bearing(b)], [r]]), timestamp=when, measurement_model=model) for r, b in scan.z}


def stone_soup_tracker(scenario, q):
    transition = CombinedLinearGaussianTransitionModel([RandomWalk(q), RandomWalk(q)])
    predictor = ExtendedKalmanPredictor(transition)
    updater = ExtendedKalmanUpdater(measurement_model=None)
    hypothesiser = DistanceHypothesiser(predictor, updater, measure=Mahalanobis(), missed_distance=GATE)
    associator = GNNWith2DAssignment(hypothesiser)
    initiator = MultiMeasurementInitiator(
        prior_state=GaussianState(StateVector([[0.0], [0.0]]), CovarianceMatrix(np.diag([100.0, 100.0]))),
        deleter=UpdateTimeStepsDeleter(3), data_associator=associator, updater=updater, min_points=3)
    tracker = MultiTargetTracker(initiator=initiator, deleter=UpdateTimeStepsDeleter(6), detector=None,
                                 data_associator=associator, updater=updater)
    for o in scenario.obstacles:
        tracker._tracks.add(Track([GaussianState(StateVector(np.reshape(o.mean, (2, 1))), CovarianceMatrix(np.array(o.cov)),
                                                 timestamp=EPOCH)]))
    return tracker


def final_error(means, truth):
    """Mean distance from each true obstacle to the nearest estimate."""
    means = np.asarray(means, float).reshape(-1, 2)
    return float(np.mean([np.min(np.hypot(*(means - t).T)) for t in truth])) if len(means) else float("nan")


def papf_run(scenario, poses, made, params):
    """(seconds per step, estimates at the end) of one pass of papf's EKF over the scans."""
    papf = make_tracker("ekf", **params)
    papf.reset(scenario, np.random.default_rng(0))
    papf.update(0.0, poses[0], made[0])
    start = time.perf_counter()
    for k in range(1, len(made)):
        estimates = papf.update(0.1 * k, poses[k], made[k])
    return (time.perf_counter() - start) / (len(made) - 1), estimates, papf.motion_model.q


def peer_run(scenario, made, q):
    """(seconds per step, tracks at the end) of one pass of the Stone Soup tracker."""
    peer = stone_soup_tracker(scenario, q=q)
    stamps = [EPOCH + datetime.timedelta(seconds=0.1 * k) for k in range(len(made))]
    detections = [stone_soup_detections(s, when) for s, when in zip(made, stamps)]
    peer.detector_iter = iter(zip(stamps[1:], detections[1:]))
    start = time.perf_counter()
    for _ in range(1, len(made)):
        _, tracks = next(peer)
    return (time.perf_counter() - start) / (len(made) - 1), tracks


def main(steps=150, repeats=7):
    print(f"tracker step on identical scans ({steps} scans of the benchmark field), papf EKF against Stone Soup; "
          f"the median of {repeats} passes each, taken in turn (one pass is noisy at these sub-millisecond steps)")
    for n in (3, 30):
        scenario, truth, poses, made = scans(n, steps)
        times = {"before": [], "default": [], "peer": []}
        for _ in range(repeats):
            for label, params in (("before", BEFORE), ("default", {})):
                step, estimates, q = papf_run(scenario, poses, made, params)
                times[label].append(step)
                ours_error = final_error(estimates.means[estimates.confirmed], truth)
                times[label + " error"] = ours_error
            step, tracks = peer_run(scenario, made, q)
            times["peer"].append(step)
        theirs = float(np.median(times["peer"]))
        peer_error = final_error([np.ravel(t.state_vector)[:2] for t in tracks], truth)
        for label in ("before", "default"):
            step = float(np.median(times[label]))
            # each pass of papf paired with the Stone Soup pass run right after it
            ratios = np.array(times["peer"]) / np.array(times[label])
            print(f"  {n:>3d} obstacles  papf {label:<8s} {step * 1e3:7.2f} ms  Stone Soup {theirs * 1e3:7.2f} ms  "
                  f"(papf {np.median(ratios):5.1f} times faster, the median of the paired passes; they range "
                  f"{ratios.min():.1f}-{ratios.max():.1f})  final error papf {times[label + ' error']:.3f} m, "
                  f"Stone Soup {peer_error:.3f} m")

if __name__ == "__main__":
    main()
