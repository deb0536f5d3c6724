"""How hard a world is, measured on its true obstacles (BARN-style difficulty metrics).

On a square lattice over the world (``resolution`` m, 16-connected: the 8 neighbours and
the knight's moves), a node is free when it lies farther than a clearance from every true
obstacle centre, and A* (compiled, guided by the straight distance to the goal: it returns
a path as short as Dijkstra's on the lattice, visiting a band around it instead of the whole
lattice) finds the shortest free path from the start to the goal; the path is then pulled straight (each point joined to the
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

import numba
import numpy as np

from papf.planning.lattice import lattice_path

RESOLUTION = 0.5  # lattice spacing [m]
MAX_NODES = 40_000  # a larger world gets a coarser lattice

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
    s = (int(round((start[0] - xs[0]) / h)), int(round((start[1] - ys[0]) / h)))
    g = (int(round((goal[0] - xs[0]) / h)), int(round((goal[1] - ys[0]) / h)))
    if not (free[s] and free[g]):
        return float("nan"), None
    path = lattice_path(free, h, s, g)
    if not len(path):
        return float("nan"), None
    points = np.column_stack([xs[0] + h * path[:, 0], ys[0] + h * path[:, 1]])
    # the lattice's snapping of start and goal: the exact ends replace the nearest nodes
    points[0], points[-1] = start, goal
    length = float(np.sum(np.hypot(*np.diff(points, axis=0).T)))
    return length, points


@numba.njit(cache=True)
def _free_point(x, y, positions, clear, collision, start, goal, end_radius):
    """Whether (x, y) is farther than ``clear`` from every obstacle centre, or, within
    ``end_radius`` of the start or the goal, farther than ``collision`` (in squared
    distances)."""
    c2 = np.inf
    for k in range(positions.shape[0]):
        dx, dy = x - positions[k, 0], y - positions[k, 1]
        c2 = min(c2, dx * dx + dy * dy)
    if c2 > clear * clear:
        return True
    if end_radius < 0:
        return False
    e2 = end_radius * end_radius
    sx, sy, gx, gy = x - start[0], y - start[1], x - goal[0], y - goal[1]
    return (sx * sx + sy * sy <= e2 or gx * gx + gy * gy <= e2) and c2 > collision * collision


@numba.njit(cache=True)
def _smooth(points, step, positions, clear, collision, start, goal, end_radius):
    """The path pulled straight: from each kept point, on to the farthest later point whose
    segment is free (:func:`_free_point`) at every ``step`` along it (the segment's samples
    those of ``np.linspace(0, 1, n)``, n = ceil(length / step) + 1, at least 2)."""
    last = points.shape[0] - 1
    kept = [0]
    i = 0
    while i < last:
        ax, ay = points[i, 0], points[i, 1]
        j = i + 1  # the next point is always reachable (a lattice edge)
        for end in range(last, i + 1, -1):
            bx, by = points[end, 0], points[end, 1]
            size = max(2, int(math.ceil(math.hypot(bx - ax, by - ay) / step)) + 1)
            inverse = 1.0 / (size - 1)
            clear_segment = True
            for s in range(size):
                t = 1.0 if s == size - 1 else s * inverse
                if not _free_point(ax + t * (bx - ax), ay + t * (by - ay), positions, clear, collision, start, goal,
                                   end_radius):
                    clear_segment = False
                    break
            if clear_segment:
                j = end
                break
        kept.append(j)
        i = j
    out = np.empty((len(kept), 2))
    for k in range(len(kept)):
        out[k, 0], out[k, 1] = points[kept[k], 0], points[kept[k], 1]
    return out


def _pulled(points, step, positions, clear, collision, start, goal, end_radius):
    """(length, points) of the path pulled straight (:func:`_smooth`)."""
    kept = _smooth(np.ascontiguousarray(points, float), float(step), positions, float(clear), float(collision),
                   start, goal, float(end_radius))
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


@numba.njit(cache=True)
def _grid(xs, ys, positions, start, goal, danger_radius, collision_radius, u, straight):
    """Over the lattice: (safe_free, collision_free) masks, and of the corridor within
    2 R_s of the straight line from start to goal (direction ``u``) its node count and how
    many of them lie within R_s of an obstacle centre.

    A node is collision-free farther than the collision radius from every centre, and safe
    farther than R_s, or within R_s of the start or goal and collision-free."""
    nx, ny = xs.shape[0], ys.shape[0]
    safe_free = np.empty((nx, ny), np.bool_)
    collision_free = np.empty((nx, ny), np.bool_)
    corridor = crowded = 0
    danger2, collision2 = danger_radius * danger_radius, collision_radius * collision_radius
    for i in range(nx):
        x = xs[i]
        for j in range(ny):
            y = ys[j]
            c2 = np.inf  # the squared distance to the nearest centre
            for k in range(positions.shape[0]):
                dx, dy = x - positions[k, 0], y - positions[k, 1]
                c2 = min(c2, dx * dx + dy * dy)
            sx, sy, gx, gy = x - start[0], y - start[1], x - goal[0], y - goal[1]
            near_end = sx * sx + sy * sy <= danger2 or gx * gx + gy * gy <= danger2
            collision_free[i, j] = c2 > collision2
            safe_free[i, j] = c2 > danger2 or (near_end and c2 > collision2)
            along = sx * u[0] + sy * u[1]
            across = abs(-sx * u[1] + sy * u[0])
            if along >= 0 and along <= straight and across <= 2 * danger_radius:
                corridor += 1
                if c2 <= danger2:
                    crowded += 1
    return safe_free, collision_free, corridor, crowded


def world_descriptors(start, goal, positions, danger_radius, collision_radius, resolution=RESOLUTION) -> dict:
    """The difficulty of one world: the columns of :data:`NAMES` (see the module)."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    positions = np.asarray(positions, float).reshape(-1, 2)
    xs, ys, h = _lattice(start, goal, positions, danger_radius + 2.0, resolution)
    straight = float(np.hypot(*(goal - start)))
    u = (goal - start) / max(straight, 1e-12)
    safe_free, collision_free, corridor, crowded = _grid(xs, ys, positions, start, goal, float(danger_radius),
                                                         float(collision_radius), u, straight)
    safe, safe_path = _shortest(safe_free, xs, ys, h, start, goal)
    short, short_path = _shortest(collision_free, xs, ys, h, start, goal)

    if safe_path is not None:  # (within R_s of the start or goal, the collision radius is the clearance)
        safe, safe_path = _pulled(safe_path, 0.5 * h, positions, danger_radius, collision_radius, start, goal,
                                  danger_radius)
    if short_path is not None:
        short, short_path = _pulled(short_path, 0.5 * h, positions, collision_radius, collision_radius, start, goal,
                                    -1.0)
    density = crowded / corridor if corridor else float("nan")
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
