"""The velocity-aware PAPF against the paper's PAPF on the moving scenarios (issue 5, item 2):
a small version of the shipped grid ``experiments/grids/moving.toml``."""

from __future__ import annotations

import tomllib
from concurrent.futures import ProcessPoolExecutor

import pytest

from experiments.analysis import paired_difference, summarize
from experiments.runner import load_results, run_grid
from experiments.spec import DEFAULT_GRID, parse_spec

MOVING = DEFAULT_GRID.with_name("moving.toml")


@pytest.mark.statistical
def test_velocity_aware_planner_enters_the_danger_zone_less_often(tmp_path):
    raw = tomllib.loads(MOVING.read_text())
    raw["replicates"] = 15
    raw["axes"]["tracker.name"] = ["ekf"]
    spec = parse_spec(raw)
    assert set(spec.raw["axes"]["scenario"]) == {"crossing", "head-on", "overtaking", "mixed"}
    with ProcessPoolExecutor(max_workers=2) as pool:
        run_grid(spec, tmp_path, executor=pool, progress=False)
    runs, _ = load_results(tmp_path)
    assert (runs["status"] == "ok").all()
    table = summarize(runs, by=["planner.name"]).set_index("planner.name")
    static, moving = table.loc["papf"], table.loc["papf-velocity"]
    assert static["runs"] == moving["runs"] == 60
    # the exact binomial 95 % intervals of the danger-zone rate do not overlap ...
    assert moving["danger_zone_rate_hi"] < static["danger_zone_rate_lo"], table.T
    # ... on every scenario the paired difference (same world, same noise) is below zero ...
    diff = paired_difference(runs, "papf-velocity", "papf", metric="entered_danger_zone")
    assert len(diff) == 4 and (diff["mean_difference"] < 0).all(), diff
    assert (diff["hi"] < 0).sum() >= 3, diff
    # ... at a comparable path length: within 5 % on average, and the intervals overlap
    assert abs(moving["path_length_m"] - static["path_length_m"]) <= 0.05 * static["path_length_m"]
    assert moving["path_length_m_lo"] <= static["path_length_m_hi"]
    assert static["path_length_m_lo"] <= moving["path_length_m_hi"]
