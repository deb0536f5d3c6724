"""Run a grid over any ``concurrent.futures.Executor`` and stream its tables to Parquet.

Output directory layout::

    DIR/manifest.json          spec, its hash, root seed, package versions
    DIR/runs/part-000001.parquet ...   one row per run (read with pandas.read_parquet(DIR / "runs"))
    DIR/steps/part-000001.parquet ...  per-step tables keyed by run_id (when the spec asks)

Every shard is written atomically (a temporary file, then a rename), only by this
process, and only after the runs in it finished: killing the process at any point loses at
most the runs in flight, and rerunning computes exactly those. Seeds depend on the root
seed, the scenario and the replicate only, so every planner and tracker of a grid sees the
same worlds and noise, and the table does not depend on the backend or the worker count.
"""

from __future__ import annotations

import json
import os
import time
import zlib
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd

from experiments.spec import Cell, GridSpec, build_stages
from pipeline.episode import run_episode

IDENTITY = ("scenario", "planner", "tracker", "vehicle", "seed")  # already among the parameters
# Rough seconds per step, by tracker, to size chunks to about a second of work.
_STEP_COST = {"oracle": 4e-5, "ekf": 8e-4, "converted-kf": 8e-4, "ukf": 2e-3}
_TYPICAL_STEPS = 800
_CHUNK_SECONDS = 1.0


class SerialExecutor(Executor):
    """Runs each task at once, in this process (``--workers 0``, for debugging)."""

    def submit(self, fn, /, *args, **kwargs):
        future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as err:  # noqa: BLE001 - handed to the caller through the future
            future.set_exception(err)
        return future


def run_seed(root_seed: int, scenario: str, replicate: int) -> np.random.SeedSequence:
    """The seed of one run: from the root seed, the scenario and the replicate only."""
    return np.random.SeedSequence(root_seed, spawn_key=(zlib.crc32(scenario.encode()), replicate))


@dataclass(frozen=True)
class RunTask:
    run_id: str
    cell: Cell
    replicate: int


def run_one(task: RunTask, root_seed: int, keep_steps: bool):
    """One run: (row, steps or None). A run that raises becomes a row with status "error"."""
    params = dict(task.cell.params)
    row = {"run_id": task.run_id, "cell_id": task.cell.cell_id, "replicate": task.replicate,
           "status": "ok", "error": "", **params}
    start = time.perf_counter()
    steps = None
    try:
        scenario, planner, tracker, sensor, vehicle, dt, max_steps = build_stages(task.cell)
        episode = run_episode(scenario, planner, seed=run_seed(root_seed, scenario.name, task.replicate),
                              tracker=tracker, sensor=sensor, vehicle=vehicle, dt=dt, max_steps=max_steps)
        row.update({k: v for k, v in episode.summary.items() if k not in IDENTITY})
        if keep_steps:
            steps = episode.steps.assign(run_id=task.run_id)
    except Exception as err:  # noqa: BLE001 - one failed run must not end the grid
        row["status"] = "error"
        row["error"] = f"{type(err).__name__}: {err}"
    row["wall_time_s"] = time.perf_counter() - start
    return row, steps


def run_chunk(tasks, root_seed, keep_steps):
    """A worker's unit of work: several runs, their rows and steps."""
    return [run_one(task, root_seed, keep_steps) for task in tasks]


def package_versions() -> dict:
    names = ("papf", "numpy", "scipy", "pandas", "filterpy", "numba", "pyarrow")
    versions = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


class GridDirectory:
    """The output directory of one grid: manifest, shards, and what is already done."""

    def __init__(self, path):
        self.path = Path(path)
        self.runs = self.path / "runs"
        self.steps = self.path / "steps"

    def prepare(self, spec: GridSpec, *, force: bool) -> None:
        manifest = self.path / "manifest.json"
        if manifest.exists() and not force:
            old = json.loads(manifest.read_text())
            if old.get("spec_hash") != spec.spec_hash:
                raise ValueError(f"{self.path} holds a different grid (spec hash {old.get('spec_hash')} "
                                 f"!= {spec.spec_hash}); use --force to start it over")
        if force:  # start over: the same spec after a code change, or another spec
            for folder in (self.runs, self.steps):
                for shard in folder.glob("*.parquet"):
                    shard.unlink()
        self.runs.mkdir(parents=True, exist_ok=True)
        if spec.steps:
            self.steps.mkdir(parents=True, exist_ok=True)
        for folder in (self.runs, self.steps):
            for stale in folder.glob(".*.tmp"):  # left by a process killed mid-write
                stale.unlink()
        content = {"spec": spec.raw, "spec_hash": spec.spec_hash, "seed": spec.seed, "replicates": spec.replicates,
                   "cells": [c.cell_id for c in spec.cells], "versions": package_versions()}
        _atomic_write(manifest, json.dumps(content, indent=2, sort_keys=True, default=str).encode())

    def finished(self) -> pd.DataFrame:
        """The latest row of every run already written (run_id, status)."""
        shards = sorted(self.runs.glob("part-*.parquet"))
        if not shards:
            return pd.DataFrame({"run_id": [], "status": []})
        frame = pd.concat([pd.read_parquet(s, columns=["run_id", "status"]) for s in shards], ignore_index=True)
        return frame.drop_duplicates("run_id", keep="last")

    def next_sequence(self) -> int:
        numbers = [int(p.stem.split("-")[1]) for p in self.runs.glob("part-*.parquet")]
        return max(numbers, default=0) + 1

    def write(self, sequence: int, rows: list[dict], steps: list[pd.DataFrame], parameters=None) -> None:
        """One shard of runs (and their steps). ``parameters`` ({name: "number" | "text"})
        are given one type in every shard, a missing one as NaN, so that the shards read
        as one table (``pandas.read_parquet(DIR / "runs")`` takes the first one's columns)."""
        # steps first: a runs shard means its runs are complete
        if steps:
            _write_parquet(pd.concat(steps, ignore_index=True), self.steps / f"part-{sequence:06d}.parquet")
        frame = pd.DataFrame(rows)
        for name, kind in (parameters or {}).items():
            values = frame[name] if name in frame else pd.Series([None] * len(frame), index=frame.index, dtype=object)
            frame[name] = pd.to_numeric(values) if kind == "number" else values.astype("str").where(values.notna())
        _write_parquet(frame, self.runs / f"part-{sequence:06d}.parquet")


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _write_parquet(frame: pd.DataFrame, path: Path) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    frame.to_parquet(tmp, index=False)
    os.replace(tmp, path)


@dataclass(frozen=True)
class GridReport:
    done: int
    failed: int
    skipped: int
    path: Path
    seconds: float = 0.0

    def line(self) -> str:
        return (f"runs: {self.done} done, {self.failed} failed, {self.skipped} skipped in {self.seconds:.1f} s; "
                f"tables in {self.path / 'runs'}")


def _chunks(tasks, chunk_size):
    for i in range(0, len(tasks), chunk_size):
        yield tasks[i:i + chunk_size]


def chunk_size_for(cell: Cell) -> int:
    """Runs per task: about a second of work, from the tracker and the step limit."""
    steps = min(cell.get("run.max_steps") or _TYPICAL_STEPS, _TYPICAL_STEPS)
    cost = _STEP_COST.get(str(cell.get("tracker.name")), 1e-3) * steps
    return max(1, int(round(_CHUNK_SECONDS / cost)))


def run_grid(spec: GridSpec, out, *, executor: Executor | None = None, force=False, retry_failed=False,
             progress=True) -> GridReport:
    """Run every run of ``spec`` not yet in ``out`` on ``executor`` (default serial)."""
    directory = GridDirectory(out)
    directory.prepare(spec, force=force)
    finished = directory.finished()
    keep = finished if not retry_failed else finished[finished["status"] == "ok"]
    skip = set(keep["run_id"])
    tasks = [RunTask(f"{cell.cell_id}-{r:04d}", cell, r) for cell in spec.cells for r in range(spec.replicates)]
    pending = [t for t in tasks if t.run_id not in skip]
    executor = SerialExecutor() if executor is None else executor
    by_cell: dict[str, list[RunTask]] = {}
    for task in pending:
        by_cell.setdefault(task.cell.cell_id, []).append(task)
    chunks = [chunk for cell in spec.cells for chunk in _chunks(by_cell.get(cell.cell_id, []), chunk_size_for(cell))]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(pending), unit="run", desc="grid", smoothing=0.1)
    done = failed = 0
    started = time.perf_counter()
    sequence = directory.next_sequence()
    parameters = spec.parameters
    # a bounded window of chunks in flight: memory does not grow with the grid
    queue = iter(chunks)
    in_flight = set()
    window = max(4, 4 * (getattr(executor, "_max_workers", None) or os.cpu_count() or 1))
    try:
        while True:
            while len(in_flight) < window:
                chunk = next(queue, None)
                if chunk is None:
                    break
                in_flight.add(executor.submit(run_chunk, chunk, spec.seed, spec.steps))
            if not in_flight:
                break
            finished_now, in_flight = wait(in_flight, return_when=FIRST_COMPLETED)
            for future in finished_now:
                results = future.result()
                rows = [row for row, _ in results]
                steps = [s for _, s in results if s is not None]
                directory.write(sequence, rows, steps, parameters)
                sequence += 1
                failed += sum(r["status"] != "ok" for r in rows)
                done += len(rows)
                if bar is not None:
                    bar.update(len(rows))
    finally:
        if bar is not None:
            bar.close()
        for future in in_flight:
            future.cancel()
    return GridReport(done - failed, failed, len(tasks) - len(pending), directory.path,
                      time.perf_counter() - started)


def load_results(path) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """(runs, steps) of a grid directory: one row per run (the latest attempt), in the
    grid's order (cell, then replicate); the per-step table, or None if not kept."""
    directory = GridDirectory(path)
    shards = sorted(directory.runs.glob("part-*.parquet"))
    if not shards:
        raise ValueError(f"no run tables in {directory.runs}")
    runs = pd.concat([pd.read_parquet(s) for s in shards], ignore_index=True)
    runs = runs.drop_duplicates("run_id", keep="last")
    manifest = directory.path / "manifest.json"
    if manifest.exists():
        order = {cid: i for i, cid in enumerate(json.loads(manifest.read_text())["cells"])}
        runs = runs.assign(_order=runs["cell_id"].map(order)).sort_values(["_order", "replicate"]).drop(columns="_order")
    runs = runs.reset_index(drop=True)
    steps = None
    step_shards = sorted(directory.steps.glob("part-*.parquet"))
    if step_shards:
        steps = pd.concat([pd.read_parquet(s) for s in step_shards], ignore_index=True)
        steps = steps[steps["run_id"].isin(set(runs["run_id"]))]
        # a retried run wrote its steps again: keep those of its latest attempt
        steps = steps.drop_duplicates(["run_id", "step"], keep="last").reset_index(drop=True)
    return runs, steps
