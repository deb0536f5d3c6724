"""The package as a user installs it: a built wheel, installed into a fresh virtual
environment outside the repository, holds one import name and runs a shipped grid."""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    # built from a copy of the sources: an in-tree build/ directory left by an earlier build
    # would put files into the wheel that the repository no longer has
    source = tmp_path_factory.mktemp("source") / "papf"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(".venv", ".git", "build", "dist", "*.egg-info",
                                                                "__pycache__", ".pytest_cache", ".hypothesis",
                                                                "results", "*.nbi", "*.nbc"))
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(out), str(source)],
                           capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    # and cleanly: no warning from the build backend (a deprecated license table, a folder
    # of data that setuptools takes for an unlisted package); pip's own notes about
    # package indexes it cannot read on this machine are not the project's
    backend = [line for line in build.stderr.splitlines() if "Warning" in line and "WARNING: Location" not in line]
    assert not backend, "\n".join(backend)
    (path,) = out.glob("papf-*.whl")
    return path


def test_the_wheel_installs_one_import_name_and_every_shipped_grid(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    top = {name.split("/")[0] for name in names}
    assert {t for t in top if not t.endswith(".dist-info")} == {"papf"}
    grids = {Path(n).name for n in names if n.startswith("papf/experiments/grids/")}
    shipped = {p.name for p in (ROOT / "experiments" / "grids").glob("*.toml")}
    assert grids == shipped and "default.toml" in grids
    assert not any(n.startswith(("papf/planning/", "papf/core/")) and "__pycache__" in n for n in names)


@pytest.mark.statistical
def test_the_installed_wheel_runs_papf_list_and_a_shipped_grid_outside_the_repository(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    # the wheel's dependencies from this environment (a path, not a site dir: this
    # environment's editable papf is not activated there), papf itself from the wheel
    (site / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    install = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps",
                              "--no-index", "--quiet", str(wheel)], capture_output=True, text=True)
    assert install.returncode == 0, install.stderr
    run_dir = tmp_path / "elsewhere"
    run_dir.mkdir()
    where = subprocess.run([str(python), "-c", "import papf.experiments.spec as s; print(s.__file__)"],
                           cwd=run_dir, capture_output=True, text=True, check=True).stdout
    assert where.startswith(str(site)), where
    papf = env_dir / "bin" / "papf"
    listing = subprocess.run([str(papf), "list"], cwd=run_dir, capture_output=True, text=True)
    assert listing.returncode == 0, listing.stderr
    assert "papf-exact" in listing.stdout and "unicycle" in listing.stdout and "smoke" in listing.stdout
    grid = subprocess.run([str(papf), "grid", "run", "smoke", "--out", str(run_dir / "out"), "--workers", "0",
                           "--quiet"], cwd=run_dir, capture_output=True, text=True)
    assert grid.returncode == 0, grid.stderr
    assert "8 done, 0 failed" in grid.stdout
    assert len(list((run_dir / "out" / "runs").glob("part-*.parquet"))) >= 1
