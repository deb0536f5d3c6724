"""The least-risk route's bottleneck search of ``papf.planning.lattice`` before it took the
nodes reached at the same level in A*'s order (the heap keyed by the level alone), kept as
the benchmark's peer for that change (``benchmarks/planner_steps.py``): the same level, so
the same routes, found by flooding the lattice at the bottleneck's level. Its lower bound
and its step to a neighbour are the lattice module's own."""

from __future__ import annotations

import numba
import numpy as np

from papf.planning.lattice import MOVES, _least_level, _level_at, _pop, _push


@numba.njit(cache=True)
def level_only_bottleneck(gi, gj, here, lazy, flags):
    """``papf.planning.lattice._lazy_bottleneck`` with the heap keyed by the level alone."""
    si, sj, risk = lazy[8], lazy[9], lazy[11]
    nx, ny = risk.shape
    n = nx * ny
    least = _least_level(gi, gj, lazy, flags)
    if least != least:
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
            c = _level_at(a, b, reached, here, lazy, flags)
            if c != c:
                return np.nan
            if c < level[other]:
                level[other] = c
                size = _push(heap_f, heap_n, size, c, other)
    return np.inf
