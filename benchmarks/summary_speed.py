"""Benchmark of ``papf grid summary`` on a large runs table: the grouped summary with
world-level bootstrap intervals (2,000 resamples) and a paired comparison, on one core.

The table is synthetic but shaped like a grid: 2 scenarios × 5 planners × 10 tracker
and noise cells × 1,000 replicates = 10⁵ runs in 2,000 worlds, grouped as the summary
groups by default (scenario, planner, tracker: 30 groups of 1,000 worlds). Beside it,
the same summary with one world per run (``world_id`` = ``run_id``, 10⁵ worlds in total),
the case where a resample is widest, and the same groups summarised by the run-level
bootstrap of ``scipy.stats.bootstrap`` (the peer: what a user would otherwise write).

Run: ``.venv/bin/python benchmarks/summary_speed.py`` (about a minute). BLAS is held to
one thread, so the figures are one core's.
"""

from __future__ import annotations

import os

for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(name, "1")

import time  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy import stats  # noqa: E402

from papf.experiments.analysis import paired_difference, summarize  # noqa: E402

OUTCOMES = np.array(["reached", "collided", "stuck", "oscillating", "timeout"])


def synthetic_runs(rng: np.random.Generator, replicates: int = 1000) -> pd.DataFrame:
    rows = []
    for scenario in ("case-a", "case-b"):
        for planner in ("p1", "p2", "p3", "p4", "p5"):
            for cell in range(10):
                tracker = ("oracle", "ekf", "ukf")[min(cell, 1 + (cell > 5))]
                n = replicates
                world = rng.normal(size=n)  # what the world does to every run of it
                clearance = 5.0 + world + 0.3 * rng.normal(size=n)
                rows.append(pd.DataFrame({
                    "run_id": [f"{scenario}-{planner}-{cell}-{r}" for r in range(n)], "status": "ok",
                    "world_id": [f"0:{scenario}:{r}" for r in range(n)], "replicate": np.arange(n),
                    "cell_id": f"{scenario}-{planner}-{cell}", "scenario": scenario, "planner.name": planner,
                    "tracker.name": tracker, "sensor.sigma_range": 0.1 * (1 + cell),
                    "outcome": OUTCOMES[rng.choice(5, n, p=[0.7, 0.02, 0.2, 0.03, 0.05])],
                    "entered_danger_zone": clearance <= 5.0, "max_p_any": rng.uniform(size=n),
                    "mean_p_any": rng.uniform(size=n) / 4, "min_clearance_m": clearance,
                    "violation_depth_m": np.maximum(0, 5.0 - clearance), "time_in_danger_s": rng.exponential(2, n),
                    "spl": rng.uniform(0.6, 1.0, n), "path_length_m": 45 + rng.exponential(3, n),
                    "time_to_goal_s": 45 + rng.exponential(3, n), "deterministic_path": False,
                    "prior_danger_p": np.nan, "prior_collision_p": np.nan}))
    return pd.concat(rows, ignore_index=True)


def timed(fn, repeat=3):
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def run_level_peer(runs: pd.DataFrame, columns=("max_p_any", "min_clearance_m", "violation_depth_m")) -> int:
    """The same groups with scipy.stats.bootstrap over runs (each metric on its own)."""
    count = 0
    for _, group in runs.groupby(["scenario", "planner.name", "tracker.name"], sort=False):
        for column in columns:
            stats.bootstrap((group[column].to_numpy(float),), np.mean, n_resamples=2000, method="percentile",
                            rng=np.random.default_rng(0))
            count += 1
    return count


def main():
    runs = synthetic_runs(np.random.default_rng(1))
    print(f"runs table: {len(runs):,} runs, {runs['world_id'].nunique():,} worlds, "
          f"{runs.groupby(['scenario', 'planner.name', 'tracker.name']).ngroups} groups")
    seconds, table = timed(lambda: summarize(runs))
    metrics = sum(1 for c in table.columns if c.endswith("_lo"))
    print(f"  summary, world bootstrap ({metrics} metrics with intervals)  {seconds:6.2f} s   (target <= 15 s)")
    single = runs.assign(world_id=runs["run_id"])
    seconds_single, _ = timed(lambda: summarize(single), repeat=1)
    print(f"  summary, one world per run (10^5 worlds)          {seconds_single:6.2f} s")
    seconds_pair, diff = timed(lambda: paired_difference(runs, "p1", "p2", metric="min_clearance_m"), repeat=1)
    print(f"  paired comparison p1 - p2 ({len(diff)} cells)             {seconds_pair:6.2f} s")
    seconds_pool, _ = timed(lambda: paired_difference(runs, "p1", "p2", metric="min_clearance_m", pool=True), repeat=1)
    print(f"  paired comparison, pooled per scenario               {seconds_pool:6.2f} s")
    seconds_peer, count = timed(lambda: run_level_peer(runs), repeat=1)
    per_metric_ours = seconds / (metrics * len(table))
    per_metric_peer = seconds_peer / count
    print(f"  peer: scipy.stats.bootstrap over runs, {count} (group, metric) intervals  {seconds_peer:6.2f} s")
    print(f"  per (group, metric) interval: ours {1e3 * per_metric_ours:.2f} ms, scipy run-level "
          f"{1e3 * per_metric_peer:.2f} ms ({per_metric_peer / per_metric_ours:.1f}x)")


if __name__ == "__main__":
    main()
