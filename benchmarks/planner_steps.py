"""Benchmark of one planner step (obstacle estimates in, heading out) for 3 and 30
obstacles, every registered planner. Planners that use velocities are handed moving
obstacles (1 m/s, σ_v = 0.14 m/s, with a position–velocity cross-covariance), as a
constant-velocity tracker gives them.

Run: ``make bench`` (or ``.venv/bin/python benchmarks/planner_steps.py``).
"""

from __future__ import annotations

import time

import numpy as np

from papf.planning.registry import PLANNERS, make_planner


def step_time(name, n, calls=400):
    rng = np.random.default_rng(n)
    means = rng.uniform(0, 30, (n, 2))
    covs = np.tile(np.array([[3.6, 1.2], [1.2, 2.4]]), (n, 1, 1))
    planner = make_planner(name)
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


def main():
    print("planner step, one core")
    for name in PLANNERS:
        print(f"  {name:<14s}" + "".join(f"{n:>4d} obstacles {step_time(name, n) * 1e6:9.1f} us   " for n in (3, 30)))


if __name__ == "__main__":
    main()
