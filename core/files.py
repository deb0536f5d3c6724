"""Writing a file atomically: a reader (or a resumed grid) never sees half a file."""

from __future__ import annotations

import os
from pathlib import Path


def atomic_write(path: Path, write) -> None:
    """``write(tmp)`` writes the content to a temporary file beside ``path``, which then
    replaces ``path`` in one step. ``write`` may be bytes instead of a function."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    if isinstance(write, bytes):
        tmp.write_bytes(write)
    else:
        write(tmp)
    os.replace(tmp, path)


def write_parquet(frame, path: Path) -> None:
    """A pandas DataFrame to Parquet, atomically, without its index."""
    atomic_write(path, lambda tmp: frame.to_parquet(tmp, index=False))
