"""The world as the statistical unit: intervals over worlds, exact risk of deterministic
cells, graded safety metrics, path metrics over reached runs, and rows that record what ran."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.spatial import cKDTree

from papf.experiments.analysis import paired_difference, summarize, world_bootstrap
from papf.experiments.runner import load_results, run_grid
from papf.experiments.spec import SpecError, parse_spec
from papf.pipeline import get_scenario, run_episode
from papf.pipeline.path_risk import obstacle_path_probability, path_probability
from papf.planning.registry import make_planner
from papf.tracking import make_tracker

Z = 1.959964  # the normal 97.5 % quantile


def _world_table(world_values: np.ndarray, runs_per_world: int, **columns) -> pd.DataFrame:
    """A runs table in which every run of a world is identical (as when one world is run
    at several noise levels that change nothing)."""
    worlds = np.repeat(np.arange(len(world_values)), runs_per_world)
    values = np.repeat(world_values, runs_per_world)
    return pd.DataFrame({"run_id": [f"r{i}" for i in range(len(values))], "status": "ok",
                         "world_id": [f"w{w}" for w in worlds], "scenario": "s",
                         "replicate": worlds, **{k: np.repeat(v, runs_per_world) for k, v in columns.items()},
                         "max_p_any": values})


def test_a_mean_interval_is_as_wide_as_the_worlds_say_not_the_runs():
    rng = np.random.default_rng(3)
    worlds, per_world = 400, 5
    values = rng.normal(0.5, 0.1, worlds)
    table = summarize(_world_table(values, per_world, outcome=np.where(values > 0.5, "reached", "stuck")), by=["scenario"])
    row = table.iloc[0]
    assert row["runs"] == worlds * per_world and row["worlds"] == worlds
    # closed form of the percentile bootstrap of a mean: ± z σ/√W (σ with ddof = 0)
    half = Z * values.std() / math.sqrt(worlds)
    width = row["peak_p_hi"] - row["peak_p_lo"]
    assert width == pytest.approx(2 * half, rel=0.1)
    assert width > 1.8 * (2 * half / math.sqrt(per_world))  # the run count would make it √5 narrower
    # a rate: ± z √(p(1 − p)/W)
    p = float(np.mean(values > 0.5))
    assert row["reached_rate"] == pytest.approx(p)
    width = row["reached_rate_hi"] - row["reached_rate_lo"]
    assert width == pytest.approx(2 * Z * math.sqrt(p * (1 - p) / worlds), rel=0.12)


def test_a_rate_that_never_happens_has_the_exact_interval_over_worlds():
    table = summarize(_world_table(np.full(40, 0.1), 3, outcome=np.full(40, "reached")), by=["scenario"])
    row = table.iloc[0]
    assert row["collided_rate"] == 0 and row["collided_rate_lo"] == 0
    assert row["collided_rate_hi"] == pytest.approx(1 - 0.025 ** (1 / 40), rel=1e-6)  # n = 40 worlds, not 120 runs


def test_paired_differences_resample_worlds_and_pool_only_when_asked():
    rng = np.random.default_rng(8)
    worlds, levels = 300, 3
    world_diff = rng.normal(-0.2, 0.3, worlds)
    rows = []
    for w in range(worlds):
        for level in range(levels):  # a noise level that changes nothing: the same pair thrice
            for planner, value in (("a", 1.0 + world_diff[w]), ("b", 1.0)):
                rows.append({"run_id": f"{w}-{level}-{planner}", "status": "ok", "world_id": f"w{w}",
                             "scenario": "s", "replicate": w, "planner.name": planner,
                             "sensor.sigma_range": 0.25 * (level + 1), "max_p_any": value})
    runs = pd.DataFrame(rows)
    per_cell = paired_difference(runs, "a", "b")
    assert len(per_cell) == levels and (per_cell["pairs"] == worlds).all() and (per_cell["cells"] == 1).all()
    assert "sensor.sigma_range" in per_cell.columns  # what tells the cells apart
    pooled = paired_difference(runs, "a", "b", pool=True).iloc[0]
    assert pooled["cells"] == levels and pooled["pairs"] == levels * worlds and pooled["worlds"] == worlds
    half = Z * world_diff.std() / math.sqrt(worlds)
    assert pooled["hi"] - pooled["lo"] == pytest.approx(2 * half, rel=0.1)  # not 2 half / √3
    assert pooled["mean_difference"] == pytest.approx(world_diff.mean())


def test_the_world_bootstrap_is_seeded_and_handles_empty_worlds():
    sums = np.array([[1.0, 0.0], [2.0, 5.0], [0.0, 1.0]])
    counts = np.array([[1.0, 0.0], [2.0, 1.0], [1.0, 1.0]])  # world 0 has no value of metric 1
    a = world_bootstrap(sums, counts, rng=np.random.default_rng(1))
    b = world_bootstrap(sums, counts, rng=np.random.default_rng(1))
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert a[0] == pytest.approx([3.0 / 4.0, 3.0])


def test_summary_of_a_grid_counts_worlds_and_averages_paths_over_reached_runs(tmp_path):
    spec = parse_spec({"replicates": 3, "seed": 4, "base": {"scenario": "paper-case2", "run": {"max_steps": 900},
                                                           "tracker": {"name": "ekf"}},
                       "axes": {"planner.name": ["papf"], "sensor.sigma_range": [0.25, 1.0]}})
    run_grid(spec, tmp_path, progress=False)
    runs, _ = load_results(tmp_path)
    assert runs["world_id"].nunique() == 3 and len(runs) == 6
    row = summarize(runs).iloc[0]
    assert row["runs"] == 6 and row["worlds"] == 3
    reached = runs[runs["outcome"] == "reached"]
    assert row["reached_runs"] == len(reached)
    if len(reached):
        assert row["path_length_m"] == pytest.approx(reached["path_length_m"].mean())
    straight = math.hypot(30.0, 30.0)
    expected_spl = np.where(runs["outcome"] == "reached", straight / np.maximum(runs["path_length_m"], straight), 0.0)
    assert row["spl"] == pytest.approx(expected_spl.mean())
    assert row["clearance_q05_m"] <= row["clearance_q50_m"]
    assert math.isnan(row["danger_zone_rate_exact"])  # tracked: not deterministic


def test_graded_safety_metrics_follow_the_steps():
    scenario = get_scenario("paper-case2")
    episode = run_episode(scenario, make_planner("apf"), seed=5, tracker=make_tracker("ekf"))
    s, steps = episode.summary, episode.steps
    gap = np.min(np.stack([np.hypot(steps["x"] - steps[f"truth_x_{i}"], steps["y"] - steps[f"truth_y_{i}"])
                           for i in (1, 2, 3)]), axis=0)
    assert s["violation_depth_m"] == pytest.approx(max(0.0, 5.0 - gap.min()))
    assert s["time_in_danger_s"] == pytest.approx(0.1 * np.count_nonzero(gap <= 5.0))
    assert s["collision_clearance_m"] == pytest.approx(gap.min() - 1.0)
    assert s["violation_depth_m"] > 0 and s["time_in_danger_s"] > 0  # the sampled APF goes inside R_s here
    assert not s["deterministic_path"] and math.isnan(s["prior_danger_p"])


def test_the_prior_risk_of_a_path_matches_monte_carlo():
    scenario = get_scenario("paper-case2")
    episode = run_episode(scenario, make_planner("papf"), seed=0)
    assert episode.summary["deterministic_path"]
    path = episode.steps[["x", "y"]].to_numpy()
    tree = cKDTree(path)
    rng = np.random.default_rng(12)
    for obstacle in scenario.obstacles:
        draws = rng.multivariate_normal(obstacle.mean, obstacle.cov, size=1_000_000)
        distance, _ = tree.query(draws)
        for radius in (5.0, 1.0):
            exact = obstacle_path_probability(path, obstacle.mean, obstacle.cov, radius)
            mc = float(np.mean(distance <= radius))
            se = math.sqrt(max(mc * (1 - mc), 1e-6) / len(draws))
            assert abs(exact - mc) <= max(4 * se, 1e-4), (radius, exact, mc)
            fine = obstacle_path_probability(path, obstacle.mean, obstacle.cov, radius, nodes=20001)
            assert abs(exact - fine) < 1e-5  # the quadrature is far inside the 1e-3 asked
    union = path_probability(path, scenario.obstacles, 5.0)
    assert union == pytest.approx(episode.summary["prior_danger_p"])
    assert union == pytest.approx(0.363, abs=0.001)  # case 2's PAPF path: the README's exact rate
    with pytest.raises(ValueError, match="static obstacles only"):
        path_probability(path, get_scenario("crossing").obstacles, 5.0)


def test_the_line_scan_that_skips_blocks_of_the_path_gives_the_plain_union():
    # paths that leave a line's band and come back (zig-zags, loops, a straight run),
    # longer and shorter than a block, against every chord sorted and merged; the fast
    # zig-zag leaves more chains on a line than are sorted in place (_SORT_IN_PLACE)
    from papf.pipeline.path_risk import _line_masses
    from references import union_line_masses

    rng = np.random.default_rng(21)
    t = np.linspace(0, 1, 700)
    paths = [np.c_[30 * t, 8 * np.sin(12 * t)], np.c_[30 * t, 8 * np.sin(90 * t)], np.c_[6 * np.cos(9 * t), 6 * np.sin(9 * t) + 2 * t],
             np.cumsum(rng.normal(0, 0.3, (300, 2)), 0), np.c_[30 * t[:40], 30 * t[:40]], np.array([[1.0, 2.0]])]
    for path in paths:
        for radius in (0.5, 2.0, 5.0):
            ys = np.linspace(path[:, 1].min() - radius, path[:, 1].max() + radius, 301)
            cx = 1.0 + 0.3 * ys
            got = _line_masses(np.ascontiguousarray(path[:, 0]), np.ascontiguousarray(path[:, 1]), radius, ys, cx, 2.0)
            want = union_line_masses(path[:, 0], path[:, 1], radius, ys, cx, 2.0)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)


@pytest.mark.statistical
def test_the_exact_rate_of_a_deterministic_cell_matches_2000_drawn_worlds(tmp_path):
    # the first 40 m of case 2 at a sampling period of 0.5 s (80 steps), where the path
    # passes O1 and O2: short episodes, exact rates still far from 0 and 1
    spec = parse_spec({"replicates": 2000, "seed": 31, "base": {"scenario": "paper-case2", "tracker": {"name": "oracle"},
                                                              "run": {"max_steps": 80, "dt": 0.5}},
                       "axes": {"planner.name": ["papf"]}})
    run_grid(spec, tmp_path, progress=False)  # in this process: the test runner spreads the tests
    runs, _ = load_results(tmp_path)
    papf = summarize(runs, by=["planner.name"]).set_index("planner.name").loc["papf"]
    assert papf["worlds"] == 2000 and 0.1 < papf["danger_zone_rate_exact"] < 0.9
    for exact, sampled in (("danger_zone_rate_exact", "danger_zone_rate"), ("collided_rate_exact", "collided_rate")):
        p = papf[exact]
        se = math.sqrt(p * (1 - p) / 2000)
        assert abs(papf[sampled] - p) <= 3.5 * se + 1e-3, (exact, p, papf[sampled])


def test_rows_record_the_parameters_that_ran(tmp_path):
    spec = parse_spec({"replicates": 1, "seed": 2, "base": {"scenario": "paper-case1", "run": {"max_steps": 30},
                                                           "planner": {"eta_p": 40.0}, "sensor": {"sigma_range": 0.3}},
                       "axes": {"planner.name": ["papf", "apf"]},
                       "subgrid": [{"axes": {"tracker.name": ["oracle"]}}, {"axes": {"tracker.name": ["ekf"]}}]})
    run_grid(spec, tmp_path, progress=False)
    runs, _ = load_results(tmp_path)
    papf, apf = runs[runs["planner.name"] == "papf"], runs[runs["planner.name"] == "apf"]
    assert (papf["planner.eta_p"] == 40.0).all() and apf["planner.eta_p"].isna().all()  # apf takes no eta_p
    assert (papf["planner.epsilon"] == 0.2).all() and (apf["planner.eta"] == 600.0).all()  # defaults, recorded
    assert papf["planner.eta"].isna().all()
    oracle, ekf = runs[runs["tracker.name"] == "oracle"], runs[runs["tracker.name"] == "ekf"]
    assert oracle["sensor.sigma_range"].isna().all() and (ekf["sensor.sigma_range"] == 0.3).all()
    assert (ekf["sensor.max_range"] == 30.0).all() and (ekf["tracker.confirm"] == "[4, 6]").all()
    assert (ekf["tracker.divergence"] == "off").all() and ekf["tracker.clutter_test"].astype(bool).all()
    assert (ekf["tracker.model"] == "auto").all() and (runs["run.max_steps"] == 30).all()
    assert (runs["run.dt"] == 0.1).all()
    # only the PAPF with the oracle drives a path that cannot depend on the world (the
    # sampled APF draws random numbers, the EKF sees measurements): exact rates for it alone
    deterministic = runs.set_index(["planner.name", "tracker.name"])["deterministic_path"].astype(bool)
    assert deterministic.to_dict() == {("papf", "oracle"): True, ("apf", "oracle"): False,
                                       ("papf", "ekf"): False, ("apf", "ekf"): False}
    exact = summarize(runs).set_index(["planner.name", "tracker.name"])["danger_zone_rate_exact"]
    assert exact.notna().to_dict() == deterministic.to_dict()


@pytest.mark.parametrize("raw, message", [
    ({"axes": {"planner.name": ["papf", "apf"], "planner.eta_p": [10.0, 20.0]}},
     "planner.name = 'apf' and planner.eta_p = 10.0 / 20.0 run the same configuration"),
    ({"axes": {"tracker.name": ["oracle", "ekf"], "sensor.sigma_range": [0.25, 0.5]}},
     "tracker.name = 'oracle' and sensor.sigma_range = 0.25 / 0.5 run the same configuration"),
    ({"axes": {"planner.eta_p": [20, 20.0]}}, "has two equal values"),
    ({"subgrid": [{"axes": {"tracker.name": ["oracle"]}},
                  {"axes": {"tracker.name": ["oracle", "ekf"], "sensor.sigma_range": [1.0]}}]},
     "cells 0 and 1 run the same configuration (sensor.sigma_range = None / 1.0)"),
    ({"subgrid": [{}, {"axes": {"planner.eta_p": [20.0]}}]}, "their values are equal (or the default)"),
])
def test_cells_that_run_the_same_configuration_are_refused(raw, message):
    with pytest.raises(SpecError, match=__import__("re").escape(message)):
        parse_spec(raw)
