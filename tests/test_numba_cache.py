"""numba's cache is keyed by papf's sources (papf.core.numba_cache): a kernel compiled
before an edit of any module it calls is never loaded after it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from papf.core import numba_cache


def test_the_fingerprint_changes_with_any_module_and_only_then(tmp_path):
    one, two = tmp_path / "planning", tmp_path / "tracking"
    (one / "sub").mkdir(parents=True)
    two.mkdir()
    (one / "general.py").write_text("A = 1\n")
    (one / "sub" / "deep.py").write_text("B = 2\n")
    (two / "filters.py").write_text("C = 3\n")
    (two / "notes.txt").write_text("not a module\n")
    first = numba_cache.fingerprint([one, two])
    assert numba_cache.fingerprint([one, two]) == first
    (two / "notes.txt").write_text("still not a module, now longer\n")
    assert numba_cache.fingerprint([one, two]) == first
    (one / "sub" / "deep.py").write_text("B = 22\n")  # another size
    second = numba_cache.fingerprint([one, two])
    assert second != first
    stat = (two / "filters.py").stat()
    os.utime(two / "filters.py", ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000))  # the same size, touched
    assert numba_cache.fingerprint([one, two]) != second


def _cache_dir_in_a_fresh_process(env):
    code = "import papf.planning, numba; print(numba.config.CACHE_DIR)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return done.stdout.strip()


def test_importing_papf_points_numba_at_the_directory_of_this_trees_fingerprint(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    core = Path(numba_cache.__file__).resolve().parent
    folders = [core.parent / name for name in numba_cache.PACKAGES]
    expected = tmp_path / "papf-numba" / numba_cache.fingerprint(folders)
    assert _cache_dir_in_a_fresh_process(env) == str(expected)
    assert expected.is_dir()
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")  # the user's choice is kept
    assert _cache_dir_in_a_fresh_process(env) == str(tmp_path / "mine")


def test_other_fingerprints_directories_are_pruned_once_unused_for_a_day_the_recent_few_kept(tmp_path):
    now = 1_000_000_000.0
    folders = {}
    for k, age_hours in enumerate([0.5, 30, 40, 50, 60, 70]):  # the first used half an hour ago
        folders[k] = tmp_path / f"f{k}"
        folders[k].mkdir()
        (folders[k] / "kernel.nbc").write_text("x")
        os.utime(folders[k], (now - age_hours * 3600, now - age_hours * 3600))
    current = tmp_path / "current"
    current.mkdir()
    removed = numba_cache.prune(tmp_path, keep=current, now=now)
    # kept: the current one and the three most recently used (0.5, 30 and 40 hours)
    assert sorted(removed) == sorted([folders[3], folders[4], folders[5]])
    assert all(folders[k].is_dir() for k in (0, 1, 2)) and current.is_dir()
    assert numba_cache.prune(tmp_path, keep=current, now=now) == []
