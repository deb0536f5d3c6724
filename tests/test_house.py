"""The structure a newcomer relies on: the package layers, the declared contracts and
columns, the registries, the track-management parts, and tables unchanged by refactoring."""

from __future__ import annotations

import ast
import inspect
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from papf.core import contracts
from papf.core.planner import Command, Planner
from papf.core.registry import Registry
from papf.experiments.cli import main
from papf.pipeline import episode as episode_module
from papf.pipeline import schema
from papf.pipeline.episode import run_episode
from papf.pipeline.scenarios import get_scenario
from papf.planning.planners import ProbabilisticAPF
from papf.tracking import make_tracker

ROOT = Path(__file__).resolve().parents[1]
# a package may import only packages of a lower layer (planning and tracking share one)
LAYERS = {"core": 0, "planning": 1, "tracking": 1, "pipeline": 2, "experiments": 3}


def _imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


def test_no_package_imports_one_beside_or_above_it_nor_an_old_top_level_name():
    wrong = []
    for package, layer in LAYERS.items():
        for path in sorted((ROOT / package).glob("*.py")):
            for name in _imports(path):
                head = name.split(".")
                if head[0] in LAYERS:
                    wrong.append(f"{path.relative_to(ROOT)} imports {name} (use papf.{name})")
                elif head[0] == "papf" and len(head) > 1 and head[1] != package:
                    other = LAYERS[head[1]]
                    if other >= layer:
                        wrong.append(f"{path.relative_to(ROOT)} imports {name}: layer {other} from layer {layer}")
    assert not wrong, "\n".join(wrong)


def test_the_layer_check_would_catch_an_upward_import(tmp_path):
    module = tmp_path / "bad.py"
    module.write_text("from papf.pipeline.episode import run_episode\nimport papf.planning.rays\n")
    assert list(_imports(module)) == ["papf.pipeline.episode", "papf.planning.rays"]


def test_the_base_layer_loads_neither_numba_nor_a_planner_and_the_tracker_no_planner():
    code = ("import sys, papf.core.validation, papf.core.registry, papf.core.angles, papf.core.planner, "
            "papf.core.tracker, papf.core.vehicle, papf.core.sensor; "
            "core = [m for m in sys.modules if m == 'numba' or m.startswith('papf.planning')]; "
            "import papf.tracking, papf.tracking.measurements; "
            "tracking = [m for m in sys.modules if m.startswith('papf.planning')]; print(core, tracking)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[] []"


def test_the_loop_reads_declared_capabilities_not_probed_attributes():
    source = inspect.getsource(episode_module)
    assert "getattr(" not in source and "hasattr(" not in source
    assert contracts.capabilities(Planner) == {"uses_velocity": False, "safety_radius": None, "keeps_state": False}


class _Bare:  # a planner as the README writes one: no capabilities set
    name = "bare"

    def command(self, position, heading, goal, means, covs, rng):
        d = goal - position
        return Command(float(np.arctan2(d[1], d[0])), d)


class _WantsVelocity(_Bare):
    name = "wants-velocity"
    uses_velocity = True

    def command(self, position, heading, goal, means, covs, rng, **given):
        self.given = sorted(given)
        return super().command(position, heading, goal, means, covs, rng)


def test_a_planner_gets_the_defaults_of_what_it_does_not_declare_and_the_keywords_it_declares():
    bare = run_episode(get_scenario("crossing"), _Bare(), seed=0, max_steps=5)
    assert bare.summary["planner"] == "bare" and bare.summary["steps"] == 5
    wants = _WantsVelocity()
    run_episode(get_scenario("crossing"), wants, seed=0, max_steps=5)
    assert wants.given == ["cross_covs", "own_speed", "velocities", "velocity_covs"]


def test_the_tables_have_the_declared_columns_in_the_declared_order():
    for tracker in (None, make_tracker("ekf")):
        episode = run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=3, tracker=tracker, max_steps=40)
        assert list(episode.steps.columns) == schema.step_names(3)
        assert list(episode.summary) == schema.run_names()
        kinds = {"float": (float,), "int": (int, np.integer), "bool": (bool, np.bool_), "str": (str,)}
        for column in schema.RUN_COLUMNS:
            value = episode.summary[column.name]
            assert value is None or isinstance(value, kinds[column.dtype]), (column.name, value)
            assert not (column.dtype == "int" and isinstance(value, bool)), column.name
        for column in schema.STEP_COLUMNS:
            name = column.name.format(i=1)
            assert episode.steps[name].dtype.kind == {"float": "f", "int": "i"}[column.dtype], name
    oracle = run_episode(get_scenario("paper-case1"), ProbabilisticAPF(), seed=0, max_steps=5).summary
    # the oracle reports only its model; the counts take their declared absent values
    assert oracle["tracker_model"] == "prior" and oracle["dropped_measurements"] == 0
    assert np.isnan(oracle["nis_mean"])


def test_the_readme_tables_of_columns_are_printed_from_the_declaration():
    readme = (ROOT / "README.md").read_text()
    start = readme.index("<!-- columns: python -m papf.pipeline.schema -->\n")
    end = readme.index("<!-- end of columns -->")
    block = readme[start:end].split("\n", 1)[1]
    assert block == schema.readme_tables()
    for column in schema.RUN_COLUMNS + schema.STEP_COLUMNS:
        assert f"`{column.name.replace('{i}', 'i')}`" in block


def test_the_summary_reads_its_statistics_from_the_declaration():
    from papf.experiments import analysis

    declared = {s.name for s in schema.SUMMARY}
    used = {f"{n}_rate" for n, _ in analysis.RATES} | {n for _, n in analysis.MEANS + analysis.REACHED_MEANS}
    assert used == declared
    assert all(s.column in schema.run_names() for s in schema.SUMMARY)


def test_every_registry_is_one_style_and_listed(capsys):
    from papf.pipeline.scenarios import SCENARIOS
    from papf.pipeline.vehicles import VEHICLES
    from papf.planning.registry import PLANNERS
    from papf.tracking.filters import FILTERS
    from papf.tracking.models import MODELS
    from papf.tracking.registry import TRACKERS

    registries = (SCENARIOS, PLANNERS, TRACKERS, VEHICLES, FILTERS, MODELS)
    assert all(isinstance(r, Registry) for r in registries)
    with pytest.raises(TypeError):
        PLANNERS["mine"] = ProbabilisticAPF  # read-only
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for registry in registries:
        assert all(name in out for name in registry)
    assert "vehicles:" in out and "unicycle" in out and "grids:" in out and "smoke" in out
    assert VEHICLES.build("unicycle", speed=2.0).speed == 2.0
    with pytest.raises(ValueError, match="unknown vehicle 'boat'; known: holonomic, unicycle"):
        VEHICLES.build("boat")


class _AlwaysDiverged:
    def diverged(self, track, nis):
        return True


def test_track_management_parts_are_swapped_by_a_parameter():
    scenario = get_scenario("paper-case2")
    counts = {}
    for label, divergence in (("nis", "nis"), ("off", "off"), ("always", _AlwaysDiverged())):
        tracker = make_tracker("ekf", divergence=divergence)
        summary = run_episode(scenario, ProbabilisticAPF(), seed=1, tracker=tracker, max_steps=60).summary
        counts[label] = summary["reset_tracks"]
        assert tracker.params()["divergence"] == divergence
    assert counts["off"] == 0 and counts["always"] > 100  # every update restarts its track
    assert make_tracker("ekf").params()["divergence"] == "off"  # the default since issue 12
    with pytest.raises(ValueError, match="divergence must be"):
        make_tracker("ekf", divergence="sometimes")
    class FirstHit:  # confirm a tentative track at its first hit; never delete a confirmed one
        def keep(self, track):
            track.confirmed = track.confirmed or any(track.history)
            return True

    eager = make_tracker("ekf", start="measurement", confirm=FirstHit(), delete_after=FirstHit())
    strict = make_tracker("ekf", start="measurement")
    for tracker in (eager, strict):
        run_episode(scenario, ProbabilisticAPF(), seed=1, tracker=tracker, max_steps=3)
    assert eager.estimates().confirmed.sum() > strict.estimates().confirmed.sum()
    measuring = make_tracker("ekf", start="measurement")
    measuring.reset(scenario, np.random.default_rng(0))
    assert len(measuring.estimates()) == 0 and type(measuring.initiator).__name__ == "MeasurementInitiator"


# --- the shipped grids' tables are what they were when recorded ---------------------------

RECORDED = ROOT / "tests" / "data" / "shipped_rows.json"
# runs-table columns declared after the recording (the Kalman rows re-recorded for issue 12's
# track management defaults; the oracle rows are those of 2d711a3): the world descriptors
ADDED_SINCE_RECORDING: tuple[str, ...] = ("shortest_safe_path_m", "shortest_path_m", "detour_ratio", "narrowest_gap_rs",
                                          "obstacle_density", "feasible", "spl_safe")


from papf.experiments.replay import canonical  # noqa: E402  (the one text form of a table value)


def recorded_rows() -> dict:
    return json.loads(RECORDED.read_text())


def test_runs_of_every_shipped_grid_reproduce_their_recorded_rows():
    from papf.experiments.runner import RunTask, run_one
    from papf.experiments.spec import load_spec

    recorded = recorded_rows()
    assert len(recorded["rows"]) >= 10
    for entry in recorded["rows"]:
        spec = load_spec(entry["grid"])
        cell = next(c for c in spec.cells if c.cell_id == entry["cell_id"])
        row, _ = run_one(RunTask(entry["run_id"], cell, entry["replicate"]), spec.seed, False, spec.spec_hash)
        # (not compared: the run's time, and where the grid puts its cell: the spec's hash and
        # the cell's index move when a grid gains a planner, the run does not)
        got = {k: canonical(v) for k, v in row.items() if k not in ("wall_time_s", "spec_hash", "cell_index")}
        want = {k: v for k, v in entry["values"].items() if (k in got or v != "nan") and k != "cell_index"}
        # columns added since the recording are new metrics, never changed ones
        assert set(got) - set(want) <= set(ADDED_SINCE_RECORDING), f"{entry['grid']} {entry['run_id']}"
        assert {k: got.get(k) for k in want} == want, f"{entry['grid']} {entry['run_id']}"


if __name__ == "__main__":  # python tests/test_house.py BEFORE_DIR: record rows from tables saved before a change
    before = Path(sys.argv[1])
    rows = []
    for path in sorted(before.glob("*.runs.parquet")):
        grid = path.name.split(".")[0]
        table = pd.read_parquet(path)
        # the first replicate of a few cells of each grid: the cheapest runs, several stages
        picked = table[table["replicate"] == 0].sort_values("wall_time_s").head(3)
        for _, r in picked.iterrows():
            values = {k: canonical(v) for k, v in r.items() if k not in ("wall_time_s", "spec_hash")}
            rows.append({"grid": grid, "run_id": r["run_id"], "cell_id": r["cell_id"], "replicate": int(r["replicate"]),
                         "values": values})
    RECORDED.parent.mkdir(exist_ok=True)
    RECORDED.write_text(json.dumps({"recorded_from": "tables written by commit 2d711a3, before the papf namespace",
                                    "rows": rows}, indent=1, ensure_ascii=False) + "\n")
    print(f"recorded {len(rows)} rows in {RECORDED}")
