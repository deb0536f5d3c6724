"""numba's on-disk cache, in a directory keyed by papf's own sources.

numba keys a cached kernel by its own file's time stamp and size only. A kernel of
``planning/collision.py`` compiles in the kernels of ``planning/general.py`` that it calls,
so after an edit (or a ``git pull``) of ``general.py`` alone the cache of ``collision.py``
still holds the old code, and it would run silently. :func:`configure` points numba at
``~/.cache/papf-numba/<fingerprint>``, the fingerprint taken over the path, time stamp
and size of every module of papf's packages: a change to any of them starts an empty
cache (the first run compiles again), and an unchanged tree finds its kernels.

It is called by each package's ``__init__`` before any compiled module is imported
(numba picks the cache directory when a kernel is decorated). A ``NUMBA_CACHE_DIR`` set by
the user is left alone. The directories of other fingerprints are removed once unused for
a day, the three most recently used excepted. This module does not import numba.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

PACKAGES = ("core", "planning", "tracking", "pipeline", "experiments")
# The directories of other fingerprints are removed once unused for this long, the most
# recently used few excepted (each holds some 25 MB of kernels).
KEEP_UNUSED_SECONDS = 86_400.0
KEEP_RECENT = 3
_configured, _directory = False, None


def fingerprint(folders) -> str:
    """A short hash of (relative path, mtime in ns, size) of every ``*.py`` under ``folders``."""
    digest = hashlib.sha1()
    for folder in folders:
        folder = Path(folder)
        for path in sorted(folder.rglob("*.py")):
            stat = path.stat()
            digest.update(f"{folder.name}/{path.relative_to(folder)}:{stat.st_mtime_ns}:{stat.st_size}\n".encode())
    return digest.hexdigest()[:16]


def cache_root() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "papf-numba"


def prune(root: Path, keep: Path, now: float | None = None) -> list[Path]:
    """Remove the fingerprint directories under ``root`` other than ``keep`` and the
    ``KEEP_RECENT`` most recently used, once unused for ``KEEP_UNUSED_SECONDS``; the removed."""
    import shutil
    import time

    now = time.time() if now is None else now
    try:
        others = sorted((d for d in root.iterdir() if d.is_dir() and d != keep), key=lambda d: d.stat().st_mtime,
                        reverse=True)
    except OSError:
        return []
    removed = []
    for folder in others[KEEP_RECENT:]:
        try:
            if now - folder.stat().st_mtime > KEEP_UNUSED_SECONDS:
                shutil.rmtree(folder)
                removed.append(folder)
        except OSError:  # another process removed it, or it is not ours to remove
            continue
    return removed


def configure() -> str | None:
    """Point numba's cache at the directory of this tree's fingerprint (once per process);
    the directory, or None when the user set ``NUMBA_CACHE_DIR`` or it cannot be written
    (numba then keeps its default, next to the sources)."""
    global _configured, _directory
    if not _configured:
        _configured, _directory = True, _configure()
    return _directory


def _configure() -> str | None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    here = Path(__file__).resolve().parent  # papf.core; its siblings are the other packages
    folders = [here.parent / name for name in PACKAGES if (here.parent / name / "__init__.py").is_file()]
    directory = cache_root() / fingerprint(folders)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    if not os.access(directory, os.W_OK):
        return None
    os.utime(directory)  # its last use, for prune
    prune(directory.parent, keep=directory)
    os.environ["NUMBA_CACHE_DIR"] = str(directory)  # read when numba is imported, here and in workers
    numba = sys.modules.get("numba")
    if numba is not None:  # imported before papf: its config was read already
        numba.config.CACHE_DIR = str(directory)
    return str(directory)
