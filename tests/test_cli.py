"""The command line: outputs of ``papf paper`` and one-line errors with exit code 2."""

from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest

from papf.experiments.cli import main


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "papf.experiments.cli", *args], capture_output=True, text=True)


def test_paper_writes_figures_and_tables(tmp_path, capsys):
    assert main(["paper", "--out", str(tmp_path), "--seeds", "3"]) == 0
    for n in range(1, 6):
        assert len(list(tmp_path.glob(f"fig{n}_*.png"))) == 1
    runs = pd.read_parquet(tmp_path / "paper_runs.parquet")
    assert len(runs) == 2 * (2 + 3)
    steps = pd.read_parquet(tmp_path / "paper_steps.parquet")
    assert set(steps["run_id"]) == set(runs["run_id"])
    assert "paper-case2" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["paper"], "the following arguments are required: --out"),
    (["paper", "--out", "x", "--seeds", "many"], "invalid int value"),
    (["paper", "--out", "x", "--seeds", "0"], "apf_seeds must be a positive integer"),
    (["fly"], "invalid choice"),
    ([], "the following arguments are required: command"),
])
def test_bad_arguments_are_one_line_and_exit_2(args, message, tmp_path):
    args = [a if a != "x" else str(tmp_path / "o") for a in args]
    result = run_cli(*args)
    assert result.returncode == 2
    assert message in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr


def test_output_path_that_is_a_file_is_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = run_cli("paper", "--out", str(blocker / "out"))
    assert result.returncode == 2
    assert "cannot write to output directory" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_list_names_the_stages(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "paper-case1" in out and "papf-exact" in out and "converted-kf" in out


GRID = """
replicates = 2
seed = 1
[base]
scenario = "paper-case1"
run = { max_steps = 60 }
[axes]
"planner.name" = ["papf", "apf"]
"""


def test_grid_run_progress_summary_and_plot(tmp_path):
    spec = tmp_path / "g.toml"
    spec.write_text(GRID)
    out = tmp_path / "out"
    loud = run_cli("grid", "run", str(spec), "--out", str(out), "--workers", "0")
    assert loud.returncode == 0 and "run/s" in loud.stderr  # the tqdm bar, with its rate
    assert loud.stdout.strip().splitlines()[-1].startswith("runs: 4 done, 0 failed, 0 skipped")
    quiet = run_cli("grid", "run", str(spec), "--out", str(out), "--quiet")
    assert quiet.returncode == 0 and quiet.stderr == "" and "0 done, 0 failed, 4 skipped" in quiet.stdout
    summary = run_cli("grid", "summary", str(out), "--by", "planner.name", "--compare", "papf", "apf")
    assert summary.returncode == 0 and "reached" in summary.stdout and "mean_difference" in summary.stdout
    assert (out / "summary.csv").exists()
    plot = run_cli("grid", "plot", str(out))
    assert plot.returncode == 0 and list((out / "figures").glob("*.png"))
    bad_by = run_cli("grid", "summary", str(out), "--by", "colour")
    assert bad_by.returncode == 2 and "unknown --by column(s) colour" in bad_by.stderr
    flag = run_cli("grid", "summary", str(out), "--compare", "papf", "apf", "--metric", "entered_danger_zone")
    assert flag.returncode == 0 and "entered_danger_zone" in flag.stdout  # a boolean metric pairs as 0/1
    text = run_cli("grid", "summary", str(out), "--compare", "papf", "apf", "--metric", "outcome")
    assert text.returncode == 2 and text.stderr.strip() == "papf: --metric 'outcome' is not numeric"
    missing = run_cli("grid", "summary", str(out), "--compare", "papf", "apf", "--metric", "colour")
    assert missing.returncode == 2 and missing.stderr.strip() == "papf: unknown --metric 'colour'"
    pool = run_cli("grid", "summary", str(out), "--pool")
    assert pool.returncode == 2 and pool.stderr.strip().startswith("papf: --pool pools the cells") and not pool.stdout
    pooled = run_cli("grid", "summary", str(out), "--compare", "papf", "apf", "--pool")
    assert pooled.returncode == 0 and "(pooled: 1 cells in 1 scenario(s)" in pooled.stdout


def test_summary_compares_two_values_of_any_parameter(tmp_path):
    spec = tmp_path / "g.toml"
    spec.write_text(GRID.replace('"planner.name" = ["papf", "apf"]', '"planner.eta_p" = [20.0, 80.0]'))
    out = tmp_path / "out"
    assert run_cli("grid", "run", str(spec), "--out", str(out), "--quiet").returncode == 0
    ok = run_cli("grid", "summary", str(out), "--compare", "80", "20", "--column", "planner.eta_p",
                 "--metric", "max_p_any")
    assert ok.returncode == 0, ok.stderr
    row = [line for line in ok.stdout.splitlines() if "max_p_any" in line and "80.0" in line]
    assert row and float(row[0].split()[-3]) < 0  # the larger gain keeps the peak p lower
    bad = run_cli("grid", "summary", str(out), "--compare", "80", "high", "--column", "planner.eta_p")
    assert bad.returncode == 2 and "must be numbers" in bad.stderr and "Traceback" not in bad.stderr
    unknown = run_cli("grid", "summary", str(out), "--compare", "1", "2", "--column", "planner.colour")
    assert unknown.returncode == 2 and "unknown --column 'planner.colour'" in unknown.stderr


@pytest.mark.parametrize("setup, message", [
    ("missing", "spec file not found"),
    ("malformed", "malformed spec"),
    ("unknown-key", "unknown key 'replicate'"),
    ("unwritable", "cannot write to output directory"),
    ("dask", "cannot reach Dask scheduler"),
])
def test_grid_errors_are_one_line_and_keep_what_was_written(tmp_path, setup, message):
    spec = tmp_path / "g.toml"
    spec.write_text(GRID)
    out = tmp_path / "out"
    assert run_cli("grid", "run", str(spec), "--out", str(out), "--quiet").returncode == 0
    before = sorted(p.name for p in (out / "runs").iterdir())
    args = ["grid", "run", str(spec), "--out", str(out), "--quiet"]
    if setup == "missing":
        args[2] = str(tmp_path / "none.toml")
    elif setup == "malformed":
        spec.write_text("replicates = [")
    elif setup == "unknown-key":
        spec.write_text("replicate = 3")
    elif setup == "unwritable":
        (tmp_path / "file").write_text("x")
        args[4] = str(tmp_path / "file" / "out")
    else:
        args += ["--dask", "tcp://127.0.0.1:9"]
    result = run_cli(*args)
    assert result.returncode == 2 and message in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    assert sorted(p.name for p in (out / "runs").iterdir()) == before  # nothing written is lost


def test_the_main_jobs_follow_ups_print_and_write_the_same_in_workers_as_here(tmp_path, capsys):
    # after the built-in grid, `papf grid run` writes its summary, figures and the paper's
    # reproduction; the figures (two halves) and the paper are made in spawned workers
    # beside the summary: the same printed lines in the same order, the same files
    from papf.experiments.cli import _main_job_follow_ups
    from papf.experiments.runner import run_grid
    from papf.experiments.spec import load_spec

    spec = tmp_path / "g.toml"
    spec.write_text(GRID)
    printed, files = [], []
    for workers in (0, 2):
        out = tmp_path / f"out-{workers}"
        run_grid(load_spec(spec), out, progress=False)
        capsys.readouterr()
        _main_job_follow_ups(out, workers=workers)
        printed.append(capsys.readouterr().out.replace(str(out), "OUT"))
        files.append(sorted(str(p.relative_to(out)) for p in out.rglob("*.png")))
    assert printed[0] == printed[1] and files[0] == files[1]
    lines = printed[0].splitlines()
    assert lines[-1].startswith("wrote 44 runs to OUT/paper/paper_runs.parquet")  # the paper's, last
    assert any(line.startswith(f"wrote {sum('figures/' in f for f in files[0])} figures to OUT/figures") for line in lines)
    assert "figures/" in " ".join(files[0]) and "paper/fig4_case2_paths.png" in files[0]


def test_dask_local_tasks_are_impure_and_the_workers_keep_glibcs_adaptive_malloc():
    """--dask local's executor: every submission its own task (no tokenizing of the run
    tasks, and a resubmitted chunk is not the finished one), and workers started without
    Dask's MALLOC_TRIM_THRESHOLD_ (which slowed the runs by 5-9 %), their BLAS threads at 1."""
    import operator
    import os

    from papf.experiments.cli import _executor, build_parser

    executor, close = _executor(build_parser().parse_args(["grid", "run", "--out", "unused", "--dask", "local"]))
    try:
        first, second = executor.submit(operator.add, 2, 3), executor.submit(operator.add, 2, 3)
        assert first.result(timeout=60) == second.result(timeout=60) == 5
        assert len({future.key for future in executor._futures}) == 2
        environments = executor._client.run(lambda: (os.environ.get("MALLOC_TRIM_THRESHOLD_"),
                                                     os.environ.get("OPENBLAS_NUM_THREADS")))
        assert len(environments) == (os.cpu_count() or 1)
        assert all(value == (None, "1") for value in environments.values()), environments
    finally:
        close()
