"""Shortest paths on a square lattice, compiled: the graph search under the world
descriptors (:mod:`papf.pipeline.descriptors`) and the risk-bounded routes of the guided
planner (:mod:`papf.planning.route`).

The lattice is 16-connected (the 8 neighbours and the knight's moves, each edge the
straight segment between its nodes), so a path's length on it is at most 2.7 % longer
than the straight line in any direction; A* guided by the straight distance to the goal
(admissible and consistent here) finds a shortest path over the free nodes visiting a
band around it, not the whole lattice as Dijkstra does. ``tests/test_worlds.py`` checks its
length against ``scipy.sparse.csgraph.dijkstra`` on random lattices.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning.point_risk import node_bound, node_risk

MOVES = np.array([(dx, dy) for dx in range(-2, 3) for dy in range(-2, 3)
                   if max(abs(dx), abs(dy)) == 1 or abs(dx * dy) == 2], np.int64)  # 16: 8 neighbours, 8 knight's moves
STEPS = np.hypot(MOVES[:, 0], MOVES[:, 1])  # their lengths, in lattice spacings


@numba.njit(cache=True)
def _push(heap_f, heap_n, size, f, node):
    """Push (f, node) onto the binary heap held in heap_f/heap_n[:size]; the new size."""
    k = size
    heap_f[k], heap_n[k] = f, node
    while k > 0:
        parent = (k - 1) // 2
        if heap_f[parent] <= heap_f[k]:
            break
        heap_f[parent], heap_f[k] = heap_f[k], heap_f[parent]
        heap_n[parent], heap_n[k] = heap_n[k], heap_n[parent]
        k = parent
    return size + 1


@numba.njit(cache=True)
def _pop(heap_f, heap_n, size):
    """(node, new size): the heap's least entry, removed."""
    node = heap_n[0]
    size -= 1
    heap_f[0], heap_n[0] = heap_f[size], heap_n[size]
    k = 0
    while True:
        left, right, least = 2 * k + 1, 2 * k + 2, k
        if left < size and heap_f[left] < heap_f[least]:
            least = left
        if right < size and heap_f[right] < heap_f[least]:
            least = right
        if least == k:
            break
        heap_f[least], heap_f[k] = heap_f[k], heap_f[least]
        heap_n[least], heap_n[k] = heap_n[k], heap_n[least]
        k = least
    return node, size


@numba.njit(cache=True)
def _upper(i, j, lazy):
    """Node (i, j)'s upper bound on its point risk (:func:`node_bound`), computed once and
    kept in ``lazy``'s ``upper`` (NaN: not yet)."""
    xs, ys, means, covs, radius, reach = lazy[0], lazy[1], lazy[2], lazy[3], lazy[4], lazy[5]
    upper = lazy[12]
    u = upper[i, j]
    if u != u:
        u = node_bound(xs[i], ys[j], means, covs, radius, reach)
        upper[i, j] = u
    return u


@numba.njit(cache=True)
def _free(state, i, j, lazy, flags):
    """Whether node (i, j) is free: ``state`` 1 free, 0 blocked, −1 not yet known, which
    ``lazy`` decides (its point risk against the bound: the start bound within the escape
    distance of the start, in nodes) and records in ``state``. With ``bounds_first``, a node
    whose upper bound (:func:`papf.planning.point_risk.node_bound`) is within the bound is
    free without eq. (12); otherwise its risk is computed once (kept in ``risk``)."""
    known = state[i, j]
    if known >= 0:
        return known == 1
    xs, ys, means, covs, radius, reach, bound, start_bound, si, sj, escape2, risk, upper, bounds_first = lazy
    near = (i - si) * (i - si) + (j - sj) * (j - sj) <= escape2
    limit = start_bound if near else bound
    r = risk[i, j]
    if r != r:  # not yet computed
        if bounds_first and _upper(i, j, lazy) <= limit:
            state[i, j] = 1
            return True
        r = node_risk(xs[i], ys[j], means, covs, radius, reach, flags, bounds_first)
        risk[i, j] = r
    free = r <= limit
    state[i, j] = 1 if free else 0
    return free


@numba.njit(cache=True)
def _astar(state, h, si, sj, gi, gj, lazy, flags):
    """The lattice nodes (k, 2) of a shortest path over free nodes (:func:`_free`) from
    (si, sj) to (gi, gj) (A* guided by the straight distance to the goal, admissible and
    consistent on a lattice whose edges are straight segments), or an empty array when the
    goal is unreachable."""
    nx, ny = state.shape
    n = nx * ny
    cost = np.full(n, np.inf)
    parent = np.full(n, -1, np.int64)
    done = np.zeros(n, np.bool_)
    capacity = 16 * n + 1  # a node is pushed at most once per edge into it
    heap_f, heap_n = np.empty(capacity), np.empty(capacity, np.int64)
    start, goal = si * ny + sj, gi * ny + gj
    cost[start] = 0.0
    size = _push(heap_f, heap_n, 0, h * math.hypot(si - gi, sj - gj), start)
    while size > 0:
        node, size = _pop(heap_f, heap_n, size)
        if done[node]:
            continue
        done[node] = True
        if node == goal:
            break
        i, j = node // ny, node % ny
        for m in range(MOVES.shape[0]):
            a, b = i + MOVES[m, 0], j + MOVES[m, 1]
            if 0 <= a < nx and 0 <= b < ny:
                other = a * ny + b
                if done[other] or not _free(state, a, b, lazy, flags):
                    continue
                c = cost[node] + h * math.hypot(MOVES[m, 0], MOVES[m, 1])
                if c < cost[other]:
                    cost[other], parent[other] = c, node
                    size = _push(heap_f, heap_n, size, c + h * math.hypot(a - gi, b - gj), other)
    if not done[goal]:
        return np.empty((0, 2), np.int64)
    k, node = 0, goal
    while node >= 0:
        k += 1
        node = parent[node]
    path = np.empty((k, 2), np.int64)
    node = goal
    for m in range(k - 1, -1, -1):
        path[m, 0], path[m, 1] = node // ny, node % ny
        node = parent[node]
    return path


@numba.njit(cache=True)
def _before(a1, b1, a2, b2):
    """Whether the key (a1, b1) comes before (a2, b2), lexicographically."""
    return a1 < a2 or (a1 == a2 and b1 < b2)


@numba.njit(cache=True)
def _push2(heap_a, heap_b, heap_n, size, a, b, node):
    """:func:`_push` with the lexicographic key (a, b)."""
    k = size
    heap_a[k], heap_b[k], heap_n[k] = a, b, node
    while k > 0:
        parent = (k - 1) // 2
        if not _before(heap_a[k], heap_b[k], heap_a[parent], heap_b[parent]):
            break
        heap_a[parent], heap_a[k] = heap_a[k], heap_a[parent]
        heap_b[parent], heap_b[k] = heap_b[k], heap_b[parent]
        heap_n[parent], heap_n[k] = heap_n[k], heap_n[parent]
        k = parent
    return size + 1


@numba.njit(cache=True)
def _pop2(heap_a, heap_b, heap_n, size):
    """:func:`_pop` with the lexicographic key of :func:`_push2`."""
    node = heap_n[0]
    size -= 1
    heap_a[0], heap_b[0], heap_n[0] = heap_a[size], heap_b[size], heap_n[size]
    k = 0
    while True:
        left, right, least = 2 * k + 1, 2 * k + 2, k
        if left < size and _before(heap_a[left], heap_b[left], heap_a[least], heap_b[least]):
            least = left
        if right < size and _before(heap_a[right], heap_b[right], heap_a[least], heap_b[least]):
            least = right
        if least == k:
            break
        heap_a[least], heap_a[k] = heap_a[k], heap_a[least]
        heap_b[least], heap_b[k] = heap_b[k], heap_b[least]
        heap_n[least], heap_n[k] = heap_n[k], heap_n[least]
        k = least
    return node, size


@numba.njit(cache=True)
def _least_level(gi, gj, lazy, flags):
    """A lower bound on the bottleneck value from ``lazy``'s start to (gi, gj), below which
    no node's risk matters (a level below it is as good as it): every path leaves the
    start's escape disk through the ring of the three nodes beyond it (a move spans less
    than three), so the value is at least the least risk on that ring when the goal lies
    beyond it, and at least the goal's risk; −inf when the goal is inside the ring, NaN
    when a risk could not be certified (``flags[0]``)."""
    xs, ys, means, covs, radius, reach, _, _, si, sj, escape2, risk, _, _ = lazy
    nx, ny = risk.shape
    outer = (math.sqrt(escape2) + 3.0) ** 2
    if (gi - si) ** 2 + (gj - sj) ** 2 <= outer:
        return -np.inf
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
    return np.nan if flags[0] else max(ring, r)


@numba.njit(cache=True)
def _level_at(a, b, reached, here, lazy, flags):
    """The level node (a, b) is reached at from a node reached at ``reached``: the larger
    of the two and its risk (a node near the start no riskier than ``here`` adds nothing).
    Its risk is computed (and kept in ``lazy``'s cache) only where its upper bound exceeds
    ``reached``; NaN when it could not be certified (``flags[0]``)."""
    xs, ys, means, covs, radius, reach, _, _, si, sj, escape2, risk, _, _ = lazy
    near = (a - si) * (a - si) + (b - sj) * (b - sj) <= escape2
    r = risk[a, b]
    if r != r:
        u = _upper(a, b, lazy)
        if (near and u <= here) or u <= reached:
            return reached
        r = node_risk(xs[a], ys[b], means, covs, radius, reach, flags, True)
        if flags[0]:
            return np.nan
        risk[a, b] = r
    if near and r <= here:
        return reached
    return max(reached, r)


@numba.njit(cache=True)
def _lazy_bottleneck(gi, gj, here, lazy, flags):
    """The least L such that a path from ``lazy``'s start to (gi, gj) exists over nodes
    whose point risk is at most L (the start's own not counted; a node near the start no
    riskier than ``here``, the start's, passable under any bound): the minimax
    ("bottleneck") path value, by Dijkstra's method with max in place of the sum; +inf
    when none exists. A risk not yet in ``lazy``'s cache is computed only where the node's
    upper bound exceeds the level it would be reached at (a node whose bound is at most
    that level is reached at that level, whatever its risk). NaN when a risk could not be
    certified (``flags[0]``).

    Nodes reached at the same level are taken in A*'s order (the key is the level, then
    the path length plus the straight distance to the goal, lexicographically: both parts
    are monotone along a path, so the search stays exact). Without it, every node the
    bottleneck's level lets through ties, and the search floods the whole lattice at that
    level before it meets the goal; with it, it heads for the goal."""
    si, sj, risk = lazy[8], lazy[9], lazy[11]
    nx, ny = risk.shape
    n = nx * ny
    least = _least_level(gi, gj, lazy, flags)
    if least != least:
        return np.nan
    level = np.full(n, np.inf)
    length = np.full(n, np.inf)  # the path length the level was reached by, in lattice spacings
    done = np.zeros(n, np.bool_)
    heap_a, heap_b, heap_n = np.empty(16 * n + 1), np.empty(16 * n + 1), np.empty(16 * n + 1, np.int64)
    start, goal = si * ny + sj, gi * ny + gj
    level[start], length[start] = -np.inf, 0.0
    size = _push2(heap_a, heap_b, heap_n, 0, -np.inf, 0.0, start)
    while size > 0:
        node, size = _pop2(heap_a, heap_b, heap_n, size)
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
            g = length[node] + STEPS[m]
            if _before(c, g, level[other], length[other]):
                level[other], length[other] = c, g
                size = _push2(heap_a, heap_b, heap_n, size, c, g + math.hypot(a - gi, b - gj), other)
    return np.inf


def bottleneck_level(values, start: tuple[int, int], goal: tuple[int, int]) -> float:
    """The least bound L under which the lattice has a path from ``start`` to ``goal`` over
    nodes with ``values`` ≤ L ((nx, ny) floats; the start always passable; −inf marks a node
    passable under any bound), on the 16-connected lattice of :func:`lattice_path`
    (:func:`_lazy_bottleneck` with every value known)."""
    (si, sj), (gi, gj) = (int(v) for v in start), (int(v) for v in goal)
    values = np.array(values, float)
    nx, ny = values.shape
    known = (np.zeros(nx), np.zeros(ny), np.zeros((0, 2)), np.zeros((0, 2, 2)), 0.0, np.zeros(0), 0.0, 0.0, si, sj, 0,
             values, np.zeros((1, 1)), False)
    return float(_lazy_bottleneck(gi, gj, -np.inf, known, np.zeros(1, np.bool_)))


_NO_LAZY = (np.zeros(1), np.zeros(1), np.zeros((0, 2)), np.zeros((0, 2, 2)), 0.0, np.zeros(0), 0.0, 0.0, 0, 0, 0,
            np.zeros((1, 1)), np.zeros((1, 1)), False)


def _state(free):
    return np.ascontiguousarray(free, np.bool_).astype(np.int8)


def lattice_path(free, h: float, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """The nodes (k, 2) (lattice indices) of a shortest path over the ``free`` nodes
    ((nx, ny) bool) from ``start`` to ``goal`` at spacing ``h``; empty (0, 2) when the goal
    cannot be reached (or either end is not free)."""
    (si, sj), (gi, gj) = (int(v) for v in start), (int(v) for v in goal)
    if not (free[si, sj] and free[gi, gj]):
        return np.empty((0, 2), np.int64)
    return _astar(_state(free), float(h), si, sj, gi, gj, _NO_LAZY, np.zeros(1, np.bool_))


@numba.njit(cache=True)
def _segment_free(state, h, x0, y0, ax, ay, bx, by, lazy, flags):
    """Whether every point at most h/2 apart on the segment a–b has a free nearest node."""
    nx, ny = state.shape
    size = max(2, int(math.ceil(math.hypot(bx - ax, by - ay) / (0.5 * h))) + 1)
    for s in range(size):
        t = s / (size - 1)
        i = int(round((ax + t * (bx - ax) - x0) / h))
        j = int(round((ay + t * (by - ay) - y0) / h))
        if i < 0 or j < 0 or i >= nx or j >= ny or not _free(state, i, j, lazy, flags):
            return False
    return True


@numba.njit(cache=True)
def _pull(points, state, h, x0, y0, lazy, flags):
    last = points.shape[0] - 1
    kept = [0]
    i = 0
    while i < last:
        j = i + 1
        for end in range(last, i + 1, -1):
            if _segment_free(state, h, x0, y0, points[i, 0], points[i, 1], points[end, 0], points[end, 1], lazy, flags):
                j = end
                break
        kept.append(j)
        i = j
    out = np.empty((len(kept), 2))
    for k in range(len(kept)):
        out[k, 0], out[k, 1] = points[kept[k], 0], points[kept[k], 1]
    return out


def pull_straight(points, free, h: float, origin) -> np.ndarray:
    """A lattice path's points (k, 2) [m] pulled straight: from each kept point on to the
    farthest later one whose segment stays on free nodes (sampled every h/2, each sample's
    nearest node), as any-angle planners do. ``origin`` is the position of node (0, 0)."""
    return _pull(np.ascontiguousarray(points, float), _state(free), float(h), float(origin[0]), float(origin[1]),
                 _NO_LAZY, np.zeros(1, np.bool_))
