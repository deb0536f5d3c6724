"""From an episode's :class:`~papf.pipeline.recording.Recording` to its tables: the
truth–estimate pairing, the per-step table, the metrics and the outcome. Nothing here
runs inside the loop; the columns are those of :mod:`papf.pipeline.schema`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from papf.pipeline import descriptors, metrics, schema
from papf.pipeline.spans import PackedSpans, pack, step_fill, tracking_sums


def paired_spans(rec) -> PackedSpans:
    """The spans of steps over which the estimates did not change, each paired at its
    first step: each obstacle with the confirmed track assigned to it by least total
    distance (the oracle's estimates as given); a sequence of (first step, end, estimates,
    pairs), pairs as (obstacle, estimate index, index among the confirmed), its arrays
    packed for the compiled loops of :mod:`papf.pipeline.spans`."""
    return pack(rec)


def tracking_metrics(rec, paired: PackedSpans) -> dict:
    """OSPA and GOSPA (:func:`papf.pipeline.metrics.ospa`, ``gospa``) between the confirmed
    estimates and the truth, averaged over the steps after the first scan (every step
    without a sensor); ``track_breaks`` (:func:`papf.pipeline.metrics.track_breaks`); and
    ``false_tracks``, the confirmed tracks (distinct ids) that at some step were paired with
    no obstacle while their last detection was clutter (ground truth: a second track of a
    true obstacle is not false, nor is a track far from its obstacle; OSPA and GOSPA
    measure those). ``paired`` as made by :func:`paired_spans`; the loop over its spans is
    compiled (:func:`papf.pipeline.spans.tracking_sums`)."""
    start = 0 if rec.first_scan is None else rec.first_scan
    p = paired
    ospa_sum, gospa_sum, rows, false = tracking_sums(
        np.ascontiguousarray(rec.truth[:rec.rows]), p.starts, p.ends, p.offsets, p.means, p.confirmed, p.labels,
        p.pair_j, start, float(metrics.OSPA_CUTOFF), int(metrics.OSPA_ORDER))
    paired_ids = np.where(rows >= 0, p.ids[np.maximum(rows, 0)] if len(p.ids) else -1, -1)
    count = rec.rows - start
    return {"ospa_m": ospa_sum / count if count > 0 else float("nan"),
            "gospa_m": gospa_sum / count if count > 0 else float("nan"),
            "track_breaks": metrics.track_breaks(paired_ids), "false_tracks": int(np.unique(p.ids[false]).size)}


@dataclass(frozen=True)
class StepArrays:
    """The estimates as the per-step table pairs them with the true obstacles: the paired
    estimate's mean (rows, n, 2) and covariance (rows, n, 2, 2) and its p_i (rows, n), NaN
    where no confirmed track follows the obstacle; the confirmed tracks and p_any per step."""

    est: np.ndarray
    est_cov: np.ndarray
    p: np.ndarray
    tracks: np.ndarray
    p_any: np.ndarray


def step_arrays(rec, paired: PackedSpans | None = None) -> StepArrays:
    """:class:`StepArrays` of a recording (``paired`` as made by :func:`paired_spans`);
    p_any = 1 − Π(1 − p_i) of each step's probabilities, taken in the estimates' order."""
    p = paired_spans(rec) if paired is None else paired
    rows = rec.rows
    step_p = [np.asarray(v, float).reshape(-1) for v in rec.p[:rows]]
    p_offsets = np.zeros(rows + 1, np.int64)
    np.cumsum([v.size for v in step_p], out=p_offsets[1:])
    p_flat = np.concatenate(step_p) if step_p else np.zeros(0)
    est, est_cov, p_i, tracks, p_any = step_fill(p.starts, p.ends, p.offsets, p.means, p.covs, p.confirmed,
                                                 p.pair_j, p.pair_c, p_flat, p_offsets, rows, rec.n)
    return StepArrays(est, est_cov, p_i, tracks, p_any)


def steps_table(rec, spans=None, arrays: StepArrays | None = None) -> pd.DataFrame:
    """The per-step table (:data:`papf.pipeline.schema.STEP_COLUMNS`) of a recording."""
    rows, n = rec.rows, rec.n
    a = step_arrays(rec, spans) if arrays is None else arrays
    est, est_cov, p = a.est, a.est_cov, a.p
    columns = {"step": np.arange(rows), "t": rec.t[:rows], "x": rec.xy[:rows, 0], "y": rec.xy[:rows, 1],
               "heading": rec.heading[:rows], "heading_command": rec.command[:rows]}
    for i in range(n):
        columns[f"p_{i + 1}"] = p[:, i]
    columns["p_any"] = a.p_any
    columns["force_x"], columns["force_y"] = rec.force[:rows, 0], rec.force[:rows, 1]
    columns["tracks"] = a.tracks
    columns["detections"] = rec.detections[:rows]
    for i in range(n):
        s = i + 1
        columns[f"truth_x_{s}"], columns[f"truth_y_{s}"] = rec.truth[:rows, i, 0], rec.truth[:rows, i, 1]
        columns[f"est_x_{s}"], columns[f"est_y_{s}"] = est[:, i, 0], est[:, i, 1]
        columns[f"est_sxx_{s}"] = est_cov[:, i, 0, 0]
        columns[f"est_sxy_{s}"] = est_cov[:, i, 0, 1]
        columns[f"est_syy_{s}"] = est_cov[:, i, 1, 1]
    return pd.DataFrame(columns)


def summary(rec, scenario, *, names: dict, seed, rules, tracker_report: dict, spans=None,
            arrays: StepArrays | None = None) -> dict:
    """The runs-table row (:data:`papf.pipeline.schema.RUN_COLUMNS`) of a recording:
    ``names`` the planner, tracker and vehicle names, ``tracker_report`` what the tracker's
    ``diagnostics()`` gave (a column it does not give takes its declared ``absent``
    value); ``spans`` and ``arrays`` as made by :func:`paired_spans` and
    :func:`step_arrays` when the caller has them."""
    dt, k = rec.dt, rec.rows - 1
    spans = paired_spans(rec) if spans is None else spans
    arrays = step_arrays(rec, spans) if arrays is None else arrays
    goal = np.asarray(scenario.goal, float)
    state = rec.final_state
    xy = rec.xy[:rec.rows]
    command = rec.command[:rec.rows]
    goal_distance = np.hypot(xy[:, 0] - goal[0], xy[:, 1] - goal[1])
    outcome = rules.classify(reached=rec.reached, collided=rec.collided, goal_distance=goal_distance,
                             command=command, dt=dt)
    row = {
        "scenario": scenario.name,
        "planner": names["planner"],
        "tracker": names["tracker"],
        "vehicle": names["vehicle"],
        "seed": seed_label(seed),
        "outcome": outcome,
        "collided": outcome == "collided",
        "steps": int(k),
        "time_to_goal_s": float(k * dt) if rec.reached else float("nan"),
        "final_distance_m": float(math.hypot(state.x - goal[0], state.y - goal[1])),
    }
    truth = rec.truth[:rec.rows]
    row.update(metrics.episode_metrics(xy, command, arrays.p_any, truth, arrays.est - truth, arrays.est_cov, dt,
                                       scenario.danger_radius, rec.first_scan))
    row.update(tracking_metrics(rec, spans))
    row.update(metrics.safety_metrics(row["min_clearance_m"], scenario))
    row["spl"] = metrics.spl(rec.reached, row["path_length_m"], scenario.start, scenario.goal)
    # the path cannot depend on the drawn world when the planner saw no measurement and drew
    # no random number: every replicate then drives it, and its prior risk is the cell's rate
    row["deterministic_path"] = bool(rec.deterministic)
    row.update(metrics.prior_path_risk(xy, scenario) if rec.deterministic else metrics.NO_PRIOR_RISK)
    row.update(descriptors.cached_world_descriptors(scenario.start, scenario.goal, rec.truth[0],
                                                    scenario.danger_radius, scenario.collision_radius))
    row["spl_safe"] = metrics.spl(rec.reached, row["path_length_m"], scenario.start, scenario.goal,
                                  reference=row["shortest_safe_path_m"])
    for column in schema.TRACKER_COLUMNS:
        row[column.name] = tracker_report.get(column.name, column.absent)
    return {name: row[name] for name in schema.run_names()}


def seed_label(seed):
    """The runs table's ``seed``: an int seed as given, a SeedSequence's entropy, −1 for a Generator."""
    if isinstance(seed, (int, np.integer)):
        return int(seed)
    if isinstance(seed, np.random.SeedSequence):
        return int(seed.entropy) if isinstance(seed.entropy, int) else str(seed.entropy)
    return -1
