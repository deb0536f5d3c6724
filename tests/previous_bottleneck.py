"""The least-risk route's bottleneck search of ``papf.planning.lattice`` before it took the
nodes reached at the same level in A*'s order (the heap keyed by the level alone), kept as
the benchmark's peer for that change (``benchmarks/planner_steps.py``): the same level, so
the same routes, found by flooding the lattice at the bottleneck's level."""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning.lattice import MOVES, _pop, _push, _upper
from papf.planning.point_risk import node_risk


@numba.njit(cache=True)
def level_only_bottleneck(gi, gj, here, lazy, flags):
    """``papf.planning.lattice._lazy_bottleneck`` with the heap keyed by the level alone."""
    xs, ys, means, covs, radius, reach, _, _, si, sj, escape2, risk, _, _ = lazy
    nx, ny = risk.shape
    n = nx * ny
    # A lower bound on the result, below which no node's risk matters (a level below it
    # is as good as it): every path leaves the start's escape disk through the ring of the
    # three nodes beyond it (a move spans less than three), so the result is at least the
    # least risk on that ring when the goal lies beyond it, and at least the goal's risk.
    least = -np.inf
    outer = (math.sqrt(escape2) + 3.0) ** 2
    if (gi - si) ** 2 + (gj - sj) ** 2 > outer:
        ring = np.inf
        span = int(math.sqrt(outer)) + 1
        for a in range(max(0, si - span), min(nx, si + span + 1)):
            for b in range(max(0, sj - span), min(ny, sj + span + 1)):
                q = (a - si) * (a - si) + (b - sj) * (b - sj)
                if escape2 < q <= outer:
                    r = risk[a, b]
                    if r != r:
                        r = node_risk(xs[a], ys[b], means, covs, radius, reach, flags, True)
                        risk[a, b] = r
                    ring = min(ring, r)
        r = risk[gi, gj]
        if r != r:
            r = node_risk(xs[gi], ys[gj], means, covs, radius, reach, flags, True)
            risk[gi, gj] = r
        least = max(ring, r)
        if flags[0]:
            return np.nan
    level = np.full(n, np.inf)
    done = np.zeros(n, np.bool_)
    heap_f, heap_n = np.empty(16 * n + 1), np.empty(16 * n + 1, np.int64)
    start, goal = si * ny + sj, gi * ny + gj
    level[start] = -np.inf
    size = _push(heap_f, heap_n, 0, -np.inf, start)
    while size > 0:
        node, size = _pop(heap_f, heap_n, size)
        if done[node]:
            continue
        done[node] = True
        if node == goal:
            return level[goal]
        i, j = node // ny, node % ny
        reached = max(level[node], least)
        for m in range(MOVES.shape[0]):
            a, b = i + MOVES[m, 0], j + MOVES[m, 1]
            if not (0 <= a < nx and 0 <= b < ny):
                continue
            other = a * ny + b
            if done[other]:
                continue
            near = (a - si) * (a - si) + (b - sj) * (b - sj) <= escape2
            r = risk[a, b]
            c = reached
            if r != r:
                u = _upper(a, b, lazy)
                if not ((near and u <= here) or u <= reached):
                    r = node_risk(xs[a], ys[b], means, covs, radius, reach, flags, True)
                    if flags[0]:
                        return np.nan
                    risk[a, b] = r
            if r == r and not (near and r <= here):
                c = max(reached, r)
            if c < level[other]:
                level[other] = c
                size = _push(heap_f, heap_n, size, c, other)
    return np.inf

