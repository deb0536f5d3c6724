"""Benchmark of one planner step (obstacle estimates in, heading out) for 3 and 30
obstacles, every registered planner. Planners that use velocities are handed moving
obstacles (1 m/s, σ_v = 0.14 m/s, with a position–velocity cross-covariance), as a
constant-velocity tracker gives them. papf-guided's step is amortised over its replanning
(the same estimates every call: a route every ``replan_period`` calls).

Then the PAPF's fused step beside the two calls it replaced, and papf-guided's route
(planning/route.py) alone, on a 60 m × 60 m area: 3 and 30 static obstacles with the
paper's priors and a route within δ; the same with the broad priors of the step benchmark
(σ_major 2 m), where the vehicle starts among them and no route meets δ (the least-risk
route, the slow case before the bounds-first search); case 2's priors; and sharp, elongated
and very broad estimates scattered over the square (the vehicle among the elongated and
broad ones). Each beside the
code path before (``route.BOUNDS_FIRST = False``), in turn in the same process; the
least-risk routes also beside their bottleneck search keyed by the level alone (before it
took equal levels in A*'s order: ``tests/previous_bottleneck.py``).

Run: ``make bench`` (or ``.venv/bin/python benchmarks/planner_steps.py``).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from papf.pipeline import get_scenario, run_episode
from papf.planning import lattice as lattice_module
from papf.planning import route as route_module
from papf.planning.registry import PLANNERS, make_planner
from papf.planning.route import plan_route

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from previous_bottleneck import level_only_bottleneck  # noqa: E402
from references import every_heading_risk_sampling, two_call_papf, whole_fan_first_bounded  # noqa: E402


def step_time(name, n, calls=400, planner=None):
    rng = np.random.default_rng(n)
    means = rng.uniform(0, 30, (n, 2))
    covs = np.tile(np.array([[3.6, 1.2], [1.2, 2.4]]), (n, 1, 1))
    planner = make_planner(name) if planner is None else planner
    position, goal = np.array([15.0, 12.0]), np.array([30.0, 30.0])
    extra = {}
    if getattr(planner, "uses_velocity", False):
        angle = rng.uniform(0, 2 * np.pi, n)
        extra = dict(velocities=np.stack([np.cos(angle), np.sin(angle)], axis=1),
                     velocity_covs=np.tile(np.eye(2) * 0.02, (n, 1, 1)),
                     cross_covs=np.tile(np.eye(2) * 0.05, (n, 1, 1)), own_speed=1.0)
    planner.command(position, 0.0, goal, means, covs, rng, **extra)
    start = time.perf_counter()
    for _ in range(calls):
        planner.command(position, 0.0, goal, means, covs, rng, **extra)
    return (time.perf_counter() - start) / calls


def route_time(start, goal, means, covs, repeats=5):
    """(median seconds of one route, the route)."""
    route = plan_route(start, goal, means, covs, 5.0, 0.05)
    times = []
    for _ in range(repeats):
        begin = time.perf_counter()
        route = plan_route(start, goal, means, covs, 5.0, 0.05)
        times.append(time.perf_counter() - begin)
    return float(np.median(times)), route


def main():
    case2 = get_scenario("paper-case2")
    print("planner step, one core")
    for name in PLANNERS:
        print(f"  {name:<14s}" + "".join(f"{n:>4d} obstacles {step_time(name, n) * 1e6:9.1f} us   " for n in (3, 30)))
    print("papf's step in one compiled call (potentials.paper_step) beside the two calls it replaced "
          "(relative_risk, then paper_field: tests/references.py two_call_papf), in turn, 5 passes each")
    for n in (3, 30):
        fused, two = [], []
        for _ in range(5):
            fused.append(step_time("papf", n))
            two.append(step_time("papf", n, planner=two_call_papf()))
        print(f"  {n:>3d} obstacles  one call {min(fused) * 1e6:7.1f} us, two calls {min(two) * 1e6:7.1f} us "
              f"({min(two) / min(fused):.2f}x; best of 5)")
    print("risk-sampling settled by the bound (point_risk.first_bounded_heading) beside the step that computes eq. (12) "
          "for every heading (tests/references.py every_heading_risk_sampling), in turn, 5 passes each; and its "
          "case-2 oracle episode, best of 3 each")
    for n in (3, 30):
        settled, every = [], []
        for _ in range(5):
            settled.append(step_time("risk-sampling", n))
            every.append(step_time("risk-sampling", n, planner=every_heading_risk_sampling()))
        print(f"  {n:>3d} obstacles  settled {min(settled) * 1e6:7.1f} us, every heading {min(every) * 1e6:7.1f} us "
              f"({min(every) / min(settled):.2f}x; best of 5)")
    episode = {}
    for label, planner in (("settled", make_planner("risk-sampling")), ("every heading", every_heading_risk_sampling())) * 3:
        begin = time.perf_counter()
        run_episode(case2, planner, seed=0)
        episode.setdefault(label, []).append(time.perf_counter() - begin)
    print(f"  case-2 episode, oracle: settled {min(episode['settled']) * 1e3:.1f} ms, every heading "
          f"{min(episode['every heading']) * 1e3:.1f} ms ({min(episode['every heading']) / min(episode['settled']):.2f}x)")
    print("risk-sampling's fan bounded heading by heading up to the first within δ (point_risk.first_bounded_heading) "
          "beside the whole fan's bound in NumPy (tests/references.py whole_fan_first_bounded, the code path "
          "before), in turn, 5 passes each; and its case-2 episode with the EKF in the loop, best of 3 each")
    from papf.planning import planners as planner_module
    from papf.tracking import make_tracker

    heading_by_heading = planner_module.first_bounded_heading

    def with_whole_fan(fn):
        planner_module.first_bounded_heading = whole_fan_first_bounded
        try:
            return fn()
        finally:
            planner_module.first_bounded_heading = heading_by_heading

    for n in (3, 30):
        now, before = [], []
        for _ in range(5):
            now.append(step_time("risk-sampling", n))
            before.append(with_whole_fan(lambda: step_time("risk-sampling", n)))
        print(f"  {n:>3d} obstacles  heading by heading {min(now) * 1e6:7.1f} us, whole fan {min(before) * 1e6:7.1f} us "
              f"({min(before) / min(now):.2f}x; best of 5)")

    def tracked_episode():
        begin = time.perf_counter()
        run_episode(case2, make_planner("risk-sampling"), seed=0, tracker=make_tracker("ekf"), max_steps=900)
        return time.perf_counter() - begin

    now, before = [], []
    for _ in range(3):
        now.append(tracked_episode())
        before.append(with_whole_fan(tracked_episode))
    print(f"  case-2 episode, EKF: heading by heading {min(now) * 1e3:.0f} ms, whole fan {min(before) * 1e3:.0f} ms "
          f"({min(before) / min(now):.2f}x)")
    print("papf-guided: one route, δ = 0.05, 0.5 m lattice (the median of 5), beside the code path before "
          "(route.BOUNDS_FIRST = False: eq. (12) at every node the search visits, the least-risk route over the "
          "whole lattice's risk), in turn")
    paper_prior = np.array([[1.0, 0.2], [0.2, 0.8]])
    broad = np.array([[3.6, 1.2], [1.2, 2.4]])
    rows = []
    for label, cov, start in (("paper's priors, 60 m x 60 m", paper_prior, (0.0, 0.0)),
                              ("broad priors, vehicle among them", broad, (15.0, 12.0))):
        for n in (3, 30):
            rng = np.random.default_rng(n)
            means = rng.uniform(2, 58, (n, 2)) if start == (0.0, 0.0) else rng.uniform(0, 30, (n, 2))
            goal = (60.0, 60.0) if start == (0.0, 0.0) else (30.0, 30.0)
            rows.append((label, start, goal, means, np.tile(cov, (n, 1, 1))))
    rows.append(("case 2 priors", case2.start, case2.goal, np.array([o.mean for o in case2.obstacles]),
                 np.array([o.cov for o in case2.obstacles])))
    # the rest of the domain a user meets: a tracker's sharp estimates, elongated ones (which
    # the ray rule does not certify: the general method), and very broad ones
    for label, major, condition in (("sharp (sigma 0.2 m, condition 4)", 0.2, 4.0),
                                    ("elongated (sigma 1 m, condition 400)", 1.0, 400.0),
                                    ("very broad (sigma 4 m, condition 2)", 4.0, 2.0)):
        for n in (3, 30):
            rng = np.random.default_rng(n + 7)
            means = rng.uniform(0, 60, (n, 2))
            angle = rng.uniform(0, np.pi, n)
            c, s = np.cos(angle), np.sin(angle)
            turn = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
            covs = turn @ np.diag([major**2, major**2 / condition]) @ np.swapaxes(turn, 1, 2)
            start = (0.0, 0.0) if major < 1.0 else tuple(means[0] + 0.5)
            rows.append((label, start, (60.0, 60.0), means, covs))
    for label, start, goal, means, covs in rows:
        seconds, route = route_time(start, goal, means, covs)
        route_module.BOUNDS_FIRST = False
        try:
            before, previous = route_time(start, goal, means, covs)
        finally:
            route_module.BOUNDS_FIRST = True
        assert previous.bound == route.bound and np.array_equal(previous.points, route.points)
        flooding = ""
        if not route.feasible:  # the least-risk route: beside its search keyed by the level alone
            route_module._lazy_bottleneck = level_only_bottleneck
            try:
                level_only, same = route_time(start, goal, means, covs)
            finally:
                route_module._lazy_bottleneck = lattice_module._lazy_bottleneck
            assert same.bound == route.bound and np.array_equal(same.points, route.points)
            flooding = f"; its bottleneck search keyed by the level alone {level_only * 1e3:.1f} ms ({level_only / seconds:.1f}x)"
        print(f"  {label:<38s} {len(means):>3d} obstacles {seconds * 1e3:8.1f} ms  (within δ: {route.feasible}, "
              f"lattice {route.resolution:.2f} m, length {route.length:.1f} m); the code path before "
              f"{before * 1e3:.1f} ms ({before / seconds:.1f}x), the same route{flooding}")

if __name__ == "__main__":
    main()
