"""Replaying a run of a grid (papf replay), listing and finding runs (papf grid runs), and
the version (papf --version)."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import pandas as pd
import pytest

from papf.experiments.cli import main
from papf.experiments.replay import replay
from papf.experiments.runner import SerialExecutor, load_results, run_grid
from papf.experiments.spec import parse_spec

GRID = {"replicates": 2, "seed": 21, "base": {"scenario": "paper-case1", "run": {"max_steps": 60}},
        "axes": {"planner.name": ["papf", "papf-guided"], "tracker.name": ["oracle", "ekf"]}}


@pytest.fixture(scope="module")
def grids(tmp_path_factory):
    """The same small grid run serially, on a process pool and on Dask."""
    from dask.distributed import Client, LocalCluster

    root = tmp_path_factory.mktemp("replay")
    spec = parse_spec(GRID)
    run_grid(spec, root / "serial", executor=SerialExecutor(), progress=False)
    with ProcessPoolExecutor(max_workers=2) as pool:
        run_grid(spec, root / "pool", executor=pool, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        run_grid(spec, root / "dask", executor=client.get_executor(), progress=False)
    return root


@pytest.mark.parametrize("backend", ["serial", "pool", "dask"])
def test_a_replayed_run_equals_its_stored_row(grids, backend):
    runs, _ = load_results(grids / backend)
    for run_id in runs["run_id"].iloc[[0, 3, 5, 7]]:  # oracle and EKF, both planners
        result = replay(grids / backend, run_id)
        assert result.row["run_id"] == run_id and result.row["outcome"] == result.stored["outcome"]
        assert len(result.frames.position) == result.row["steps"] + 1 == len(result.steps)


def test_a_row_that_does_not_replay_names_the_columns(grids, tmp_path, monkeypatch, capsys):
    import papf.experiments.replay as module

    real = module.load_results

    def tampered(path):
        runs, steps = real(path)
        runs.loc[0, "max_p_any"] = 0.5
        return runs, steps

    monkeypatch.setattr(module, "load_results", tampered)
    run_id = real(grids / "serial")[0]["run_id"].iloc[0]
    assert main(["replay", str(grids / "serial"), run_id, "--out", str(tmp_path / "a.gif"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "did not replay to its stored row" in err and "max_p_any" in err and "\n" not in err


def test_the_animation_has_the_frames_asked_for_and_one_frame_is_a_png(grids, tmp_path, capsys):
    from PIL import Image

    runs, _ = load_results(grids / "pool")
    row = runs[(runs["planner.name"] == "papf-guided") & (runs["tracker.name"] == "ekf")].iloc[0]
    out = tmp_path / "run.gif"
    assert main(["replay", str(grids / "pool"), row["run_id"], "--out", str(out), "--every", "10", "--quiet"]) == 0
    steps = int(row["steps"]) + 1  # frames of steps 0, 10, ... and the last
    expected = len(range(0, steps, 10)) + (0 if (steps - 1) % 10 == 0 else 1)
    with Image.open(out) as gif:
        assert gif.n_frames == expected
    assert f"wrote {expected} frame(s)" in capsys.readouterr().out
    png = tmp_path / "frame.png"
    assert main(["replay", str(grids / "pool"), row["run_id"], "--out", str(png), "--frame", "30"]) == 0
    with Image.open(png) as image:
        assert image.size[0] > 500
    html = tmp_path / "run.html"
    assert main(["replay", str(grids / "pool"), row["run_id"], "--out", str(html), "--every", "30", "--quiet"]) == 0
    assert "<html" in html.read_text().lower() or "animation" in html.read_text().lower()


def test_replay_bad_input_is_one_line_and_exit_2(grids, tmp_path, capsys):
    good = load_results(grids / "serial")[0]["run_id"].iloc[0]
    cases = [([str(grids / "serial"), "nope-0000", "--out", str(tmp_path / "a.gif")], "not in the grid"),
             ([str(tmp_path), good, "--out", str(tmp_path / "a.gif")], "no manifest.json"),
             ([str(grids / "serial"), good, "--out", str(tmp_path / "missing" / "a.gif")], "cannot write"),
             ([str(grids / "serial"), good, "--out", str(tmp_path / "a.txt")], ".gif, .mp4, .html"),
             ([str(grids / "serial"), good, "--out", str(tmp_path / "a.png")], "--frame K"),
             ([str(grids / "serial"), good, "--out", str(tmp_path / "b.png"), "--frame", "100000"], "steps 0 to")]
    for args, message in cases:
        assert main(["replay", *args, "--quiet"]) == 2, args
        err = capsys.readouterr().err.strip()
        assert message in err and "\n" not in err and "Traceback" not in err, (args, err)


def test_grid_runs_lists_and_queries(grids, tmp_path, capsys):
    assert main(["grid", "runs", str(grids / "serial")]) == 0
    out = capsys.readouterr().out
    assert "run_id" in out and "outcome" in out and "(8 runs;" in out
    assert main(["grid", "runs", str(grids / "serial"), "--query", '`planner.name` == "papf-guided" and replicate == 1']) == 0
    out = capsys.readouterr().out
    assert "(2 runs;" in out and out.count("papf-guided") >= 2
    for args, message in [([str(grids / "serial"), "--query", "outcome =="], "--query"),
                          ([str(grids / "serial"), "--query", "no_such_column > 1"], "no_such_column"),
                          ([str(tmp_path)], "no manifest.json")]:
        assert main(["grid", "runs", *args]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and "\n" not in err


def test_version(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.strip() == f"papf {version('papf')}"
