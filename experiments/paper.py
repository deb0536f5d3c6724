"""The paper's numerical experiments (cases 1 and 2), as result tables."""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from papf.pipeline.episode import run_episode
from papf.pipeline.scenarios import get_scenario
from papf.planning.planners import ClassicAPF, ProbabilisticAPF

PAPER_CASES = ("paper-case1", "paper-case2")


@dataclass(frozen=True, eq=False)
class PaperResults:
    """``runs``: one row per episode; ``steps``: the per-step tables, keyed by ``run_id``."""

    runs: pd.DataFrame
    steps: pd.DataFrame


def run_paper(apf_seeds: int = 20) -> PaperResults:
    """PAPF and its exact-gradient variant (deterministic: one run each) and the classic APF
    over ``apf_seeds`` seeds (its obstacle samples are random), in both paper cases."""
    if int(apf_seeds) != apf_seeds or apf_seeds < 1:
        raise ValueError(f"apf_seeds must be a positive integer, got {apf_seeds!r}")
    runs, steps = [], []
    for case in PAPER_CASES:
        scenario = get_scenario(case)
        jobs = [(ProbabilisticAPF(), 0), (ProbabilisticAPF(exact=True), 0)]
        jobs += [(ClassicAPF(), seed) for seed in range(int(apf_seeds))]
        for planner, seed in jobs:
            episode = run_episode(scenario, planner, seed=seed)
            run_id = f"{case}/{planner.name}/{seed}"
            runs.append({"run_id": run_id, **episode.summary})
            steps.append(episode.steps.assign(run_id=run_id))
    steps_table = pd.concat(steps, ignore_index=True)
    steps_table.insert(0, "run_id", steps_table.pop("run_id"))
    return PaperResults(pd.DataFrame(runs), steps_table)


def compare(runs: pd.DataFrame) -> pd.DataFrame:
    """Per case and planner: runs, goal reached, and the peak probability of collision
    (median and range over seeds)."""
    grouped = runs.groupby(["scenario", "planner"], sort=True)
    return pd.DataFrame({
        "runs": grouped.size(),
        "reached": grouped["outcome"].apply(lambda o: float((o == "reached").mean())),
        "max_p_any_median": grouped["max_p_any"].median(),
        "max_p_any_min": grouped["max_p_any"].min(),
        "max_p_any_max": grouped["max_p_any"].max(),
        "path_length_m": grouped["path_length_m"].median(),
        "heading_variation_rad": grouped["heading_variation_rad"].median(),
    }).reset_index()
