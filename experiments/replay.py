"""Replaying one run of a grid: the same run again from the grid's manifest and its row
(same seed, same parameters), checked against the stored row, and drawn as an animation.

``papf replay DIR RUN_ID --out FILE`` is the command; :func:`replay` the function under it.
"""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from papf.experiments.runner import MANIFEST, RunTask, load_results, run_one, scenario_key, world_stream
from papf.experiments.spec import build_stages, parse_spec
from papf.pipeline.families import is_family
from papf.tracking.measurements import polar_to_cartesian

# columns a replay does not compare: how long it took, and the identity of the spec file
UNCOMPARED = ("wall_time_s", "spec_hash")


@dataclass
class Frames:
    """What an observer of the episode keeps per step, for drawing."""

    position: list = field(default_factory=list)
    truth: list = field(default_factory=list)
    means: list = field(default_factory=list)
    covs: list = field(default_factory=list)
    confirmed: list = field(default_factory=list)
    detections: list = field(default_factory=list)  # (m, 2) world positions of detections of an obstacle
    clutter: list = field(default_factory=list)  # (m, 2) of the false ones

    def __call__(self, k, state, estimates, scan, truth):
        self.position.append((state.x, state.y))
        self.truth.append(np.array(truth, float).reshape(-1, 2))
        self.means.append(np.array(estimates.means, float))
        self.covs.append(np.array(estimates.covs, float))
        self.confirmed.append(np.array(estimates.confirmed, bool))
        if scan is None or not len(scan.z):
            empty = np.zeros((0, 2))
            self.detections.append(empty)
            self.clutter.append(empty)
        else:
            points = polar_to_cartesian(scan.z, scan.pose)
            real = np.asarray(scan.origin) >= 0
            self.detections.append(points[real])
            self.clutter.append(points[~real])


@dataclass(frozen=True)
class Replay:
    """A replayed run: its stored row, the row replayed, its steps table, its frames, and
    the danger radius it was scored with."""

    stored: dict
    row: dict
    steps: pd.DataFrame
    frames: Frames
    danger_radius: float
    goal: tuple


def canonical(value) -> str:
    """A table value as text, to 10 significant digits (a row written to a shard turns its
    integers into float64; a comparison of rows must not depend on that), NaN as "nan"."""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "nan"
    if isinstance(value, (int, float, np.integer, np.floating)):
        return f"{float(value):.10g}"
    return str(value)


def _same(a, b) -> bool:
    """Two table values equal as the golden rows compare them (:func:`canonical`)."""
    return canonical(a) == canonical(b)


def find_run(directory, run_id: str):
    """(spec, stored row) of ``run_id`` in the grid at ``directory``; a ValueError naming a
    directory without a manifest or a run id not in the grid."""
    directory = Path(directory)
    manifest = directory / MANIFEST
    if not manifest.is_file():
        raise ValueError(f"{directory} is not a grid directory: no {MANIFEST}")
    try:
        content = json.loads(manifest.read_text())
        spec = parse_spec(content["spec"])
    except (ValueError, KeyError, TypeError) as err:
        raise ValueError(f"{manifest} is not a papf grid manifest: {err}") from None
    runs, _ = load_results(directory)
    match = runs[runs["run_id"] == run_id]
    if match.empty:
        near = ", ".join(runs["run_id"].head(3))
        raise ValueError(f"run {run_id!r} is not in the grid at {directory} ({len(runs)} runs, e.g. {near}; "
                         f"papf grid runs {directory} lists them)")
    return spec, match.iloc[0].to_dict()


def replay(directory, run_id: str) -> Replay:
    """Run ``run_id`` of the grid at ``directory`` again and check its row against the stored
    one: a ValueError names the columns that differ."""
    spec, stored = find_run(directory, run_id)
    cell = next((c for c in spec.cells if c.cell_id == stored["cell_id"]), None)
    if cell is None:
        raise ValueError(f"run {run_id!r}: its cell {stored['cell_id']} is not in the grid's spec")
    frames = Frames()
    row, steps = run_one(RunTask(run_id, cell, int(stored["replicate"])), spec.seed, True, spec.spec_hash,
                         observer=frames)
    if row["status"] != stored["status"] or row["status"] != "ok":
        raise ValueError(f"run {run_id!r}: stored status {stored['status']!r} ({stored.get('error') or 'no error'}), "
                         f"replayed {row['status']!r} ({row.get('error') or 'no error'})")
    differ = sorted(k for k in set(row) | set(stored)
                    if k not in UNCOMPARED and not _same(row.get(k, float("nan")), stored.get(k, float("nan"))))
    if differ:
        shown = "; ".join(f"{k}: stored {stored.get(k)!r}, replayed {row.get(k)!r}" for k in differ[:5])
        raise ValueError(f"run {run_id!r} did not replay to its stored row: {len(differ)} column(s) differ "
                         f"({', '.join(differ)}). {shown}")
    scenario = build_stages(cell).scenario
    if is_family(scenario):  # the replicate's world, as the runner drew it
        scenario = scenario.draw(world_stream(spec.seed, scenario_key(scenario), int(stored["replicate"])))
    return Replay(stored, row, steps, frames, float(scenario.danger_radius), tuple(scenario.goal))


def check_output(path) -> Path:
    """The animation's path, proven writable before any work (a ValueError naming it)."""
    path = Path(path)
    if path.suffix.lower() not in (".gif", ".mp4", ".html", ".png"):
        raise ValueError(f"output {str(path)!r}: give a .gif, .mp4, .html or (with --frame) .png file")
    if path.suffix.lower() == ".mp4" and shutil.which("ffmpeg") is None:
        raise ValueError(f"output {str(path)!r}: MP4 needs ffmpeg, which is not installed; write a .gif or .html")
    try:
        with open(path, "ab"):
            pass
    except OSError as err:
        raise ValueError(f"cannot write {str(path)!r}: {err.strerror or err}") from None
    return path


def _ellipse(mean, cov, scale=2.0, points=40):
    w, v = np.linalg.eigh(cov)
    t = np.linspace(0, 2 * np.pi, points)
    circle = np.stack([np.cos(t), np.sin(t)])
    return (mean[:, None] + v @ (scale * np.sqrt(np.maximum(w, 0.0))[:, None] * circle)).T


def draw(result: Replay, out, *, every: int = 5, frame: int | None = None, progress: bool = True) -> int:
    """Draw the replay to ``out``: one PNG of step ``frame``, or an animation of every
    ``every``-th step (GIF through Pillow, MP4 through ffmpeg, HTML with the frames
    inline). Returns the number of frames written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    out = Path(out)
    f, steps = result.frames, result.steps
    n = len(f.position)
    if frame is not None and not 0 <= frame < n:
        raise ValueError(f"--frame {frame}: the run has steps 0 to {n - 1}")
    path = np.array(f.position)
    everything = np.vstack([path, np.vstack(f.truth) if any(len(t) for t in f.truth) else path, [result.goal]])
    lo, hi = everything.min(axis=0) - result.danger_radius - 1, everything.max(axis=0) + result.danger_radius + 1
    clearance = np.array([np.min(np.hypot(*(tr - p).T)) if len(tr) else np.nan for tr, p in zip(f.truth, path)])
    fig = plt.figure(figsize=(11, 5.5))
    world = fig.add_axes([0.05, 0.1, 0.55, 0.82])
    risk = fig.add_axes([0.68, 0.57, 0.3, 0.35])
    clear = fig.add_axes([0.68, 0.1, 0.3, 0.35])
    t = steps["t"].to_numpy()
    risk.plot(t, steps["p_any"].to_numpy(), color="tab:red")
    risk.set_ylabel("p_any")
    risk.set_ylim(-0.02, 1.02)
    clear.plot(t, clearance, color="tab:blue")
    clear.axhline(result.danger_radius, color="k", lw=0.8, ls="--")
    clear.set_ylabel("clearance [m]")
    clear.set_xlabel("t [s]")
    cursors = [risk.axvline(0, color="k", lw=0.8), clear.axvline(0, color="k", lw=0.8)]
    from matplotlib.lines import Line2D

    legend = [Line2D([], [], color="tab:blue", marker="o", label="vehicle"),
              Line2D([], [], color="tab:blue", ls="--", label="danger circle R_s"),
              Line2D([], [], color="k", marker="s", ls="", label="true obstacle"),
              Line2D([], [], color="tab:green", label="confirmed track (2σ)"),
              Line2D([], [], color="tab:olive", ls=":", label="tentative track"),
              Line2D([], [], color="tab:purple", marker=".", ls="", label="detection"),
              Line2D([], [], color="grey", marker="x", ls="", label="clutter")]

    def paint(k):
        world.clear()
        world.set_xlim(lo[0], hi[0])
        world.set_ylim(lo[1], hi[1])
        world.set_aspect("equal")
        world.plot(*path[: k + 1].T, color="tab:blue", lw=1.2)
        world.plot(*result.goal, marker="*", color="gold", ms=14, mec="k")
        world.add_patch(plt.Circle(path[k], result.danger_radius, fill=False, color="tab:blue", ls="--", lw=0.8))
        world.plot(*path[k], marker="o", color="tab:blue")
        for truth in f.truth[k]:
            world.plot(*truth, marker="s", color="k", ms=6)
        for mean, cov, confirmed in zip(f.means[k], f.covs[k], f.confirmed[k]):
            ring = _ellipse(mean, cov)
            world.plot(*ring.T, color="tab:green" if confirmed else "tab:olive", lw=1.2 if confirmed else 0.8,
                       ls="-" if confirmed else ":")
            if confirmed:
                world.plot(*mean, marker="+", color="tab:green")
        if len(f.detections[k]):
            world.plot(*f.detections[k].T, ".", color="tab:purple", ms=5)
        if len(f.clutter[k]):
            world.plot(*f.clutter[k].T, "x", color="grey", ms=5)
        world.legend(handles=legend, loc="upper left", fontsize=7, framealpha=0.8)
        world.set_title(f"{result.row.get('run_id')}  {result.row.get('planner.name')} / {result.row.get('tracker.name')}"
                        f"  t = {t[k]:.1f} s  ({result.row.get('outcome')})", fontsize=9)
        for c in cursors:
            c.set_xdata([t[k], t[k]])
        return []

    if frame is not None:
        paint(frame)
        fig.savefig(out, dpi=90)
        plt.close(fig)
        return 1
    picked = list(range(0, n, max(1, int(every))))
    if picked[-1] != n - 1:
        picked.append(n - 1)
    animation = FuncAnimation(fig, paint, frames=picked, blit=False)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(picked), desc="frames", unit="frame")
    callback = (lambda i, total: bar.update(1)) if bar is not None else None
    try:
        if out.suffix.lower() == ".html":
            html = animation.to_jshtml(fps=10)
            out.write_text(html)
            if bar is not None:
                bar.update(len(picked) - bar.n)
        else:
            writer = PillowWriter(fps=10) if out.suffix.lower() == ".gif" else FFMpegWriter(fps=10)
            animation.save(out, writer=writer, dpi=80, progress_callback=callback)
    finally:
        if bar is not None:
            bar.close()
        plt.close(fig)
    return len(picked)
