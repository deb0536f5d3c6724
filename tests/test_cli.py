"""The command line: outputs of ``papf paper`` and one-line errors with exit code 2."""

from __future__ import annotations

import subprocess
import sys

import pandas as pd
import pytest

from experiments.cli import main


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "experiments.cli", *args], capture_output=True, text=True)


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
