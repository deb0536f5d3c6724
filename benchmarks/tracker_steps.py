"""Benchmark of the trackers: one step (predict, associate, update) for 3 and 30
obstacles, and one case-2 episode with the EKF in the loop.

Run: ``make bench`` (or ``.venv/bin/python benchmarks/tracker_steps.py``). Prints the figures
the README quotes.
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
from references import numpy_code_path, previous_ukf_callbacks  # noqa: E402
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
    print("the UKF beside the same filter with its callbacks before (the residual in NumPy for each sigma point, "
          "F(dt) from the shared cache: tests/references.py previous_ukf_callbacks)")
    for n in (3, 30):
        def previous():
            with previous_ukf_callbacks():
                return step_time("ukf", n)

        before, now, ratio, lo, hi = paired(previous, lambda: step_time("ukf", n))
        print(f"  ukf  {n:>3d} obstacles  before {before * 1e3:6.2f} ms, now {now * 1e3:6.2f} ms per step "
              f"({ratio:.2f} times faster, passes {lo:.2f}-{hi:.2f})")
    scenario = get_scenario("paper-case2")

    def ukf_episode():
        start = time.perf_counter()
        run_episode(scenario, ProbabilisticAPF(), seed=0, tracker=make_tracker("ukf"))
        return time.perf_counter() - start

    def previous_ukf_episode():
        with previous_ukf_callbacks():
            return ukf_episode()

    before, now, ratio, lo, hi = paired(previous_ukf_episode, ukf_episode, repeats=3)
    print(f"case-2 PAPF episode, UKF in the loop: {now:.2f} s wall; with the callbacks before {before:.2f} s "
          f"({ratio:.2f} times faster, passes {lo:.2f}-{hi:.2f})")
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        episode = run_episode(scenario, ProbabilisticAPF(), seed=0, tracker=make_tracker("ekf"))
        best = min(best, time.perf_counter() - start)
    print(f"case-2 PAPF episode, EKF in the loop: {best:.2f} s wall ({episode.summary['steps']} steps, "
          f"outcome {episode.summary['outcome']})")


if __name__ == "__main__":
    main()
