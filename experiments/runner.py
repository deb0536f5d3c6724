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
import socket
import time
import zlib
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd

from papf.experiments.columns import run_columns
from papf.core.files import atomic_write, write_parquet
from papf.experiments.spec import Cell, GridSpec, build_stages
from papf.pipeline.episode import run_episode
from papf.pipeline.families import is_family

IDENTITY = ("scenario", "planner", "tracker", "vehicle", "seed")  # already among the parameters
ROW_HEAD = ("run_id", "cell_id", "cell_index", "replicate", "world_id", "spec_hash", "status", "error")
# Rough seconds per step, by tracker, and per run (building the stages and the row), to
# size chunks to about a second of work.
_STEP_COST = {"oracle": 4e-5, "ekf": 8e-4, "converted-kf": 8e-4, "ukf": 2e-3}
_RUN_COST = 5e-3
_TYPICAL_STEPS = 800
_CHUNK_SECONDS = 1.0
# A runs shard holds at most this many runs; finished runs wait in memory at most
# ``flush_seconds`` (default below) before they are written.
SHARD_RUNS = 500
SHARD_STEP_ROWS = 500_000
FLUSH_SECONDS = 5.0
LOCK_NAME = ".papf-lock"
MANIFEST = "manifest.json"


class SerialExecutor(Executor):
    """Runs each task at once, in this process (``--workers 0``, for debugging)."""

    def submit(self, fn, /, *args, **kwargs):
        future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as err:  # noqa: BLE001 - handed to the caller through the future
            future.set_exception(err)
        return future


class DirectoryBusy(ValueError):
    """Another runner holds the output directory."""


class GridInterrupted(Exception):
    """The runner was asked to stop (SIGTERM): what finished was written, the rest can be resumed."""


def run_seed(root_seed: int, scenario: str, replicate: int) -> np.random.SeedSequence:
    """The seed of one run: from the root seed, the scenario and the replicate only."""
    return np.random.SeedSequence(root_seed, spawn_key=(zlib.crc32(scenario.encode()), replicate))


def world_stream(root_seed: int, scenario: str, replicate: int) -> np.random.Generator:
    """The stream a scenario family draws a run's world from: from the root seed, the
    family with its parameters (its ``key``) and the replicate only, apart from the
    episode's own streams, so every planner and tracker of a replicate sees that world."""
    return np.random.default_rng(np.random.SeedSequence(root_seed, spawn_key=(zlib.crc32(scenario.encode()), replicate,
                                                                              WORLD_STREAM)))


WORLD_STREAM = 0x5CE0E  # a spawn-key entry no run seed has (theirs stop at the replicate)


def scenario_key(scenario) -> str:
    """What seeds a run's world: a named scenario's name, or a family with its parameters."""
    return scenario.key if is_family(scenario) else scenario.name


def world_id(root_seed: int, scenario: str, replicate: int) -> str:
    """The key of a run's world: the arguments of :func:`run_seed`. Every run with the
    same key (every planner, tracker, noise level ... of one replicate) sees the same true
    obstacles and the same noise streams, so they are one statistical unit, not several."""
    return f"{root_seed}:{scenario}:{replicate}"


@dataclass(frozen=True)
class RunTask:
    run_id: str
    cell: Cell
    replicate: int


def _row_head(task: RunTask, root_seed: int, spec_hash: str, status: str, error: str, stages=None) -> dict:
    """The columns every row starts with: identity, world, status, and the effective
    parameters of the stages built for it (the cell's spec values if they could not be built)."""
    if stages is None:
        try:
            stages = build_stages(task.cell)
        except ValueError:
            stages = None
    params = run_columns(task.cell, stages) if stages is not None else dict(task.cell.params)
    scenario = scenario_key(stages.scenario) if stages is not None else str(task.cell.get("scenario"))
    return {"run_id": task.run_id, "cell_id": task.cell.cell_id, "cell_index": task.cell.index,
            "replicate": task.replicate, "world_id": world_id(root_seed, scenario, task.replicate),
            "spec_hash": spec_hash, "status": status, "error": error, **params}


def run_one(task: RunTask, root_seed: int, keep_steps: bool, spec_hash: str = "", observer=None):
    """One run: (row, steps or None). A run that raises becomes a row with status "error".
    ``observer`` is handed to the episode (:func:`papf.pipeline.episode.run_episode`)."""
    start = time.perf_counter()
    steps = None
    try:
        stages = build_stages(task.cell)
    except ValueError as err:
        row = _row_head(task, root_seed, spec_hash, "error", f"{type(err).__name__}: {err}")
        row["wall_time_s"] = time.perf_counter() - start
        return row, None
    row = _row_head(task, root_seed, spec_hash, "ok", "", stages)
    try:
        key = scenario_key(stages.scenario)
        scenario = stages.scenario
        if is_family(scenario):  # this replicate's world
            scenario = scenario.draw(world_stream(root_seed, key, task.replicate))
        episode = run_episode(scenario, stages.planner, seed=run_seed(root_seed, key, task.replicate),
                              observer=observer, **stages.episode_arguments())
        row.update({k: v for k, v in episode.summary.items() if k not in IDENTITY})
        if keep_steps:
            steps = episode.steps.assign(run_id=task.run_id)
    except Exception as err:  # noqa: BLE001 - one failed run must not end the grid
        row["status"] = "error"
        row["error"] = f"{type(err).__name__}: {err}"
    row["wall_time_s"] = time.perf_counter() - start
    return row, steps


def run_chunk(tasks, root_seed, keep_steps, spec_hash=""):
    """A worker's unit of work: several runs, their rows and steps."""
    return [run_one(task, root_seed, keep_steps, spec_hash) for task in tasks]


def error_row(task: RunTask, root_seed: int, spec_hash: str, message: str) -> dict:
    """The row of a run that could not be carried out (its worker died)."""
    return {**_row_head(task, root_seed, spec_hash, "error", message), "wall_time_s": float("nan")}


def package_versions() -> dict:
    names = ("papf", "numpy", "scipy", "pandas", "filterpy", "numba", "pyarrow")
    versions = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


class DirectoryLock:
    """One runner per output directory: an exclusive POSIX lock (``lockf``) on
    ``DIR/.papf-lock``, a file that names the holder's pid, host and start time.

    The kernel releases the lock when its holder dies (SIGKILL included), so a lock left
    by a dead runner is taken over without a race; the file's contents only name the
    holder in the refusal. POSIX locks are not inherited by forked pool workers, so the
    lock ends with the runner. (Locks on network file systems depend on the server.)
    """

    def __init__(self, path: Path):
        self.path = path / LOCK_NAME
        self._fd = None

    def acquire(self) -> None:
        import fcntl

        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.read(fd, 4096).decode(errors="replace").strip()
            os.close(fd)
            try:
                info = json.loads(holder)
                who = f"pid {info['pid']} on {info['host']} since {info['started']}"
            except (ValueError, KeyError, TypeError):
                who = "another process"
            raise DirectoryBusy(f"{self.path.parent} is being written by another grid runner ({who}); "
                                "wait for it to finish or stop it, or choose another --out") from None
        info = {"pid": os.getpid(), "host": socket.gethostname(), "started": time.strftime("%Y-%m-%d %H:%M:%S")}
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps(info).encode())
        self._fd = fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing releases the lock
            self._fd = None


class GridDirectory:
    """The output directory of one grid: manifest, shards, and what is already done."""

    def __init__(self, path):
        self.path = Path(path)
        self.runs = self.path / "runs"
        self.steps = self.path / "steps"

    def read_manifest(self) -> dict | None:
        manifest = self.path / MANIFEST
        if not manifest.exists():
            return None
        try:
            content = json.loads(manifest.read_text())
        except (ValueError, UnicodeDecodeError):
            content = None
        if not isinstance(content, dict) or "spec_hash" not in content:
            raise ValueError(f"{manifest} is not a papf grid manifest (no spec_hash); "
                             "use --force to start the directory over")
        return content

    def _shard_hashes(self) -> set:
        hashes = set()
        shards = sorted(self.runs.glob("part-*.parquet"))
        for shard in shards[:1] + shards[-1:]:
            try:
                frame = pd.read_parquet(shard, columns=["spec_hash"])
            except (KeyError, ValueError, OSError):
                hashes.add(None)  # a shard of an older format, or not a papf shard
                continue
            hashes.update(frame["spec_hash"].unique())
        return hashes

    def prepare(self, spec: GridSpec, *, force: bool) -> None:
        if not force:
            old = self.read_manifest()
            if old is not None and old.get("spec_hash") != spec.spec_hash:
                raise ValueError(f"{self.path} holds a different grid (spec hash {old.get('spec_hash')} "
                                 f"!= {spec.spec_hash}); use --force to start it over")
            if old is None and self.runs.is_dir():
                foreign = self._shard_hashes() - {spec.spec_hash}
                if foreign:
                    raise ValueError(f"{self.path} has no manifest but holds runs of another grid "
                                     f"(spec hash {sorted(map(str, foreign))[0]}); use --force to start it over")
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
                   "cells": len(spec.cells), "versions": package_versions()}
        atomic_write(self.path / MANIFEST, json.dumps(content, indent=2, sort_keys=True, default=str).encode())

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
            write_parquet(pd.concat(steps, ignore_index=True), self.steps / f"part-{sequence:06d}.parquet")
        frame = pd.DataFrame(rows)
        for name, kind in (parameters or {}).items():
            values = frame[name] if name in frame else pd.Series([None] * len(frame), index=frame.index, dtype=object)
            # numbers as float64 in every shard (an integer column with a NaN in one shard only
            # would be int64 there and float64 elsewhere, and the shards would not read as one)
            frame[name] = pd.to_numeric(values).astype(float) if kind == "number" else \
                values.astype("str").where(values.notna())
        # one column order in every shard, whichever stage's row came first
        head = [c for c in ROW_HEAD if c in frame]
        named = [c for c in (parameters or {}) if c in frame and c not in head]
        frame = frame[head + named + [c for c in frame.columns if c not in head and c not in named]]
        write_parquet(frame, self.runs / f"part-{sequence:06d}.parquet")


@dataclass(frozen=True)
class GridReport:
    done: int
    failed: int
    skipped: int
    path: Path
    seconds: float = 0.0
    retried: int = 0

    def line(self) -> str:
        retried = f", {self.retried} retried after a worker died" if self.retried else ""
        return (f"runs: {self.done} done, {self.failed} failed, {self.skipped} skipped{retried} in "
                f"{self.seconds:.1f} s; tables in {self.path / 'runs'}")


def run_cost(cell: Cell) -> float:
    """Rough seconds of one run of ``cell``, from the tracker and the step limit."""
    steps = min(cell.get("run.max_steps") or _TYPICAL_STEPS, _TYPICAL_STEPS)
    return _RUN_COST + _STEP_COST.get(str(cell.get("tracker.name")), 1e-3) * steps


def _chunks(tasks):
    """Groups of consecutive tasks worth about a second of work (across cells)."""
    chunk, cost = [], 0.0
    for task in tasks:
        chunk.append(task)
        cost += run_cost(task.cell)
        if cost >= _CHUNK_SECONDS:
            yield chunk
            chunk, cost = [], 0.0
    if chunk:
        yield chunk


class _ShardWriter:
    """Holds finished runs and writes them as shards of at most ``SHARD_RUNS`` runs, at
    least every ``flush_seconds``."""

    def __init__(self, directory: GridDirectory, parameters: dict, flush_seconds: float):
        self.directory, self.parameters, self.flush_seconds = directory, parameters, flush_seconds
        self.sequence = directory.next_sequence()
        self.rows, self.steps, self.step_rows = [], [], 0
        self.last = time.monotonic()

    def add(self, results) -> None:
        for row, steps in results:
            self.rows.append(row)
            if steps is not None:
                self.steps.append(steps)
                self.step_rows += len(steps)
        if (len(self.rows) >= SHARD_RUNS or self.step_rows >= SHARD_STEP_ROWS
                or time.monotonic() - self.last >= self.flush_seconds):
            self.flush()

    def flush(self) -> None:
        if self.rows:
            self.directory.write(self.sequence, self.rows, self.steps, self.parameters)
            self.sequence += 1
        self.rows, self.steps, self.step_rows = [], [], 0
        self.last = time.monotonic()


def stop_executor(executor) -> None:
    """Shut an executor down now: cancel what has not started, and end the worker
    processes of a process pool (which would otherwise finish their runs unwatched)."""
    processes = list((getattr(executor, "_processes", None) or {}).values())
    manager = getattr(executor, "_executor_manager_thread", None)  # shutdown forgets it
    try:
        executor.shutdown(wait=False, cancel_futures=True)
    except TypeError:  # an executor without cancel_futures
        executor.shutdown(wait=False)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)
    # let the pool's manager thread finish closing its wake-up pipe: otherwise, at exit,
    # concurrent.futures may write to that pipe while the thread closes it (a traceback
    # on stderr after the grid has stopped cleanly)
    if manager is not None and manager.is_alive():
        manager.join(timeout=5)


def run_grid(spec: GridSpec, out, *, executor=None, force=False, retry_failed=False, progress=True,
             flush_seconds: float = FLUSH_SECONDS) -> GridReport:
    """Run every run of ``spec`` not yet in ``out``.

    ``executor`` is a ``concurrent.futures.Executor`` or a function that makes one (then a
    process pool whose worker was killed is replaced; default: this process). A chunk
    whose worker died is retried once run by run, then its runs become error rows; the
    grid goes on. The directory is locked for the whole run (:class:`DirectoryLock`).
    """
    directory = GridDirectory(out)
    directory.path.mkdir(parents=True, exist_ok=True)
    lock = DirectoryLock(directory.path)
    lock.acquire()
    make = executor if callable(executor) and not isinstance(executor, Executor) else None
    if executor is None:
        executor = SerialExecutor()
    elif make is not None:
        executor = make()
    try:
        return _run(spec, directory, executor, make, force, retry_failed, progress, flush_seconds)
    finally:
        lock.release()


def _run(spec, directory, executor, make, force, retry_failed, progress, flush_seconds):
    directory.prepare(spec, force=force)
    finished = directory.finished()
    keep = finished if not retry_failed else finished[finished["status"] == "ok"]
    skip = set(keep["run_id"])
    total = spec.runs

    def tasks():
        for cell in spec.cells:
            for r in range(spec.replicates):
                run_id = f"{cell.cell_id}-{r:04d}"
                if run_id not in skip:
                    yield RunTask(run_id, cell, r)

    pending_count = total - len(skip)  # the directory holds this grid's runs only (prepare)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=pending_count, unit="run", desc="grid", smoothing=0.1)
    writer = _ShardWriter(directory, spec.parameters, flush_seconds)
    done = failed = retried = 0
    started = time.perf_counter()
    queue = _chunks(tasks())
    retry_queue: list[tuple[list, int]] = []
    in_flight: dict = {}  # future -> (chunk, attempt)
    window = max(4, 4 * (getattr(executor, "_max_workers", None) or os.cpu_count() or 1))

    def submit(chunk, attempt):
        """Submit a chunk; False when the pool is broken (a worker died since the last wait),
        the chunk kept to be submitted again to the next pool (it never ran)."""
        try:
            in_flight[executor.submit(run_chunk, chunk, spec.seed, spec.steps, spec.spec_hash)] = (chunk, attempt)
        except BrokenProcessPool:
            retry_queue.append((chunk, attempt))
            return False
        return True

    try:
        while True:
            broken = False
            while len(in_flight) < window:
                if retry_queue:
                    item = retry_queue.pop()
                else:
                    chunk = next(queue, None)
                    if chunk is None:
                        break
                    item = (chunk, 0)
                if not submit(*item):
                    broken = True
                    break
            if not in_flight and not broken:
                break
            finished_now = wait(list(in_flight), return_when=FIRST_COMPLETED)[0] if in_flight else ()
            for future in finished_now:
                chunk, attempt = in_flight.pop(future)
                try:
                    results = future.result()
                except BaseException as err:  # noqa: BLE001 - the worker died, not the run
                    broken = broken or isinstance(err, BrokenProcessPool)
                    if attempt == 0:
                        retried += len(chunk)
                        retry_queue.extend(([task], 1) for task in chunk)
                        continue
                    message = f"{type(err).__name__}: the worker running it died twice ({err})"
                    results = [(error_row(task, spec.seed, spec.spec_hash, message), None) for task in chunk]
                writer.add(results)
                failed += sum(r["status"] != "ok" for r, _ in results)
                done += len(results)
                if bar is not None:
                    bar.update(len(results))
            if broken:
                # every future of a broken pool fails: collect them, then a new pool
                for future in list(in_flight):
                    chunk, attempt = in_flight.pop(future)
                    if attempt == 0:
                        retried += len(chunk)
                        retry_queue.extend(([task], 1) for task in chunk)
                    else:
                        retry_queue.append((chunk, attempt))  # not its fault: run it again
                if make is None:
                    raise RuntimeError("a worker process of the pool died and the pool cannot be replaced "
                                       "(pass a function that makes the executor)")
                stop_executor(executor)
                executor = make()
        writer.flush()
    except BaseException:
        writer.flush()  # what finished is kept: a rerun resumes after it
        stop_executor(executor)
        raise
    finally:
        if bar is not None:
            bar.close()
    if make is not None:
        stop_executor(executor)
    return GridReport(done - failed, failed, total - pending_count, directory.path,
                      time.perf_counter() - started, retried)


def load_results(path) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """(runs, steps) of a grid directory: one row per run (the latest attempt), in the
    grid's order (cell, then replicate); the per-step table, or None if not kept."""
    directory = GridDirectory(path)
    shards = sorted(directory.runs.glob("part-*.parquet"))
    if not shards:
        raise ValueError(f"no run tables in {directory.runs}")
    runs = pd.concat([pd.read_parquet(s) for s in shards], ignore_index=True)
    runs = runs.drop_duplicates("run_id", keep="last")
    if "cell_index" in runs:
        runs = runs.sort_values(["cell_index", "replicate"], kind="stable")
    runs = runs.reset_index(drop=True)
    steps = None
    step_shards = sorted(directory.steps.glob("part-*.parquet"))
    if step_shards:
        steps = pd.concat([pd.read_parquet(s) for s in step_shards], ignore_index=True)
        steps = steps[steps["run_id"].isin(set(runs["run_id"]))]
        # a retried run wrote its steps again: keep those of its latest attempt
        steps = steps.drop_duplicates(["run_id", "step"], keep="last").reset_index(drop=True)
    return runs, steps
