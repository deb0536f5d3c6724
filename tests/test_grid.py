"""Experiment grids: spec validation, the runner on every backend, resume and faults."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pandas as pd
import pytest

from papf.experiments import runner as runner_module
from papf.experiments.analysis import mean_interval, paired_difference, rate_interval, summarize
from papf.experiments.runner import SerialExecutor, load_results, run_grid, run_seed
from papf.experiments.spec import DEFAULT_GRID, SpecError, load_spec, parse_spec

ISSUE_EXAMPLE = """
replicates = 20
seed = 2026
[base]
scenario = "paper-case2"
planner = { name = "papf", eta_p = 20.0 }
tracker = { name = "ekf" }
sensor = { sigma_range = 0.5 }
[axes]
"scenario" = ["paper-case1", "paper-case2"]
"planner.name" = ["papf", "papf-exact", "apf"]
"tracker.name" = ["oracle", "ekf", "ukf"]
"sensor.sigma_range" = [0.25, 0.5, 1.0]
"""

SMALL = {"replicates": 3, "seed": 5, "steps": True,
         "base": {"scenario": "paper-case1", "run": {"max_steps": 120}},
         "subgrid": [{"axes": {"planner.name": ["papf"], "planner.eta_p": [10.0, 20.0]}},
                     {"axes": {"planner.name": ["apf"], "planner.eta": [300.0, 600.0]}}]}


def table(path):
    runs, steps = load_results(path)
    return runs.drop(columns=["wall_time_s"]), steps


def write_spec(tmp_path, text, name="spec.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


# --- spec -------------------------------------------------------------------------------

def test_the_issue_example_expands_in_order(tmp_path):
    # as first written, its oracle cells differ only in a sensor noise the oracle never
    # uses: they would be one configuration counted three times, so it is refused ...
    with pytest.raises(SpecError, match=re.escape("tracker.name = 'oracle' and sensor.sigma_range = 0.25 / 0.5 "
                                                  "run the same configuration: no stage of theirs takes")):
        load_spec(write_spec(tmp_path, ISSUE_EXAMPLE))
    # ... and with the oracle at one noise level it expands in order (subgrids after the
    # first leave out the cells an earlier one has)
    text = ISSUE_EXAMPLE.replace('"tracker.name" = ["oracle", "ekf", "ukf"]\n', '"tracker.name" = ["ekf", "ukf"]\n')
    spec = load_spec(write_spec(tmp_path, text + '[[subgrid]]\n[[subgrid]]\naxes = { "tracker.name" = ["oracle"], '
                                "\"sensor.sigma_range\" = [0.25] }\n", "ok.toml"))
    assert len(spec.cells) == 2 * 3 * 2 * 3 + 2 * 3
    spec = load_spec(write_spec(tmp_path, text, "plain.toml"))
    assert len(spec.cells) == 2 * 3 * 2 * 3 and spec.replicates == 20 and spec.seed == 2026
    first, second, last = spec.cells[0], spec.cells[1], spec.cells[-1]
    assert first.get("scenario") == "paper-case1" and first.get("sensor.sigma_range") == 0.25
    assert second.get("sensor.sigma_range") == 0.5  # the last axis varies fastest
    assert last.get("scenario") == "paper-case2" and last.get("tracker.name") == "ukf"
    assert load_spec(write_spec(tmp_path, text, "again.toml")).cells == spec.cells


def test_subgrids_leave_out_combinations():
    spec = parse_spec({"base": {"scenario": "paper-case1"}, "axes": {"planner.name": ["papf", "apf"]},
                       "subgrid": [{"axes": {"tracker.name": ["oracle"]}},
                                   {"axes": {"tracker.name": ["ekf"], "sensor.sigma_range": [0.25, 1.0]}}]})
    combos = [(c.get("planner.name"), c.get("tracker.name"), c.get("sensor.sigma_range")) for c in spec.cells]
    assert len(combos) == 2 + 4 and ("papf", "oracle", None) in combos and ("apf", "ekf", 1.0) in combos


@pytest.mark.parametrize("raw, message", [
    ({"replicate": 3}, "unknown key 'replicate'; valid: replicates, seed, steps, base, axes, subgrid"),
    ({"base": {"planer": {"name": "papf"}}}, "unknown key base.planer; valid: scenario, planner"),
    ({"base": {"planner": {"name": "papf", "eta": 3.0, "gain": 1}}}, "unknown key planner.gain; valid: "),
    ({"base": {"planner": {"name": "rrt"}}}, "planner.name: unknown planner 'rrt'; known: papf, papf-exact, apf"),
    ({"base": {"tracker": {"name": "pf"}}}, "tracker.name: unknown tracker 'pf'; known: oracle, ekf"),
    ({"base": {"sensor": {"sigma_rang": 1.0}}}, "unknown key sensor.sigma_rang; valid: sigma_range"),
    ({"axes": {"sensor.sigma_range": [0.5, -1.0]}}, "sensor: sensor sigma_range must be a positive"),
    ({"axes": {"planner.eta_p": []}}, "must be a non-empty list"),
    ({"axes": {"colour": [1]}}, "unknown axis 'colour'"),
    ({"axes": {"scenario": ["paper-case3"]}}, "scenario: unknown scenario 'paper-case3'; known: apf-trap, crossing"),
    ({"replicates": 0}, "replicates must be a positive integer"),
    ({"base": {"run": {"max_steps": -5}}}, "run.max_steps must be a positive integer"),
    # hostile inputs that used to crash, hang or be mislabelled
    ({"base": {"planner": {"name": ["papf"]}}}, "planner.name must be a name (a string), got ['papf']"),
    ({"base": {"scenario": ["paper-case1"]}}, "scenario must be a name (a string), got ['paper-case1']"),
    ({"base": {"vehicle": {"name": ["unicycle"]}}}, "vehicle.name must be a name (a string)"),
    ({"seed": 2**64}, "seed = 18446744073709551616 does not fit in a 64-bit integer"),
    ({"base": {"planner": {"name": "papf", "eta_p": "20"}}}, "planner.eta_p must be a number, got '20'"),
    ({"base": {"sensor": {"sigma_range": "0.5"}}}, "sensor.sigma_range must be a number, got '0.5'"),
    ({"base": {"vehicle": {"speed": "fast"}}}, "vehicle.speed must be a number, got 'fast'"),
    ({"base": {"run": {"max_steps": 10**9}}}, "run.max_steps must be a positive integer of at most 1,000,000"),
    ({"base": {"run": {"max_steps": True}}}, "run.max_steps must be a positive integer"),
    ({"base": {"run": {"dt": True}}}, "run.dt must be a positive number of seconds, got True"),
    ({"replicates": 10**9}, "the grid has 1,000,000,000 runs (cells x replicates), more than the limit of 1,000,000"),
    ({"replicates": 2, "axes": {"planner.eta_p": list(range(1, 1001)), "planner.epsilon": list(range(1, 1001))}},
     "the grid has 2,000,000 runs (cells x replicates), more than the limit"),
    ({"axes": {"planner": ["apf", "risk-sampling"]}}, "axis 'planner' in axes names a section, not a parameter"),
    ({"axes": {"tracker": ["ekf"]}}, "axis 'tracker' in axes names a section"),
    ({"axes": {"vehicle": ["unicycle"]}}, "axis 'vehicle' in axes names a section"),
    ({"base": {"planner": {"name": "apf"}}, "axes": {"planner.eta_p": [10.0, 20.0]}},
     "axis 'planner.eta_p' changes nothing"),
    ({"axes": {"sensor.sigma_range": [0.25, 0.5]}}, "axis 'sensor.sigma_range' changes nothing"),
    ({"axes": {"planner.eta_p": [10.0, 10.0]}}, "repeats a value"),
])
def test_bad_specs_are_rejected_before_any_run(raw, message):
    with pytest.raises(SpecError, match=re.escape(message)):
        parse_spec(raw)


def test_the_run_limit_can_be_raised_and_cells_are_made_lazily():
    raw = {"replicates": 3, "axes": {"planner.eta_p": list(range(1, 1001)), "planner.epsilon": list(range(1, 501))}}
    spec = parse_spec(raw, max_runs=2_000_000)  # 1.5e6 runs: validated without building 5e5 cells
    cells = iter(spec.cells)
    first = next(cells)
    assert first.get("planner.eta_p") == 1 and first.get("planner.epsilon") == 1 and first.index == 0
    assert next(cells).get("planner.epsilon") == 2


def test_a_static_model_on_moving_obstacles_is_a_warning_and_the_default_follows_the_scenario():
    spec = parse_spec({"base": {"scenario": "crossing", "tracker": {"name": "ekf", "model": "static"}}})
    assert any("tracker.model = 'static' on scenario 'crossing'" in w for w in spec.warnings)
    assert not parse_spec({"base": {"scenario": "crossing", "tracker": {"name": "ekf"}}}).warnings


def test_shipped_grids_are_valid():
    default = load_spec(DEFAULT_GRID)
    assert default.runs == 1400
    assert {dict(c.params)["planner.name"] for c in default.cells} == {"papf", "papf-exact", "apf", "risk-sampling",
                                                                         "papf-guided"}
    assert load_spec(DEFAULT_GRID.with_name("eta_rs_sweep.toml")).runs == 120
    assert load_spec(DEFAULT_GRID.with_name("turning_limits.toml")).runs == 1600
    assert load_spec(DEFAULT_GRID.with_name("calibration.toml")).steps
    assert load_spec(DEFAULT_GRID.with_name("moving.toml")).runs == 1600
    assert load_spec(DEFAULT_GRID.with_name("apf_trap.toml")).runs == 120


def test_seeds_depend_on_scenario_and_replicate_only():
    a = run_seed(7, "paper-case1", 3).generate_state(2)
    assert np.array_equal(a, run_seed(7, "paper-case1", 3).generate_state(2))
    assert not np.array_equal(a, run_seed(7, "paper-case2", 3).generate_state(2))
    assert not np.array_equal(a, run_seed(7, "paper-case1", 4).generate_state(2))


# --- runner -----------------------------------------------------------------------------

def test_tables_are_identical_whatever_the_backend(tmp_path):
    spec = parse_spec(SMALL)
    run_grid(spec, tmp_path / "serial", executor=SerialExecutor(), progress=False)
    with ProcessPoolExecutor(max_workers=2) as pool:
        run_grid(spec, tmp_path / "pool", executor=pool, progress=False)
    serial, serial_steps = table(tmp_path / "serial")
    pool_runs, pool_steps = table(tmp_path / "pool")
    pd.testing.assert_frame_equal(serial, pool_runs)
    pd.testing.assert_frame_equal(serial_steps.sort_values(["run_id", "step"]).reset_index(drop=True),
                                  pool_steps.sort_values(["run_id", "step"]).reset_index(drop=True))
    assert len(serial) == spec.runs and serial["run_id"].is_unique
    assert {"run_id", "cell_id", "replicate", "status", "planner.name", "planner.eta_p", "max_p_any",
            "path_length_m", "time_to_goal_s"} <= set(serial.columns)
    manifest = json.loads((tmp_path / "serial" / "manifest.json").read_text())
    assert manifest["spec_hash"] == spec.spec_hash and manifest["seed"] == 5 and manifest["versions"]["numpy"]
    assert pd.read_parquet(tmp_path / "serial" / "runs").shape[0] == spec.runs


def test_subgrids_with_different_parameters_read_as_one_table(tmp_path):
    # the first shard holds oracle runs, which set no sensor or tracker.start; reading the
    # directory (which takes the first shard's columns) must still give every parameter
    spec = parse_spec({"replicates": 2, "seed": 1, "base": {"scenario": "paper-case1", "run": {"max_steps": 20}},
                       "axes": {"planner.name": ["papf"]},
                       "subgrid": [{"axes": {"tracker.name": ["oracle"]}},
                                   {"axes": {"tracker.name": ["ekf"], "tracker.start": ["measurement"],
                                             "sensor.max_range": [10.0, 30.0]}}]})
    assert spec.parameters["sensor.max_range"] == "number" and spec.parameters["tracker.start"] == "text"
    run_grid(spec, tmp_path, progress=False)
    runs = pd.read_parquet(tmp_path / "runs")
    assert len(runs) == 6 and {"sensor.max_range", "tracker.start"} <= set(runs.columns)
    oracle = runs[runs["tracker.name"] == "oracle"]
    assert oracle["sensor.max_range"].isna().all() and oracle["tracker.start"].isna().all()
    ekf = runs[runs["tracker.name"] == "ekf"]
    assert sorted(ekf["sensor.max_range"]) == [10.0, 10.0, 30.0, 30.0] and (ekf["tracker.start"] == "measurement").all()


def test_paired_runs_share_their_world(tmp_path):
    spec = parse_spec(SMALL)
    run_grid(spec, tmp_path, progress=False)
    runs, steps = load_results(tmp_path)
    truth = steps.groupby("run_id")["truth_x_1"].first()
    papf = runs[(runs["planner.name"] == "papf") & (runs["planner.eta_p"] == 10.0)]
    apf = runs[(runs["planner.name"] == "apf") & (runs["planner.eta"] == 600.0)]
    for r in range(3):
        a = papf.loc[papf["replicate"] == r, "run_id"].item()
        b = apf.loc[apf["replicate"] == r, "run_id"].item()
        assert truth[a] == truth[b]
        assert papf.loc[papf["replicate"] == r, "world_id"].item() == apf.loc[apf["replicate"] == r, "world_id"].item()
    # one row per cell of the comparison: each (eta_p, eta) pair, 3 worlds each
    diff = paired_difference(runs, "papf", "apf")
    assert len(diff) == 4 and (diff["pairs"] == 3).all() and (diff["worlds"] == 3).all() and (diff["cells"] == 1).all()
    assert {"planner.eta_p (a)", "planner.eta (b)"} <= set(diff.columns)
    assert (diff["mean_difference"] < 0).all()
    pooled = paired_difference(runs, "papf", "apf", pool=True)
    assert pooled[["cells", "pairs", "worlds"]].values.tolist() == [[4, 12, 3]]


def test_rerun_skips_and_a_changed_spec_is_refused(tmp_path):
    spec = parse_spec(SMALL)
    first = run_grid(spec, tmp_path, progress=False)
    again = run_grid(spec, tmp_path, progress=False)
    assert first.done == spec.runs and again.done == 0 and again.skipped == spec.runs
    changed = parse_spec(SMALL | {"replicates": 2})
    with pytest.raises(ValueError, match="holds a different grid"):
        run_grid(changed, tmp_path, progress=False)
    report = run_grid(changed, tmp_path, force=True, progress=False)
    assert report.done == changed.runs and len(load_results(tmp_path)[0]) == changed.runs
    # --force on the same spec (say, after a code change) also starts over
    rerun = run_grid(changed, tmp_path, force=True, progress=False)
    assert rerun.done == changed.runs and rerun.skipped == 0
    runs = load_results(tmp_path)[0]
    assert len(runs) == changed.runs and runs["run_id"].is_unique


def test_a_failing_run_becomes_a_row_and_retry_failed_reruns_it(tmp_path, monkeypatch):
    spec = parse_spec(SMALL | {"steps": False})
    real = runner_module.run_episode

    def flaky(scenario, planner, *, seed, **kwargs):
        if planner.name == "apf":
            raise RuntimeError("sensor on fire")
        return real(scenario, planner, seed=seed, **kwargs)

    monkeypatch.setattr(runner_module, "run_episode", flaky)
    report = run_grid(spec, tmp_path, progress=False)
    runs, _ = load_results(tmp_path)
    assert report.failed == 6 and report.done == 6
    assert (runs.loc[runs["planner.name"] == "apf", "error"] == "RuntimeError: sensor on fire").all()
    assert (runs.loc[runs["planner.name"] == "papf", "status"] == "ok").all()
    monkeypatch.setattr(runner_module, "run_episode", real)
    assert run_grid(spec, tmp_path, progress=False).done == 0  # errors count as finished ...
    retried = run_grid(spec, tmp_path, retry_failed=True, progress=False)  # ... until retried
    runs, _ = load_results(tmp_path)
    assert retried.done == 6 and len(runs) == spec.runs and (runs["status"] == "ok").all()


# --- killed at any point --------------------------------------------------------------------

# 120 runs in about 17 chunks: enough that the grid is still running after 5 shards on a
# fast machine (with 40 runs, 6 chunks, the last was sometimes done before the kill)
KILL_RUNS = 120
KILL_SPEC = """
replicates = 30
seed = 11
[base]
scenario = "paper-case1"
tracker = { name = "ekf" }
run = { max_steps = 200 }
[axes]
"planner.name" = ["papf", "apf"]
"planner.epsilon" = [0.2, 0.3]
"""


def _papf(*args):
    return subprocess.Popen([sys.executable, "-m", "papf.experiments.cli", "grid", "run", *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The kill grid's spec and its table, run once without interruption."""
    folder = tmp_path_factory.mktemp("kill")
    spec = write_spec(folder, KILL_SPEC)
    assert subprocess.run([sys.executable, "-m", "papf.experiments.cli", "grid", "run", str(spec), "--out",
                           str(folder / "reference"), "--workers", "0", "--quiet"], capture_output=True).returncode == 0
    return spec, table(folder / "reference")[0]


@pytest.mark.parametrize("backend", [["--workers", "2"], ["--dask", "local"]])
def test_sigkill_and_rerun_gives_the_uninterrupted_table(tmp_path, backend, uninterrupted):
    spec, expected = uninterrupted
    out = tmp_path / "killed"
    written = []
    for shards in (0, 2, 5):  # before anything, then after some shards were written
        # --flush-every 0: every finished chunk is written at once, so there are shards to kill between
        process = _papf(str(spec), "--out", str(out), *backend, "--quiet", "--flush-every", "0")
        deadline = time.time() + 60
        while time.time() < deadline and process.poll() is None:
            if len(list((out / "runs").glob("part-*.parquet"))) >= shards and (shards or time.time() > deadline - 59.7):
                break
            time.sleep(0.02)
        assert process.poll() is None, "the grid finished before it could be killed"
        os.killpg(process.pid, signal.SIGKILL)  # the runner and every worker it started
        process.wait()
        written.append(len(load_results(out)[0]) if list((out / "runs").glob("part-*.parquet")) else 0)
    assert written[-1] < KILL_RUNS  # killed part-way through
    finish = subprocess.run([sys.executable, "-m", "papf.experiments.cli", "grid", "run", str(spec), "--out", str(out),
                             *backend, "--quiet"], capture_output=True, text=True)
    assert finish.returncode == 0, finish.stderr
    killed, _ = table(out)
    pd.testing.assert_frame_equal(killed, expected)
    assert killed["run_id"].is_unique and len(killed) == KILL_RUNS


# --- analysis ---------------------------------------------------------------------------

def test_intervals():
    lo, hi = rate_interval(5, 10)
    assert lo == pytest.approx(0.187086, abs=1e-5) and hi == pytest.approx(0.812914, abs=1e-5)  # Clopper-Pearson
    # the bootstrap interval of a large normal sample is close to the t interval
    sample = np.random.default_rng(4).normal(10.0, 2.0, 400)
    mean, lo, hi = mean_interval(sample)
    half_t = 1.966 * sample.std(ddof=1) / np.sqrt(sample.size)
    assert lo < mean < hi and (hi - lo) / 2 == pytest.approx(half_t, rel=0.1)
    assert mean_interval(sample) == (mean, lo, hi)  # seeded: repeatable
    assert mean_interval(np.array([3.0, 3.0])) == (3.0, 3.0, 3.0)
    assert np.isnan(mean_interval(np.array([1.0]))[1])


def test_summary_groups_and_counts(tmp_path):
    run_grid(parse_spec(SMALL | {"steps": False}), tmp_path, progress=False)
    runs, _ = load_results(tmp_path)
    summary = summarize(runs, ["planner.name", "planner.eta_p", "planner.eta"])
    assert len(summary) == 4 and (summary["runs"] == 3).all() and (summary["worlds"] == 3).all()
    assert {"success_rate", "success_rate_lo", "danger_zone_rate", "peak_p", "peak_p_lo", "peak_p_hi",
            "clearance_m", "path_length_m", "time_to_goal_s"} <= set(summary.columns)
    assert (summary["peak_p_lo"] <= summary["peak_p"]).all() and (summary["peak_p"] <= summary["peak_p_hi"]).all()


def test_vehicle_is_selectable_in_the_spec():
    spec = parse_spec({"base": {"vehicle": {"name": "unicycle", "max_turn_rate": 0.3}},
                       "axes": {"vehicle.speed": [1.0, 2.0]}})
    assert [c.get("vehicle.speed") for c in spec.cells] == [1.0, 2.0]
    with pytest.raises(SpecError, match="vehicle: max_turn_rate must be a positive"):
        parse_spec({"base": {"vehicle": {"name": "unicycle", "max_turn_rate": 0.0}}})
    with pytest.raises(SpecError, match="vehicle.name: unknown vehicle 'boat'; known: holonomic, unicycle"):
        parse_spec({"base": {"vehicle": {"name": "boat"}}})


def test_an_existing_dask_cluster_by_address(tmp_path):
    from dask.distributed import LocalCluster

    spec = parse_spec(SMALL | {"steps": False})
    run_grid(spec, tmp_path / "serial", progress=False)
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text(textwrap.dedent("""
        replicates = 3
        seed = 5
        [base]
        scenario = "paper-case1"
        run = { max_steps = 120 }
        [[subgrid]]
        axes = { "planner.name" = ["papf"], "planner.eta_p" = [10.0, 20.0] }
        [[subgrid]]
        axes = { "planner.name" = ["apf"], "planner.eta" = [300.0, 600.0] }
    """))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        done = subprocess.run([sys.executable, "-m", "papf.experiments.cli", "grid", "run", str(spec_file), "--out",
                               str(tmp_path / "cluster"), "--dask", cluster.scheduler_address, "--quiet"],
                              capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    # the same grid written as another file (its spec hash differs): the same table
    pd.testing.assert_frame_equal(table(tmp_path / "cluster")[0].drop(columns="spec_hash"),
                                  table(tmp_path / "serial")[0].drop(columns="spec_hash"))


@pytest.mark.statistical
def test_oracle_predictions_are_calibrated(tmp_path):
    # with the oracle the planner's p_i is the probability under the very prior the truth
    # is drawn from, so the observed frequency must agree within its interval
    from papf.experiments.analysis import calibration_table

    spec = parse_spec({"replicates": 150, "seed": 3, "steps": True, "base": {"scenario": "paper-case2"},
                       "axes": {"planner.name": ["papf"]}})
    with ProcessPoolExecutor(max_workers=2) as pool:
        run_grid(spec, tmp_path, executor=pool, progress=False)
    _, steps = load_results(tmp_path)
    table = calibration_table(steps)
    checked = table[table["runs"] >= 50]
    assert len(checked) >= 2
    assert ((checked["observed_lo"] <= checked["predicted"]) & (checked["predicted"] <= checked["observed_hi"])).all(), table


# --- one runner per directory, and process faults -------------------------------------------

def _children(pid):
    """Pids of the processes whose parent is ``pid`` (from /proc)."""
    found = []
    for stat in os.listdir("/proc"):
        if stat.isdigit():
            try:
                with open(f"/proc/{stat}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                found.append(int(stat))
    return found


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _wait_for(condition, seconds=60):
    deadline = time.time() + seconds
    while time.time() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return False


def _shards(out):
    return len(list((out / "runs").glob("part-*.parquet")))


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "papf.experiments.cli", *args], capture_output=True, text=True)


def test_a_second_runner_is_refused_naming_the_holder_and_no_row_is_lost(tmp_path):
    # long enough that it is still running when the others try: 400 runs, about 18 s on one worker at this
    # machine's fastest hour (160 runs, 7 s then, were sometimes done before the others had started)
    spec = write_spec(tmp_path, KILL_SPEC.replace("replicates = 30", "replicates = 100"))
    out = tmp_path / "busy"
    first = _papf(str(spec), "--out", str(out), "--workers", "1", "--quiet", "--flush-every", "0")
    assert _wait_for(lambda: (out / ".papf-lock").exists() and (out / ".papf-lock").read_text())
    second = _cli("grid", "run", str(spec), "--out", str(out), "--workers", "1", "--quiet")
    assert second.returncode == 2 and second.stderr.count("\n") == 1, second.stderr
    assert f"being written by another grid runner (pid {first.pid} on" in second.stderr
    other = write_spec(tmp_path, KILL_SPEC.replace("replicates = 30", "replicates = 3"), "other.toml")
    forced = _cli("grid", "run", str(other), "--out", str(out), "--force", "--quiet")  # never under a runner
    assert forced.returncode == 2 and "being written by another grid runner" in forced.stderr
    assert first.poll() is None, "the first runner finished before the others were tried"
    os.killpg(first.pid, signal.SIGTERM)
    first.wait(timeout=60)
    resumed = _cli("grid", "run", str(spec), "--out", str(out), "--workers", "2", "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    runs = table(out)[0]
    assert len(runs) == 400 and runs["run_id"].is_unique and (runs["status"] == "ok").all()
    assert len(pd.read_parquet(out / "runs")) == 400  # no run written twice either


def test_runners_started_together_one_runs_and_the_table_is_complete(tmp_path, uninterrupted):
    spec, expected = uninterrupted
    out = tmp_path / "race"
    processes = [subprocess.Popen([sys.executable, "-m", "papf.experiments.cli", "grid", "run", str(spec), "--out",
                                   str(out), "--workers", "1", "--quiet"], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True) for _ in range(3)]
    codes = sorted(p.wait(timeout=180) for p in processes)
    assert codes == [0, 2, 2]
    pd.testing.assert_frame_equal(table(out)[0], expected)
    assert len(pd.read_parquet(out / "runs")) == KILL_RUNS


def test_a_lock_left_by_a_dead_runner_is_taken_over(tmp_path):
    (tmp_path / ".papf-lock").write_text(json.dumps({"pid": 999999, "host": "gone", "started": "yesterday"}))
    report = run_grid(parse_spec(SMALL | {"steps": False}), tmp_path, progress=False)
    assert report.done == 12
    assert json.loads((tmp_path / ".papf-lock").read_text())["pid"] == os.getpid()


def test_a_directory_of_another_grid_is_refused_without_its_manifest(tmp_path):
    run_grid(parse_spec(SMALL | {"steps": False}), tmp_path, progress=False)
    (tmp_path / "manifest.json").unlink()
    other = parse_spec(SMALL | {"steps": False, "replicates": 2})
    with pytest.raises(ValueError, match="has no manifest but holds runs of another grid"):
        run_grid(other, tmp_path, progress=False)
    assert run_grid(parse_spec(SMALL | {"steps": False}), tmp_path, progress=False).skipped == 12  # its own: resumed
    for broken in ("{}", "[]", "not json"):
        (tmp_path / "manifest.json").write_text(broken)
        with pytest.raises(ValueError, match="is not a papf grid manifest"):
            run_grid(other, tmp_path, progress=False)
    assert run_grid(other, tmp_path, force=True, progress=False).done == 8


def test_shards_hold_many_runs_whatever_the_number_of_cells(tmp_path):
    spec = parse_spec({"replicates": 1, "base": {"scenario": "paper-case1", "run": {"max_steps": 3}},
                       "axes": {"planner.eta_p": [float(v) for v in range(1, 301)]}})
    run_grid(spec, tmp_path, progress=False, flush_seconds=600)
    assert _shards(tmp_path) == 1 and len(pd.read_parquet(tmp_path / "runs")) == 300


def test_a_killed_worker_costs_at_most_its_runs(tmp_path, uninterrupted):
    spec, expected = uninterrupted
    out = tmp_path / "worker"
    process = subprocess.Popen([sys.executable, "-m", "papf.experiments.cli", "grid", "run", str(spec), "--out", str(out),
                                "--workers", "2", "--flush-every", "0"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    assert _wait_for(lambda: _shards(out) >= 1 and len(_children(process.pid)) >= 2)
    os.kill(_children(process.pid)[-1], signal.SIGKILL)  # one pool worker, mid-run
    stdout, stderr = process.communicate(timeout=180)
    assert process.returncode == 0, stderr
    runs = table(out)[0]
    assert len(runs) == KILL_RUNS and runs["run_id"].is_unique
    ok = runs["status"] == "ok"
    # retried once: every run is there, and those that ran are exactly the uninterrupted ones
    pd.testing.assert_frame_equal(runs[ok].reset_index(drop=True), expected[ok].reset_index(drop=True))
    assert (runs.loc[~ok, "error"].str.contains("died")).all()


def test_stop_executor_waits_for_the_pool_to_close_its_wake_up_pipe():
    """CI once saw, after a clean SIGTERM stop, concurrent.futures' exit hook write to the
    pool's wake-up pipe while its manager thread closed it ("Bad file descriptor" on
    stderr). stop_executor now returns only after that thread has ended."""
    for _ in range(3):
        pool = ProcessPoolExecutor(max_workers=2)
        futures = [pool.submit(time.sleep, 5) for _ in range(4)]
        time.sleep(0.3)  # the workers have started
        manager, wakeup = pool._executor_manager_thread, pool._executor_manager_thread_wakeup
        runner_module.stop_executor(pool)
        assert not manager.is_alive() and wakeup._closed
        assert all(future.cancelled() or future.done() for future in futures)


def test_sigterm_stops_the_workers_and_leaves_a_resumable_directory(tmp_path, uninterrupted):
    spec, expected = uninterrupted
    out = tmp_path / "term"
    process = subprocess.Popen([sys.executable, "-m", "papf.experiments.cli", "grid", "run", str(spec), "--out", str(out),
                                "--workers", "2", "--quiet", "--flush-every", "0"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    assert _wait_for(lambda: _shards(out) >= 1 and len(_children(process.pid)) >= 2)
    workers = _children(process.pid)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 128 + signal.SIGTERM
    assert "rerun the same command to resume" in stderr and stderr.count("\n") == 1, stderr
    assert _wait_for(lambda: not any(_alive(pid) for pid in workers), 10), "pool workers outlived the runner"
    written = len(load_results(out)[0])
    assert 0 < written < 40
    finish = _cli("grid", "run", str(spec), "--out", str(out), "--workers", "2", "--quiet")
    assert finish.returncode == 0, finish.stderr
    pd.testing.assert_frame_equal(table(out)[0], expected)
