"""How hard a world is, measured on its true obstacles (BARN-style difficulty metrics).

On a square lattice over the world (``resolution`` m, 16-connected: the 8 neighbours and
the knight's moves), a node is free when it lies farther than a clearance from every true
obstacle centre, and :func:`scipy.sparse.csgraph.dijkstra` finds the shortest free path
from the start to the goal; the path is then pulled straight (each point joined to the
farthest later point in free line of sight, as any-angle planners do), so that its length
is not the lattice's (up to 2.7 % longer in some directions). Computed per world, from the obstacles' positions at t = 0:

- ``shortest_safe_path_m``: with clearance R_s (the danger radius); NaN when none exists
- ``shortest_path_m``: with the collision radius
- ``detour_ratio``: the safe path over the straight distance (NaN without a safe path)
- ``narrowest_gap_rs``: the narrowest gap the path passes through, the distance between
  the centres of two obstacles on either side of it in units of 2 R_s (below 1 their
  danger zones overlap; the safe path, or else the collision path; NaN when it passes
  between no two obstacles)
- ``obstacle_density``: the share of the corridor within 2 R_s of the straight line that
  lies within R_s of an obstacle
- ``feasible``: whether a path with clearance R_s exists

The start and the goal may themselves lie within R_s of an obstacle (only the collision
radius is kept clear of them); a path may leave and enter such a start's or goal's own
disk of radius R_s wherever it is farther than the collision radius from every obstacle.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

RESOLUTION = 0.5  # lattice spacing [m]
MAX_NODES = 40_000  # a larger world gets a coarser lattice
_MOVES = [(1, 0), (0, 1), (1, 1), (1, -1), (2, 1), (1, 2), (2, -1), (1, -2)]  # each edge once

NAMES = ("shortest_safe_path_m", "shortest_path_m", "detour_ratio", "narrowest_gap_rs", "obstacle_density",
         "feasible")


def _lattice(start, goal, positions, margin, resolution):
    points = np.vstack([start, goal, positions]) if len(positions) else np.vstack([start, goal])
    lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
    h = max(resolution, math.sqrt((hi - lo).prod() / MAX_NODES))
    nx, ny = int(math.ceil((hi[0] - lo[0]) / h)) + 1, int(math.ceil((hi[1] - lo[1]) / h)) + 1
    xs, ys = lo[0] + h * np.arange(nx), lo[1] + h * np.arange(ny)
    return xs, ys, h


def _shortest(free, xs, ys, h, start, goal):
    """(length, path points (k, 2)) of the shortest path over free nodes, or (nan, None)."""
    nx, ny = free.shape
    index = np.full(free.shape, -1)
    index[free] = np.arange(int(free.sum()))
    rows, cols, weights = [], [], []
    for dx, dy in _MOVES:
        a = free[max(0, -dx):nx - max(0, dx), max(0, -dy):ny - max(0, dy)]
        b = free[max(0, dx):nx - max(0, -dx) or None, max(0, dy):ny - max(0, -dy) or None]
        both = a & b
        ia = index[max(0, -dx):nx - max(0, dx), max(0, -dy):ny - max(0, dy)][both]
        ib = index[max(0, dx):nx - max(0, -dx) or None, max(0, dy):ny - max(0, -dy) or None][both]
        rows.append(ia)
        cols.append(ib)
        weights.append(np.full(ia.shape, h * math.hypot(dx, dy)))
    n = int(free.sum())
    graph = csr_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    s = (int(round((start[0] - xs[0]) / h)), int(round((start[1] - ys[0]) / h)))
    g = (int(round((goal[0] - xs[0]) / h)), int(round((goal[1] - ys[0]) / h)))
    if index[s] < 0 or index[g] < 0:
        return float("nan"), None
    dist, pred = dijkstra(graph, directed=False, indices=index[s], return_predecessors=True)
    d = dist[index[g]]
    if not np.isfinite(d):
        return float("nan"), None
    coords = np.argwhere(free)
    path, node = [], index[g]
    while node >= 0:
        path.append(coords[node])
        node = pred[node]
    path = np.array(path[::-1], float)
    points = np.column_stack([xs[0] + h * path[:, 0], ys[0] + h * path[:, 1]])
    # the lattice's snapping of start and goal: the exact ends replace the nearest nodes
    points[0], points[-1] = start, goal
    length = float(np.sum(np.hypot(*np.diff(points, axis=0).T)))
    return length, points


def _smooth(points, free, step, batch=8):
    """The path pulled straight: from each kept point, on to the farthest later point whose
    segment is free at every ``step`` along it (``free``: (k, 2) points → (k,) bool). The
    candidates are checked farthest first, ``batch`` segments to one call of ``free``."""
    kept, i, last = [points[0]], 0, len(points) - 1
    while i < last:
        j = i + 1  # the next point is always reachable (a lattice edge)
        a = points[i]
        for top in range(last, i + 1, -batch):
            ends = np.arange(top, max(i + 1, top - batch), -1)
            lengths = np.hypot(points[ends, 0] - a[0], points[ends, 1] - a[1])
            sizes = np.maximum(2, np.ceil(lengths / step).astype(int) + 1)
            offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
            index = np.arange(int(sizes.sum())) - np.repeat(offsets, sizes)
            t = index * np.repeat(1.0 / (sizes - 1), sizes)  # np.linspace(0, 1, n) of each segment
            t[offsets + sizes - 1] = 1.0
            samples = a + t[:, None] * (np.repeat(points[ends], sizes, axis=0) - a)
            clear = np.logical_and.reduceat(free(samples), offsets)
            if clear.any():
                j = int(ends[np.flatnonzero(clear)[0]])
                break
        kept.append(points[j])
        i = j
    kept = np.array(kept)
    return float(np.sum(np.hypot(*np.diff(kept, axis=0).T))), kept


def _orient(u, v, w):
    return (v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])


def _crossed(path, a, b) -> np.ndarray:
    """(m,) whether the polyline ``path`` crosses each of the segments a[k]–b[k] ((m, 2) each)."""
    p, q = path[:-1][None], path[1:][None]  # (1, e, 2)
    a, b = a[:, None], b[:, None]  # (m, 1, 2)
    d1, d2 = _orient(p, q, a), _orient(p, q, b)
    d3, d4 = _orient(a, b, p), _orient(a, b, q)
    return np.any((d1 * d2 < 0) & (d3 * d4 < 0), axis=1)


def narrowest_gap(path, positions, danger_radius) -> float:
    """The narrowest gap the path passes through, in units of 2 R_s (NaN: none)."""
    n = len(positions)
    if n < 2:
        return float("nan")
    i, j = np.triu_indices(n, 1)
    gaps = np.hypot(*(positions[i] - positions[j]).T) / (2 * danger_radius)
    crossed = _crossed(path, positions[i], positions[j])
    return float(gaps[crossed].min()) if crossed.any() else float("nan")


def _clearance(x, y, positions) -> np.ndarray:
    """The distance from each point (x, y arrays of one shape) to the nearest obstacle centre."""
    if not len(positions):
        return np.full(np.shape(x), np.inf)
    return np.min(np.hypot(x[..., None] - positions[:, 0], y[..., None] - positions[:, 1]), axis=-1)


def world_descriptors(start, goal, positions, danger_radius, collision_radius, resolution=RESOLUTION) -> dict:
    """The difficulty of one world: the columns of :data:`NAMES` (see the module)."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    positions = np.asarray(positions, float).reshape(-1, 2)
    xs, ys, h = _lattice(start, goal, positions, danger_radius + 2.0, resolution)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    clearance = _clearance(X, Y, positions)
    near_ends = (np.hypot(X - start[0], Y - start[1]) <= danger_radius) | (np.hypot(X - goal[0], Y - goal[1]) <= danger_radius)
    collision_free = clearance > collision_radius
    safe_free = (clearance > danger_radius) | (near_ends & collision_free)
    safe, safe_path = _shortest(safe_free, xs, ys, h, start, goal)
    short, short_path = _shortest(collision_free, xs, ys, h, start, goal)

    def point_clearance(points):
        return _clearance(points[:, 0], points[:, 1], positions)

    def safe_point(points):
        c = point_clearance(points)
        ends = ((np.hypot(points[:, 0] - start[0], points[:, 1] - start[1]) <= danger_radius)
                | (np.hypot(points[:, 0] - goal[0], points[:, 1] - goal[1]) <= danger_radius))
        return (c > danger_radius) | (ends & (c > collision_radius))

    if safe_path is not None:
        safe, safe_path = _smooth(safe_path, safe_point, 0.5 * h)
    if short_path is not None:
        short, short_path = _smooth(short_path, lambda p: point_clearance(p) > collision_radius, 0.5 * h)
    straight = float(np.hypot(*(goal - start)))
    # the corridor within 2 R_s of the straight line
    u = (goal - start) / max(straight, 1e-12)
    along = (X - start[0]) * u[0] + (Y - start[1]) * u[1]
    across = np.abs(-(X - start[0]) * u[1] + (Y - start[1]) * u[0])
    corridor = (along >= 0) & (along <= straight) & (across <= 2 * danger_radius)
    density = float(np.mean(clearance[corridor] <= danger_radius)) if corridor.any() else float("nan")
    path = safe_path if safe_path is not None else short_path
    gap = narrowest_gap(path, positions, danger_radius) if path is not None else float("nan")
    return {"shortest_safe_path_m": safe, "shortest_path_m": short,
            "detour_ratio": safe / straight if np.isfinite(safe) and straight > 0 else float("nan"),
            "narrowest_gap_rs": gap, "obstacle_density": density, "feasible": bool(np.isfinite(safe))}


@lru_cache(maxsize=256)
def _cached(start, goal, positions, shape, danger_radius, collision_radius):
    return world_descriptors(start, goal, np.frombuffer(positions).reshape(shape), danger_radius, collision_radius)


def cached_world_descriptors(start, goal, positions, danger_radius, collision_radius) -> dict:
    """:func:`world_descriptors`, computed once per world in a process (every planner and
    tracker of a replicate sees the same world)."""
    positions = np.ascontiguousarray(positions, float).reshape(-1, 2)
    return dict(_cached(tuple(map(float, start)), tuple(map(float, goal)), positions.tobytes(), positions.shape,
                        float(danger_radius), float(collision_radius)))
