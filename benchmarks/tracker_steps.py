"""Benchmark of the trackers: one step (predict, associate, update) for 3 and 30
obstacles, and one case-2 episode with the EKF in the loop.

Run: ``make bench`` (or ``.venv/bin/python benchmarks/tracker_steps.py``). Prints the figures
the README quotes.

The profile (its last lines, :func:`profile_split`; 2026-12-18, 18:15, after the UKF's
sigma-point sums (papf.tracking.unscented) and the evaluation's span loops
(papf.pipeline.spans) were compiled): of a case-2 PAPF episode with the EKF in the loop
(1,500 steps, 1.45 s under the profiler, 0.83 s without it), filterpy's own calls take
34 %, our callbacks inside them 5 %, the filter wrappers around them 10 %, the association
15 %, the tracker's other bookkeeping (tentative tracks from clutter: 716 filterpy filters
made and dropped an episode) 18 %, the sensor 7 %, the planner 4 %, the summary row 1 %
(10 % before its loops were compiled) and the loop with its recording 6 %. With the UKF
(1.59 s profiled, 0.91 s without): filterpy 19 %, our callbacks and compiled sums 20 %,
wrappers 16 %, association 13 %, bookkeeping 17 %, sensor 6 %, planner 4 %, row 1 %, loop
5 %. Timed alone (:func:`filterpy_floor`), filterpy's EKF update takes 47.7 µs and its
predict 7.2 µs in that run (38.9 and 6.9 µs at 16:25, a faster hour); the episode makes
4,231 updates and 6,655 predicts: 0.21–0.25 s of filterpy at that hour. On 2026-12-20 at
03:26, a fast hour, the episode took 0.65 s and filterpy's update and predict 21.3 and
5.0 µs, 0.12 s of it: the speed issue's 0.25 s for the whole episode (sensor,
association, planner and row included) would need the other 0.53 s cut about fourfold,
and no part of the profile is that large. Its 0.5 s for the UKF episode is not reached
either (0.77 s at 03:26, 0.91 s at 18:15): without any of filterpy, our sums and the
wrappers, the rest (association, bookkeeping, sensor, planner, row, loop) is 46 % of it.
Those seconds move with the hour; ``benchmarks/episode_speed.py`` times the episodes beside
the code at the issue's filing, in turn, and finds filterpy's own calls alone at about a
quarter of the step at filing (the README's speed section has both runs).
"""

from __future__ import annotations

import math
import time

import sys
from pathlib import Path

import numpy as np

from papf.pipeline import ObstaclePrior, Scenario, get_scenario, run_episode
from papf.planning.planners import ProbabilisticAPF
from papf.tracking import RangeBearingSensor, make_tracker

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from references import (  # noqa: E402
    filterpy_ukf,
    numpy_code_path,
    numpy_measure,
    python_paired_spans,
    python_step_arrays,
    python_tracking_metrics,
)
from tracking_accuracy import BEFORE  # noqa: E402


def field(n, rng):
    """n obstacles scattered within 25 m of the origin, priors like the paper's."""
    means = rng.uniform(-18, 18, (n, 2))
    obstacles = tuple(ObstaclePrior(tuple(m), ((1.0, 0.2), (0.2, 0.8))) for m in means)
    return Scenario(f"field-{n}", (0.0, 0.0), (30.0, 30.0), obstacles)


def step_time(name, n, steps=200, numpy_path=False, **params):
    """Seconds per tracker step over ``steps`` scans of the benchmark field; with
    ``numpy_path`` the association geometry takes the NumPy code path that the compiled
    gating replaced (tests/references.py)."""
    rng = np.random.default_rng(n)
    scenario = field(n, rng)
    truth = scenario.draw_truth(rng)
    sensor = RangeBearingSensor()
    poses = [np.array([0.05 * k, 0.05 * k, math.pi / 4]) for k in range(steps)]
    scans = [sensor.measure(0.1 * k, poses[k], truth, rng) for k in range(steps)]
    if numpy_path:
        associator, convert = numpy_code_path()
        params = {**params, "associator": associator}
        scans = [convert(s) for s in scans]
    tracker = make_tracker(name, **params)
    tracker.reset(scenario, rng)
    tracker.update(0.0, poses[0], scans[0])
    start = time.perf_counter()
    for k in range(1, steps):
        tracker.update(0.1 * k, poses[k], scans[k])
    return (time.perf_counter() - start) / (steps - 1)


def paired(first, second, repeats=7):
    """(median first, median second, median and range of the ratios first/second) over
    ``repeats`` passes taken in turn (these sub-millisecond steps are noisy: one pass is not
    a figure)."""
    a, b = [], []
    for _ in range(repeats):
        a.append(first())
        b.append(second())
    ratios = np.array(a) / np.array(b)
    return float(np.median(a)), float(np.median(b)), float(np.median(ratios)), float(ratios.min()), float(ratios.max())


def _cumulative(stats, file_part, *names):
    """Seconds under the profiler in the functions ``names`` of files whose path holds ``file_part``."""
    return sum(v[3] for (path, _, fn), v in stats.stats.items() if file_part in path and fn in names)


def profile_split(tracker):
    """Where a case-2 PAPF episode with ``tracker`` in the loop spends its time, from
    cProfile's cumulative times (the profiler's overhead inflates Python calls, so the
    shares, not the seconds, are the figure): filterpy's own calls, our callbacks inside
    them (Jacobian, h(x), residuals; the UKF's compiled sums and sigma points), the filter
    wrappers around them (covariance settling, the PDA mixture, NIS), the association
    (gating, assignment, weights, view probabilities), the rest of the tracker's
    bookkeeping, the sensor, the planner, the episode's summary row, and the loop with its
    recording."""
    import cProfile
    import pstats

    scenario = get_scenario("paper-case2")
    run_episode(scenario, ProbabilisticAPF(), seed=0, tracker=make_tracker(tracker))
    profiler = cProfile.Profile()
    profiler.enable()
    run_episode(scenario, ProbabilisticAPF(), seed=0, tracker=make_tracker(tracker))
    profiler.disable()
    stats = pstats.Stats(profiler)
    total = _cumulative(stats, "pipeline/episode.py", "run_episode")
    filterpy = _cumulative(stats, "filterpy/kalman/" + ("EKF.py" if tracker == "ekf" else "UKF.py"),
                           "update", "predict", "__init__")
    callbacks = _cumulative(stats, "tracking/", "_position_jacobian", "_position_measurement", "_wrapped_residual",
                            "_hx", "measurement_residual", "sigma_points", "propagated", "transform",
                            "cross_variance", "inverse")
    wrappers = _cumulative(stats, "tracking/filters.py", "update", "predict", "__init__")
    tracker_all = _cumulative(stats, "tracking/trackers.py", "update")
    association = (_cumulative(stats, "tracking/association.py", "associate_gated")
                   + _cumulative(stats, "tracking/gating.py", "association_weights", "surely_in_view")
                   + _cumulative(stats, "tracking/sensors.py", "view_probability", "clutter_density"))
    sensor = _cumulative(stats, "tracking/sensors.py", "measure")
    planner = _cumulative(stats, "planning/planners.py", "command")
    row = _cumulative(stats, "pipeline/evaluation.py", "summary", "step_arrays", "paired_spans")
    parts = [("filterpy's own calls", filterpy - callbacks), ("our callbacks inside them", callbacks),
             ("the filter wrappers around them", wrappers - filterpy), ("association", association),
             ("the tracker's other bookkeeping", tracker_all - wrappers - association), ("sensor", sensor),
             ("planner", planner), ("summary row", row),
             ("the loop and its recording", total - tracker_all - sensor - planner - row)]
    started = _calls(stats, "tracking/trackers.py", "_spawn") - len(scenario.obstacles)  # less the priors' tracks
    print(f"  {tracker}: {total:.2f} s under the profiler; " + ", ".join(f"{label} {seconds / total:.0%}"
                                                                      for label, seconds in parts)
          + f"; {started:,} tracks started from detections")


def _calls(stats, file_part, name):
    return sum(v[1] for (path, _, fn), v in stats.stats.items() if file_part in path and fn == name)


def filterpy_floor():
    """Seconds of one filterpy EKF update (a range/bearing detection, our callbacks) and one
    predict of a static 2-D track, timed alone (best of 5 passes of 5,000 calls), and the
    counts of both in the case-2 episode: the part of the episode no overhead work removes."""
    import cProfile
    import pstats
    import timeit

    from papf.tracking import filters
    from papf.tracking.models import StaticModel

    track = filters.EKFFilter(StaticModel(), [10.0, 5.0], np.diag([1.0, 0.8]))
    kf, pose, R = track.kf, np.array([0.0, 0.0, 0.3]), np.diag([0.25, math.radians(2.0) ** 2])
    x0, P0, z = kf.x.copy(), kf.P.copy(), np.array([[11.1], [0.15]])

    def update():
        kf.x, kf.P = x0, P0
        kf.update(z, filters._position_jacobian, filters._position_measurement, R=R, args=(pose, 2),
                  hx_args=(pose,), residual=filters._wrapped_residual)

    def reset():
        kf.x, kf.P = x0, P0

    calls = 5000
    one_update = (min(timeit.repeat(update, number=calls, repeat=5)) - min(timeit.repeat(reset, number=calls, repeat=5))) / calls
    one_predict = min(timeit.repeat(lambda: track.predict(0.1), number=calls, repeat=5)) / calls
    profiler = cProfile.Profile()
    profiler.enable()
    run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=0, tracker=make_tracker("ekf"))
    profiler.disable()
    stats = pstats.Stats(profiler)
    updates, predicts = _calls(stats, "filterpy/kalman/EKF.py", "update"), _calls(stats, "filterpy/kalman/EKF.py", "predict")
    print(f"  filterpy's EKF alone: update {one_update * 1e6:.1f} us, predict (with our F, Q) {one_predict * 1e6:.1f} us; "
          f"the case-2 episode makes {updates:,} updates and {predicts:,} predicts: "
          f"{(updates * one_update + predicts * one_predict):.2f} s of filterpy")


def sensor_beside_numpy():
    """The default sensor's scan of three obstacles, and the case-2 EKF episode, beside the
    same with the scan made in NumPy (tests/references.py numpy_measure: the code path
    before its geometry was compiled), in turn."""
    from papf.tracking.sensors import RangeBearingSensor as Sensor

    compiled = Sensor.measure
    truth, pose = np.array([[10.0, 10.0], [20.0, 15.0], [25.0, 30.0]]), np.array([5.0, 5.0, 0.3])

    def with_numpy(fn):
        Sensor.measure = lambda self, t, p, x, rng: numpy_measure(self, t, p, x, rng)
        try:
            return fn()
        finally:
            Sensor.measure = compiled

    def scans():
        sensor, rng = Sensor(), np.random.default_rng(0)
        start = time.perf_counter()
        for _ in range(5000):
            sensor.measure(0.0, pose, truth, rng)
        return (time.perf_counter() - start) / 5000

    def episode():
        start = time.perf_counter()
        run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=0, tracker=make_tracker("ekf"))
        return time.perf_counter() - start

    before, now, ratio, lo, hi = paired(lambda: with_numpy(scans), scans)
    print(f"the sensor's scan, 3 obstacles: {now * 1e6:.1f} us, in NumPy {before * 1e6:.1f} us "
          f"({ratio:.2f} times faster, passes {lo:.2f}-{hi:.2f})")
    before, now, ratio, lo, hi = paired(lambda: with_numpy(episode), episode, repeats=3)
    print(f"case-2 PAPF episode, EKF in the loop: {now:.2f} s wall; with the scan in NumPy {before:.2f} s "
          f"({ratio:.2f} times faster, passes {lo:.2f}-{hi:.2f})")


def evaluation_beside_python():
    """The evaluation of a case-2 EKF episode's 1,501 spans (the pairing of tracks with
    obstacles, the per-step arrays, the tracking metrics) compiled (papf.pipeline.spans),
    beside the Python loops it replaced (tests/references.py python_*), on the same
    recording, in turn."""
    from papf.pipeline import evaluation

    rec = run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=0, tracker=make_tracker("ekf")).recording

    def timed(paired_spans, step_arrays, tracking_metrics):
        def run():
            start = time.perf_counter()
            for _ in range(5):
                spans = paired_spans(rec)
                step_arrays(rec, spans)
                tracking_metrics(rec, spans)
            return (time.perf_counter() - start) / 5
        return run

    before, now, ratio, lo, hi = paired(timed(python_paired_spans, python_step_arrays, python_tracking_metrics),
                                        timed(evaluation.paired_spans, evaluation.step_arrays,
                                              evaluation.tracking_metrics), repeats=5)
    print(f"the case-2 EKF episode's evaluation ({len(rec.spans):,} spans): compiled {now * 1e3:.1f} ms, "
          f"the Python loops {before * 1e3:.1f} ms ({ratio:.1f} times faster, passes {lo:.1f}-{hi:.1f})")


def main():
    print("tracker step (predict all tracks, GNN association, updates), default sensor")
    for name in ("ekf", "ukf"):
        for n in (3, 30):
            print(f"  {name:<4s} {n:>3d} obstacles  {step_time(name, n) * 1e3:8.2f} ms per step")
    print("the default EKF beside the track management before issue 12 (BEFORE in tests/tracking_accuracy.py)")
    for n in (3, 30):
        before, default, ratio, lo, hi = paired(lambda: step_time("ekf", n, **BEFORE), lambda: step_time("ekf", n))
        print(f"  ekf  {n:>3d} obstacles  before {before * 1e3:6.2f} ms, default {default * 1e3:6.2f} ms "
              f"per step (before/default {ratio:.2f}, passes {lo:.2f}-{hi:.2f})")
    print("the default EKF (soft updates, PDA-weighted) beside the same tracker with hard updates (soft_update=false)")
    for n in (3, 30):
        hard, soft, ratio, lo, hi = paired(lambda: step_time("ekf", n, soft_update=False), lambda: step_time("ekf", n))
        print(f"  ekf  {n:>3d} obstacles  hard {hard * 1e3:6.2f} ms, soft {soft * 1e3:6.2f} ms per step "
              f"(hard/soft {ratio:.2f}, passes {lo:.2f}-{hi:.2f})")
    print("the default EKF beside the same step with each update settled in Python (repair_covariance, then "
          "moment_matched: the path before filters.settled_2x2)")
    from papf.tracking import filters

    compiled_settle = filters.settled_2x2

    def python_settled():
        filters.settled_2x2 = lambda P, x0, P0, x1, weight: (x1, P, False, False)  # "not done": the Python path
        try:
            return step_time("ekf", n)
        finally:
            filters.settled_2x2 = compiled_settle

    for n in (3, 30):
        before, default, ratio, lo, hi = paired(python_settled, lambda: step_time("ekf", n))
        print(f"  ekf  {n:>3d} obstacles  Python settling {before * 1e3:6.2f} ms, compiled {default * 1e3:6.2f} ms "
              f"per step ({ratio:.2f} times faster, passes {lo:.2f}-{hi:.2f})")
    print("the default EKF beside the code path before the compiled gating (association geometry, view probability "
          "and admission in NumPy: tests/references.py numpy_code_path)")
    for name in ("ekf", "ukf"):
        for n in (3, 30):
            numpy_path, compiled, ratio, lo, hi = paired(lambda: step_time(name, n, numpy_path=True),
                                                         lambda: step_time(name, n))
            print(f"  {name:<4s} {n:>3d} obstacles  NumPy path {numpy_path * 1e3:6.2f} ms, compiled {compiled * 1e3:6.2f} ms "
                  f"per step ({ratio:.2f} times faster, passes {lo:.2f}-{hi:.2f})")
    print("the UKF beside filterpy's plain UnscentedKalmanFilter with the same callbacks (its sigma points, "
          "unscented transforms and cross covariance in Python: tests/references.py filterpy_ukf, the code path "
          "before papf.tracking.unscented)")
    for n in (3, 30):
        def plain():
            with filterpy_ukf():
                return step_time("ukf", n)

        before, now, ratio, lo, hi = paired(plain, lambda: step_time("ukf", n))
        print(f"  ukf  {n:>3d} obstacles  filterpy's sums {before * 1e3:6.2f} ms, compiled {now * 1e3:6.2f} ms per step "
              f"({ratio:.2f} times faster, passes {lo:.2f}-{hi:.2f})")
    scenario = get_scenario("paper-case2")
    steps = {}

    def ukf_episode(label="compiled"):
        start = time.perf_counter()
        episode = run_episode(scenario, ProbabilisticAPF(), seed=0, tracker=make_tracker("ukf"))
        steps[label] = episode.summary["steps"]
        return time.perf_counter() - start

    def plain_ukf_episode():
        with filterpy_ukf():
            return ukf_episode("plain")

    before, now, ratio, lo, hi = paired(plain_ukf_episode, ukf_episode, repeats=3)
    print(f"case-2 PAPF episode, UKF in the loop: {now:.2f} s wall ({steps['compiled']} steps); with filterpy's "
          f"sums {before:.2f} s ({steps['plain']} steps; {ratio:.2f} times faster, passes {lo:.2f}-{hi:.2f})")
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        episode = run_episode(scenario, ProbabilisticAPF(), seed=0, tracker=make_tracker("ekf"))
        best = min(best, time.perf_counter() - start)
    print(f"case-2 PAPF episode, EKF in the loop: {best:.2f} s wall ({episode.summary['steps']} steps, "
          f"outcome {episode.summary['outcome']})")
    sensor_beside_numpy()
    evaluation_beside_python()
    print("where the case-2 episode's time goes (cProfile, cumulative)")
    for name in ("ekf", "ukf"):
        profile_split(name)
    filterpy_floor()


if __name__ == "__main__":
    main()
