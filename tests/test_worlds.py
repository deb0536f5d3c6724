"""Procedural worlds: scenario families drawn from the run's world stream, and the world
descriptors every runs row records."""

from __future__ import annotations

import math

import numpy as np
import pytest

from papf.experiments.runner import SerialExecutor, load_results, run_grid
from papf.experiments.spec import SpecError, parse_spec
from papf.pipeline.descriptors import world_descriptors
from papf.pipeline.families import FAMILIES, make_family


def _truths(scenario):
    return np.array([o.truth for o in scenario.obstacles], float).reshape(-1, 2)


@pytest.mark.parametrize("name", list(FAMILIES))
def test_a_family_draws_the_same_world_from_the_same_stream_and_another_from_another(name):
    family = make_family(name)
    a = family.draw(np.random.default_rng(3))
    b = family.draw(np.random.default_rng(3))
    c = family.draw(np.random.default_rng(4))
    assert a == b and a != c
    assert a.name == name and all(o.truth is not None for o in a.obstacles)


@pytest.mark.parametrize("name, params", [("random-static", {"obstacles": 25, "min_separation": 2.0}),
                                          ("gap", {"width": 0.4, "obstacles": 4, "clutter": 4}),
                                          ("random-moving", {"static": 8, "movers": 4})])
def test_no_world_puts_the_start_or_the_goal_inside_an_obstacles_collision_radius(name, params):
    family = make_family(name, **params)
    for seed in range(200):
        scenario = family.draw(np.random.default_rng(seed))
        truth = _truths(scenario)
        for end in (scenario.start, scenario.goal):
            assert np.min(np.hypot(*(truth - end).T)) > scenario.collision_radius


def test_random_static_keeps_its_obstacles_apart_inside_its_area():
    family = make_family("random-static", obstacles=12, area=[20.0, 10.0], min_separation=2.5)
    scenario = family.draw(np.random.default_rng(0))
    means = scenario.means
    assert len(means) == 12
    assert np.all(np.abs(means[:, 0] - 20.0) <= 10.0) and np.all(np.abs(means[:, 1]) <= 5.0)
    d = np.hypot(*(means[:, None, :] - means[None, :, :]).transpose(2, 0, 1))
    assert np.min(d[np.triu_indices(12, 1)]) >= 2.5
    sds = np.sqrt(np.linalg.eigvalsh(scenario.covs))
    assert np.all(sds[:, 1] >= 0.3 - 1e-9) and np.all(sds[:, 1] <= 1.5 + 1e-9)  # the major axis in `sigma`


def test_the_gap_is_its_width_in_units_of_two_danger_radii():
    scenario = make_family("gap", width=0.6, offset=0.0).draw(np.random.default_rng(0))
    (x1, y1), (x2, y2) = scenario.means[:2]
    assert x1 == x2 == 20.0 and abs(abs(y2 - y1) - 0.6 * 2 * 5.0) < 1e-9 and y1 < 0 < y2


@pytest.mark.parametrize("name, params, message", [
    ("random-static", {"obstacles": 0}, "scenario.obstacles"),
    ("random-static", {"obstacles": 200, "area": [10.0, 10.0], "min_separation": 3.0}, "cannot hold 200 obstacles"),
    ("random-static", {"sigma": [1.0, 0.5]}, "scenario.sigma"),
    ("random-static", {"anisotropy": 0.5}, "scenario.anisotropy"),
    ("gap", {"width": 0.0}, "scenario.width"),
    ("gap", {"width": -1.0}, "scenario.width"),
    ("gap", {"obstacles": 1}, "scenario.obstacles"),
    ("random-moving", {"movers": 0}, "scenario.movers"),
    ("random-moving", {"angle": [0.5, 4.0]}, "scenario.angle"),
])
def test_bad_family_parameters_are_a_value_error_naming_them(name, params, message):
    with pytest.raises(ValueError, match=message):
        make_family(name, **params)


def test_an_unknown_family_parameter_is_named():
    with pytest.raises(ValueError, match="bumps"):
        make_family("gap", bumps=3)


SPEC = {"replicates": 2, "seed": 5,
        "base": {"scenario": {"family": "random-static", "obstacles": 4}, "planner": {"name": "papf"},
                 "tracker": {"name": "oracle"}, "run": {"max_steps": 40}},
        "axes": {"scenario.obstacles": [3, 6], "planner.name": ["papf", "apf"]}}


def test_a_spec_names_a_family_and_varies_its_parameters_as_axes(tmp_path):
    spec = parse_spec(SPEC)
    run_grid(spec, tmp_path, executor=SerialExecutor(), progress=False)
    runs, _ = load_results(tmp_path)
    assert (runs["status"] == "ok").all() and len(runs) == 8
    assert set(runs["scenario.obstacles"]) == {3, 6} and (runs["scenario"] == "random-static").all()
    # every planner of a replicate sees the same world; another obstacle count is another world
    worlds = runs.groupby(["scenario.obstacles", "replicate"])
    assert (worlds["world_id"].nunique() == 1).all() and runs["world_id"].nunique() == 4
    assert (worlds["shortest_safe_path_m"].nunique() == 1).all()
    assert runs.groupby("world_id")["shortest_safe_path_m"].first().nunique() == 4


@pytest.mark.parametrize("change, message", [
    ({"base": {"scenario": {"family": "mountains"}}}, "mountains"),
    ({"axes": {"scenario.obstacles": [3, 0]}}, "scenario.obstacles"),
    ({"axes": {"scenario.width": [1.0]}}, "width"),
    ({"base": {"scenario": {"obstacles": 3}}}, "family"),
])
def test_a_spec_with_a_bad_family_is_refused_before_any_run(change, message):
    raw = {**SPEC, **{k: v for k, v in change.items() if k != "base"}}
    if "base" in change:
        raw["base"] = {**SPEC["base"], **change["base"]}
    with pytest.raises(SpecError, match=message):
        parse_spec(raw)


def test_a_named_scenario_takes_no_family_parameters():
    raw = {**SPEC, "base": {**SPEC["base"], "scenario": "paper-case2"}, "axes": {"scenario.obstacles": [3]}}
    with pytest.raises(SpecError, match="named scenario"):
        parse_spec(raw)


# --- descriptors ---------------------------------------------------------------------------

def test_an_empty_world_is_the_straight_line():
    d = world_descriptors((0.0, 0.0), (40.0, 0.0), np.zeros((0, 2)), 5.0, 1.0)
    assert d["shortest_safe_path_m"] == pytest.approx(40.0) and d["detour_ratio"] == pytest.approx(1.0)
    assert d["feasible"] and d["obstacle_density"] == 0.0 and math.isnan(d["narrowest_gap_rs"])


def test_the_safe_path_around_one_obstacle_is_the_tangent_and_arc_path():
    # one obstacle on the line: the shortest path keeping R from it is two tangents and an arc
    d, R = 20.0, 5.0
    desc = world_descriptors((0.0, 0.0), (2 * d, 0.0), np.array([[d, 0.0]]), R, 1.0)
    tangent = math.sqrt(d * d - R * R)
    arc = R * (math.pi - 2 * math.acos(R / d))
    exact = 2 * tangent + arc
    assert desc["shortest_safe_path_m"] == pytest.approx(exact, rel=0.01)
    assert desc["shortest_safe_path_m"] >= exact - 0.5  # a lattice path cannot cut far inside
    assert desc["shortest_path_m"] < desc["shortest_safe_path_m"]


def test_a_world_with_no_safe_path_is_labelled_not_dropped():
    # a ring of obstacles around the goal, closer than 2 R_s apart: no way in with clearance R_s
    angles = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = np.column_stack([40.0 + 9.0 * np.cos(angles), 9.0 * np.sin(angles)])
    d = world_descriptors((0.0, 0.0), (40.0, 0.0), ring, 5.0, 1.0)
    assert not d["feasible"] and math.isnan(d["shortest_safe_path_m"]) and math.isnan(d["detour_ratio"])
    assert np.isfinite(d["shortest_path_m"])  # the collision radius still lets a path through


def test_the_narrowest_gap_is_the_pair_the_path_passes_between():
    pair = np.array([[20.0, -6.0], [20.0, 6.0]])  # 12 m apart: 1.2 units of 2 R_s, the path between
    d = world_descriptors((0.0, 0.0), (40.0, 0.0), pair, 5.0, 1.0)
    assert d["narrowest_gap_rs"] == pytest.approx(1.2) and d["feasible"]


# --- difficulty curves ---------------------------------------------------------------------

def _difficulty_runs(worlds=40):
    """Synthetic runs: 'steady' reaches the goal everywhere, 'local' only where the detour
    ratio is below 1.2; one oracle run each per world."""
    import pandas as pd

    rng = np.random.default_rng(0)
    rows = []
    for w in range(worlds):
        detour = 1.0 + 0.4 * w / (worlds - 1)
        for planner in ("steady", "local"):
            reached = planner == "steady" or detour < 1.2
            rows.append({"status": "ok", "world_id": f"s:{w}", "tracker.name": "oracle", "planner.name": planner,
                         "outcome": "reached" if reached else "stuck", "violation_depth_m": 0.0 if reached else 1.0,
                         "spl_safe": 0.9 if reached else 0.0, "detour_ratio": detour,
                         "narrowest_gap_rs": rng.uniform(0.5, 2.0), "obstacle_density": rng.uniform(0, 0.6)})
    return pd.DataFrame(rows)


def test_the_difficulty_table_bins_worlds_by_a_descriptor_and_says_who_fails_where():
    from papf.experiments.analysis import difficulty_table

    table = difficulty_table(_difficulty_runs(), "detour_ratio", bins=4).set_index(["planner.name", "bin"])
    assert (table["worlds"] == 10).all()  # quantile bins: each world once
    assert (table.loc["steady", "success"] == 1.0).all()
    local = table.loc["local", "success"]
    assert local.iloc[0] == 1.0 and local.iloc[-1] == 0.0 and local.is_monotonic_decreasing
    assert (table["success_lo"] <= table["success"]).all() and (table["success"] <= table["success_hi"]).all()
    with pytest.raises(ValueError, match="unknown descriptor"):
        difficulty_table(_difficulty_runs(), "hardness")


def test_grid_plot_draws_the_difficulty_curves(tmp_path):
    from papf.experiments.grid_figures import difficulty_figures

    files = difficulty_figures(_difficulty_runs(), tmp_path)
    assert sorted(f.name for f in files) == ["difficulty_oracle_vs_detour_ratio.png",
                                             "difficulty_oracle_vs_narrowest_gap_rs.png",
                                             "difficulty_oracle_vs_obstacle_density.png"]
    assert all(f.stat().st_size > 0 for f in files)
    assert difficulty_figures(_difficulty_runs(worlds=10), tmp_path / "few") == []  # too few worlds for a curve


def test_grid_summary_prints_the_difficulty_table_and_refuses_an_unknown_descriptor(tmp_path):
    from test_cli import run_cli

    spec = parse_spec({**SPEC, "replicates": 3})
    run_grid(spec, tmp_path, executor=SerialExecutor(), progress=False)
    result = run_cli("grid", "summary", str(tmp_path), "--difficulty", "obstacle_density", "--bins", "2")
    assert result.returncode == 0 and "success" in result.stdout and "bins of obstacle_density" in result.stdout
    bad = run_cli("grid", "summary", str(tmp_path), "--difficulty", "hardness")
    assert bad.returncode == 2 and "unknown descriptor 'hardness'" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1 and "Traceback" not in bad.stderr


@pytest.mark.parametrize("seed", range(12))
def test_the_lattice_search_is_as_short_as_scipy_dijkstra(seed):
    """A* over the 16-connected lattice against scipy.sparse.csgraph.dijkstra on the same
    lattice: the same reachability and the same length (the path itself may differ in ties)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    from papf.planning.lattice import MOVES as _MOVES, lattice_path

    rng = np.random.default_rng(seed)
    nx, ny, h = int(rng.integers(5, 40)), int(rng.integers(5, 40)), float(rng.uniform(0.1, 1.0))
    free = rng.random((nx, ny)) > rng.uniform(0.1, 0.45)
    s, g = (0, int(rng.integers(ny))), (nx - 1, int(rng.integers(ny)))
    free[s] = free[g] = True
    rows, cols, weights = [], [], []
    for i, j in np.argwhere(free):
        for dx, dy in _MOVES:
            a, b = i + dx, j + dy
            if 0 <= a < nx and 0 <= b < ny and free[a, b]:
                rows.append(i * ny + j), cols.append(a * ny + b), weights.append(h * np.hypot(dx, dy))
    graph = coo_matrix((weights, (rows, cols)), shape=(nx * ny, nx * ny)).tocsr()
    want = dijkstra(graph, indices=s[0] * ny + s[1])[g[0] * ny + g[1]]
    path = lattice_path(free, h, s, g)
    if not np.isfinite(want):
        assert len(path) == 0
        return
    steps = np.diff(path, axis=0)
    assert tuple(path[0]) == s and tuple(path[-1]) == g and free[path[:, 0], path[:, 1]].all()
    assert all(any((d == m).all() for m in _MOVES) for d in steps)  # every step is a lattice edge
    assert h * np.hypot(steps[:, 0], steps[:, 1]).sum() == pytest.approx(want, rel=1e-12)
