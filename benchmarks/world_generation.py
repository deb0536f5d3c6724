"""What a generated world costs beside the episode run on it.

For each scenario family (its defaults, and a crowded or narrow variant), 10 worlds: the
time to draw the world and to compute its descriptors (uncached; the runner computes them
once per world and process, and every planner and tracker of a replicate shares them),
beside one PAPF episode on that world with the paper's oracle and one with the EKF, in the
same process. Prints the medians, their ratio (world / episode) and the largest ratio of one
world to its own oracle episode; the issue's target is at most 5 %. Then the lattice's accuracy: the shortest safe path of ten worlds of 16
obstacles on the default 0.5 m lattice against a 0.25 m one.

Run: ``.venv/bin/python benchmarks/world_generation.py`` (about 3 minutes).
"""

from __future__ import annotations

import time

import numpy as np

from papf.pipeline.descriptors import world_descriptors
from papf.pipeline.episode import run_episode
from papf.pipeline.families import make_family
from papf.planning.planners import ProbabilisticAPF
from papf.tracking import make_tracker

CASES = [("random-static", {}), ("random-static", {"obstacles": 30, "min_separation": 2.0}),
         ("gap", {}), ("gap", {"width": 0.5, "obstacles": 4, "clutter": 6}),
         ("random-moving", {}), ("random-moving", {"static": 10, "movers": 5})]


def main(worlds=10):
    # warm up: the first call in a process loads the compiled kernels from numba's cache
    warm = make_family("random-static").draw(np.random.default_rng(12345))
    world_descriptors(warm.start, warm.goal, np.array([o.truth for o in warm.obstacles]), 5.0, 1.0)
    run_episode(warm, ProbabilisticAPF(), seed=0, max_steps=5)
    print("family (parameters)                              world + descriptors   oracle episode   EKF episode"
          "   world/oracle  world/EKF  worst world/oracle")
    for name, params in CASES:
        family = make_family(name, **params)
        made, oracle, ekf = [], [], []
        for seed in range(worlds):
            start = time.perf_counter()
            scenario = family.draw(np.random.default_rng(seed))
            truth = np.array([o.truth for o in scenario.obstacles])
            world_descriptors(scenario.start, scenario.goal, truth, scenario.danger_radius, scenario.collision_radius)
            made.append(time.perf_counter() - start)
            for times, tracker in ((oracle, None), (ekf, make_tracker("ekf"))):
                start = time.perf_counter()
                run_episode(scenario, ProbabilisticAPF(), seed=seed, tracker=tracker)
                times.append(time.perf_counter() - start)
        w, o, e = (float(np.median(v)) for v in (made, oracle, ekf))
        label = f"{name} {params}" if params else name
        worst = max(a / b for a, b in zip(made, oracle))  # the world whose own episode it costs most beside
        print(f"{label:<48s} {w * 1e3:10.1f} ms {o * 1e3:13.1f} ms {e * 1e3:11.0f} ms {w / o:12.1%} {w / e:10.1%} "
              f"{worst:12.1%}")
    family = make_family("random-static", obstacles=16)
    worst = 0.0
    for seed in range(10):
        scenario = family.draw(np.random.default_rng(seed))
        truth = np.array([o.truth for o in scenario.obstacles])
        a, b = (world_descriptors(scenario.start, scenario.goal, truth, 5.0, 1.0, resolution=h)["shortest_safe_path_m"]
                for h in (0.5, 0.25))
        worst = max(worst, abs(a - b) / b)
    print(f"shortest safe path, 0.5 m lattice against 0.25 m, ten worlds of 16 obstacles: at most {worst:.2%} apart")


if __name__ == "__main__":
    main()
