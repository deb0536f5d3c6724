"""From an episode's :class:`~papf.pipeline.recording.Recording` to its tables: the
truth–estimate pairing, the per-step table, the metrics and the outcome. Nothing here
runs inside the loop; the columns are those of :mod:`papf.pipeline.schema`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import linear_sum_assignment

from papf.pipeline import descriptors, metrics, schema


def pair_estimates(estimates, truth: np.ndarray) -> list[tuple[int, int, int]]:
    """(obstacle, estimate index, index among the confirmed) for each paired obstacle: the
    confirmed track assigned to it by least total distance (as tracking metrics such as
    OSPA pair estimates with truths), so that two tracks that swap obstacles are each
    scored against the obstacle they are at. The oracle's one estimate per obstacle, in
    order, is paired as given."""
    n = len(truth)
    confirmed = np.flatnonzero(estimates.confirmed)
    if len(estimates) == n == confirmed.size and np.array_equal(estimates.labels, np.arange(n)):
        return [(i, i, i) for i in range(n)]
    if confirmed.size and n:
        gap = np.hypot(*(truth[:, None, :] - estimates.means[confirmed][None, :, :]).transpose(2, 0, 1))
        rows, cols = linear_sum_assignment(gap)
        return [(int(i), int(confirmed[c]), int(c)) for i, c in zip(rows, cols)]
    return []


def union_risk(p) -> float:
    """p_any = 1 − Π(1 − p_i) of one step's probabilities."""
    return 1.0 - math.prod(1.0 - float(v) for v in p)


def paired_spans(rec) -> list[tuple[int, int, object, list]]:
    """(first step, end, estimates, :func:`pair_estimates`) of each span of steps over which
    the estimates did not change (the pairing is made at the span's first step)."""
    ends = [start for start, _ in rec.spans[1:]] + [rec.rows]
    return [(start, end, estimates, pair_estimates(estimates, rec.truth[start]))
            for (start, estimates), end in zip(rec.spans, ends)]


def tracking_metrics(rec, spans) -> dict:
    """OSPA and GOSPA (:func:`papf.pipeline.metrics.ospa`, ``gospa``) between the confirmed
    estimates and the truth, averaged over the steps after the first scan (every step
    without a sensor); ``track_breaks`` (:func:`papf.pipeline.metrics.track_breaks`); and
    ``false_tracks``, the confirmed tracks (distinct ids) that at some step were paired with
    no obstacle while their last detection was clutter (ground truth: a second track of a
    true obstacle is not false, nor is a track far from its obstacle; OSPA and GOSPA
    measure those)."""
    start = 0 if rec.first_scan is None else rec.first_scan
    ospa_sum = gospa_sum = 0.0
    paired_ids = np.full((rec.rows, rec.n), -1)
    false = set()
    for first, end, estimates, pairs in spans:
        confirmed = np.flatnonzero(estimates.confirmed)
        means = estimates.means[confirmed]
        ids = estimates.track_ids
        for i, j, _ in pairs:
            paired_ids[first:end, i] = ids[j]
        taken = {j for _, j, _ in pairs}
        labels = estimates.labels
        false.update(int(ids[j]) for j in confirmed if j not in taken and labels[j] < 0)
        truth = rec.truth[first:end]
        lo = max(first, start)
        if lo >= end:
            continue
        if np.all(truth == truth[0]):  # a static world: one distance for the whole span
            ospa, gospa = metrics.ospa_and_gospa(truth[0], means)
            ospa_sum += (end - lo) * ospa
            gospa_sum += (end - lo) * gospa
        else:
            for k in range(lo, end):
                ospa, gospa = metrics.ospa_and_gospa(rec.truth[k], means)
                ospa_sum += ospa
                gospa_sum += gospa
    count = rec.rows - start
    return {"ospa_m": ospa_sum / count if count > 0 else float("nan"),
            "gospa_m": gospa_sum / count if count > 0 else float("nan"),
            "track_breaks": metrics.track_breaks(paired_ids), "false_tracks": len(false)}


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


def step_arrays(rec, spans=None) -> StepArrays:
    """:class:`StepArrays` of a recording."""
    rows, n = rec.rows, rec.n
    est = np.full((rows, n, 2), np.nan)
    est_cov = np.full((rows, n, 2, 2), np.nan)
    p = np.full((rows, n), np.nan)
    tracks = np.zeros(rows, int)
    p_any = np.zeros(rows)
    for start, end, estimates, pairs in paired_spans(rec) if spans is None else spans:
        tracks[start:end] = int(np.count_nonzero(estimates.confirmed))
        # a span's steps hand the planner the same estimates, so their p_i stack
        block = np.array(rec.p[start:end], float).reshape(end - start, -1)
        for i, j, c in pairs:
            est[start:end, i] = estimates.means[j]
            est_cov[start:end, i] = estimates.covs[j]
            p[start:end, i] = block[:, c]
        keep = np.ones(end - start)  # union_risk of each step: Π(1 − p_i) in the same order
        for c in range(block.shape[1]):
            keep *= 1.0 - block[:, c]
        p_any[start:end] = 1.0 - keep
    return StepArrays(est, est_cov, p, tracks, p_any)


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
