"""An episode's spans (the steps over which the estimates did not change) packed into flat
arrays, and the evaluation's loops over them compiled.

A tracked episode hands the planner new estimates at every scan, so its recording holds
one span a step; the pairing of tracks with obstacles, the per-step arrays and the
tracking metrics then loop over about a thousand spans, each a few NumPy calls on a
handful of numbers. Here the estimates of every span are concatenated once (:func:`pack`)
and the loops run compiled over them, with the least-cost assignment of
:mod:`papf.pipeline.assignment` (SciPy's, tie for tie). :mod:`papf.pipeline.evaluation`
keeps the definitions; tests/test_evaluation_spans.py compares the two.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from papf.pipeline.assignment import least_cost_assignment
from papf.pipeline.metrics import ospa_gospa_kernel


@dataclass(frozen=True)
class PackedSpans:
    """The spans of a recording: ``starts``/``ends`` (S,) their steps; ``offsets`` (S + 1,)
    each span's rows in the flat estimate arrays ``means`` (M, 2), ``covs`` (M, 2, 2),
    ``confirmed``, ``ids`` and ``labels`` (M,); ``pair_j`` (S, n) the paired estimate of each
    obstacle (row within its span, −1 none) and ``pair_c`` its index among the span's
    confirmed estimates; ``estimates`` the EstimateSets themselves."""

    starts: np.ndarray
    ends: np.ndarray
    offsets: np.ndarray
    means: np.ndarray
    covs: np.ndarray
    confirmed: np.ndarray
    ids: np.ndarray
    labels: np.ndarray
    pair_j: np.ndarray
    pair_c: np.ndarray
    estimates: list

    def pairs(self, s: int) -> list[tuple[int, int, int]]:
        """Span s's (obstacle, estimate index, index among the confirmed), obstacles in order."""
        return [(i, j, c) for i, (j, c) in enumerate(zip(self.pair_j[s].tolist(), self.pair_c[s].tolist())) if j >= 0]

    def __len__(self) -> int:
        return len(self.estimates)

    def __getitem__(self, s: int):
        """Span s as (first step, end, estimates, pairs)."""
        if not -len(self) <= s < len(self):
            raise IndexError(f"span {s} of {len(self)}")
        s %= len(self)
        return int(self.starts[s]), int(self.ends[s]), self.estimates[s], self.pairs(s)

    def __iter__(self):
        return (self[s] for s in range(len(self)))


def pack(rec) -> PackedSpans:
    """The recording's spans, each paired at its first step (:func:`_pairs`)."""
    starts = np.array([start for start, _ in rec.spans], np.int64)
    ends = np.append(starts[1:], rec.rows).astype(np.int64)
    estimates = [e for _, e in rec.spans]
    counts = np.array([len(e) for e in estimates], np.int64)
    offsets = np.zeros(len(estimates) + 1, np.int64)
    np.cumsum(counts, out=offsets[1:])

    def flat(name, shape, dtype):
        parts = [getattr(e, name) for e in estimates]
        return np.concatenate(parts).astype(dtype, copy=False).reshape(shape) if parts else np.zeros(shape, dtype)

    means = flat("means", (-1, 2), float)
    covs = flat("covs", (-1, 2, 2), float)
    confirmed = flat("confirmed", (-1,), np.bool_)
    ids = flat("track_ids", (-1,), np.int64)
    labels = flat("labels", (-1,), np.int64)
    truth = np.ascontiguousarray(rec.truth[starts] if len(starts) else np.zeros((0, rec.n, 2)))
    pair_j, pair_c = _pairs(truth, offsets, means, confirmed, labels)
    return PackedSpans(starts, ends, offsets, means, covs, confirmed, ids, labels, pair_j, pair_c, estimates)


@numba.njit(cache=True)
def _confirmed_rows(confirmed, lo, hi):
    """(rows, k): the first k entries of ``rows`` are the span's confirmed estimates, as rows
    within the span [lo, hi) of the flat arrays."""
    rows = np.empty(hi - lo, np.int64)
    k = 0
    for j in range(hi - lo):
        if confirmed[lo + j]:
            rows[k] = j
            k += 1
    return rows, k


@numba.njit(cache=True)
def _pairs(truth, offsets, means, confirmed, labels):
    """pair_j, pair_c of every span: each obstacle's confirmed track, assigned by least total
    distance from the span's first-step truth (S, n, 2) to its confirmed means (as tracking
    metrics such as OSPA pair estimates with truths), so that two tracks that swap
    obstacles are each scored against the obstacle they are at; the oracle's one estimate
    per obstacle, in order, is paired as given."""
    S, n = truth.shape[0], truth.shape[1]
    pair_j = np.full((S, n), -1, np.int64)
    pair_c = np.full((S, n), -1, np.int64)
    for s in range(S):
        lo, hi = offsets[s], offsets[s + 1]
        conf, k = _confirmed_rows(confirmed, lo, hi)
        if hi - lo == n and k == n:
            identity = True
            for i in range(n):
                if labels[lo + i] != i:
                    identity = False
            if identity:
                for i in range(n):
                    pair_j[s, i] = i
                    pair_c[s, i] = i
                continue
        if k == 0 or n == 0:
            continue
        gap = np.empty((n, k))
        for i in range(n):
            for c in range(k):
                gap[i, c] = np.hypot(truth[s, i, 0] - means[lo + conf[c], 0], truth[s, i, 1] - means[lo + conf[c], 1])
        rows, cols = least_cost_assignment(gap)
        for q in range(rows.shape[0]):
            pair_j[s, rows[q]] = conf[cols[q]]
            pair_c[s, rows[q]] = cols[q]
    return pair_j, pair_c


@numba.njit(cache=True)
def step_fill(starts, ends, offsets, means, covs, confirmed, pair_j, pair_c, p_flat, p_offsets, rows, n):
    """The per-step arrays of :class:`papf.pipeline.evaluation.StepArrays`: each paired
    estimate's mean, covariance and p_i (the planner's p of the span's confirmed estimates,
    ``p_flat`` with ``p_offsets`` (rows + 1,)), the confirmed count, and p_any = 1 − Π(1 − p_c)
    over the step's p in their order."""
    est = np.full((rows, n, 2), np.nan)
    est_cov = np.full((rows, n, 2, 2), np.nan)
    p = np.full((rows, n), np.nan)
    tracks = np.zeros(rows, np.int64)
    p_any = np.zeros(rows)
    for s in range(starts.shape[0]):
        lo, hi = offsets[s], offsets[s + 1]
        count = 0
        for j in range(lo, hi):
            if confirmed[j]:
                count += 1
        for k in range(starts[s], ends[s]):
            tracks[k] = count
            base, width = p_offsets[k], p_offsets[k + 1] - p_offsets[k]
            for i in range(n):
                j = pair_j[s, i]
                if j >= 0:
                    est[k, i, 0], est[k, i, 1] = means[lo + j, 0], means[lo + j, 1]
                    for a in range(2):
                        for b in range(2):
                            est_cov[k, i, a, b] = covs[lo + j, a, b]
                    p[k, i] = p_flat[base + pair_c[s, i]]
            keep = 1.0
            for c in range(width):
                keep *= 1.0 - p_flat[base + c]
            p_any[k] = 1.0 - keep
    return est, est_cov, p, tracks, p_any


@numba.njit(cache=True)
def tracking_sums(truth, starts, ends, offsets, means, confirmed, labels, pair_j, first_step, c, order):
    """For :func:`papf.pipeline.evaluation.tracking_metrics`: the sums of OSPA and GOSPA
    (:func:`papf.pipeline.metrics.ospa_gospa_kernel`) over the steps from ``first_step``
    (one value for a span whose truth does not move),
    the id row of each obstacle's paired track per step (as indices into the flat arrays,
    −1 none), and which estimates were confirmed, paired with no obstacle and last
    detected from clutter."""
    rows, n = truth.shape[0], truth.shape[1]
    ospa_sum = gospa_sum = 0.0
    paired = np.full((rows, n), -1, np.int64)
    false = np.zeros(means.shape[0], np.bool_)
    for s in range(starts.shape[0]):
        first, end = starts[s], ends[s]
        lo, hi = offsets[s], offsets[s + 1]
        conf, k = _confirmed_rows(confirmed, lo, hi)
        taken = np.zeros(hi - lo, np.bool_)
        for i in range(n):
            j = pair_j[s, i]
            if j >= 0:
                taken[j] = True
                for step in range(first, end):
                    paired[step, i] = lo + j
        for q in range(k):
            if not taken[conf[q]] and labels[lo + conf[q]] < 0:
                false[lo + conf[q]] = True
        start = max(first, first_step)
        if start >= end:
            continue
        static = True
        for step in range(first + 1, end):
            for i in range(n):
                if truth[step, i, 0] != truth[first, i, 0] or truth[step, i, 1] != truth[first, i, 1]:
                    static = False
        if static:
            ospa, gospa = ospa_gospa_kernel(truth[first], means[lo + conf[:k]], c, order)
            ospa_sum += (end - start) * ospa
            gospa_sum += (end - start) * gospa
        else:
            for step in range(start, end):
                ospa, gospa = ospa_gospa_kernel(truth[step], means[lo + conf[:k]], c, order)
                ospa_sum += ospa
                gospa_sum += gospa
    return ospa_sum, gospa_sum, paired, false
