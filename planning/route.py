"""A route over the belief: the shortest way from the vehicle to the goal on which the point
risk stays within a bound (the global layer of :class:`papf.planning.guided.GuidedPAPF`).

The chance constraint is on the **point risk**: at every point x of the route,
p_any(x) = 1 − Π_i (1 − p_i(x)) ≤ δ, with p_i(x) eq. (12), the probability that obstacle i
lies within R_s of x. It is the risk the probability field itself acts on (the vehicle is
at one point at a time, and eq. (13) repels it by the p_i there), so the route and the
field that follows it agree on where it is dangerous; it is local and additive-free, so a
lattice search enforces it exactly by removing the nodes above δ. The alternative, a bound
Δ on the risk of the union along the whole route, needs the correlation of the events
"obstacle i within R_s of x" along the route (one obstacle near the route is one event,
not one per point); summing point risks over-counts it by the route's length in units of
the obstacle's extent, and the exact union is a path-dependent integral no shortest-path
search can carry. So: point risk, δ.

The search: a square lattice over the start, the goal and the estimates (padded by R_s
and each estimate's reach, below), the nodes with p_any ≤ δ free (the vehicle's own node
always), A* over them (:mod:`papf.planning.lattice`), the path pulled straight along free
lines of sight. When no route meets δ, the least-risk route: the least bound δ' (the
p_any of some lattice node) under which a route exists, the value of the bottleneck
(minimax) path, found by one Dijkstra search with max in place of the sum
(:func:`papf.planning.lattice._lazy_bottleneck`), and the route under it; it is flagged
(``feasible = False``).

Both searches decide a node by an upper bound on its p_any first
(:func:`papf.planning.point_risk.node_bound`, one error function per obstacle) and compute
eq. (12) only where the bound does not settle it; the bottleneck search needs a node's
risk only where its bound exceeds the level it is reached at, and starts from a lower
bound on its result (the least risk on the ring just outside the start's escape disk,
which every path crosses, and the goal's). The routes are those of computing eq. (12) at
every visited node and the least-risk route over the whole lattice (``BOUNDS_FIRST =
False``, kept as the benchmark's peer).

p_i is computed by eq. (12) (the compiled ray rule, and the general method of
:func:`papf.planning.collision.collision_probability` where that does not certify) at the
nodes where it is neither surely small nor surely large: with σ the largest standard
deviation of Σ_i, p_i(x) ≤ exp(−(d − R_s)²/(2σ²)) at a distance d > R_s from μ_i, and
1 − p_i(x) ≤ exp(−(R_s − d)²/(2σ²)) at d < R_s; where either bound is below ``floor``
(1e-3 δ), p_i is taken as 0 or 1 (an error of at most ``floor`` in p_i).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from papf.planning.collision import collision_probability
from papf.planning.lattice import _NO_LAZY, _astar, _lazy_bottleneck, _pull, bottleneck_level, lattice_path
from papf.planning.point_risk import node_risk

# A lattice over this square [m] at the resolution may hold at most max_nodes nodes: the
# check of a planner's resolution at construction (a larger area takes a coarser lattice).
REFERENCE_SIDE = 60.0
MAX_NODES = 250_000
CLEARANCE = 2.0  # [m] beyond R_s and the estimates' reach, so a route can pass round the outermost
# Decide nodes by the upper bound of point_risk.node_bound first, and search the least-risk
# route lazily (False: eq. (12) at every node the search visits, and the least-risk route
# over the whole lattice's risk; the same routes, the code path before, kept for the
# benchmark and the test that compares them).
BOUNDS_FIRST = True


@dataclass(frozen=True, eq=False)
class Route:
    """A route to the goal.

    points : (k, 2) from the start to the goal [m]
    length : its length [m]
    risk : the largest point risk p_any at its lattice nodes after the start
    bound : the bound it was searched under: δ, or the least one under which a route exists
    feasible : whether it meets δ (False: the least-risk route, flagged)
    resolution : the lattice spacing it was searched on [m]
    """

    points: np.ndarray
    length: float
    risk: float
    bound: float
    feasible: bool
    resolution: float

    def __post_init__(self):
        steps = np.diff(self.points, axis=0)
        object.__setattr__(self, "cumulative", np.concatenate([[0.0], np.cumsum(np.hypot(steps[:, 0], steps[:, 1]))]))


def check_route_parameters(risk_bound, resolution, max_nodes=MAX_NODES) -> None:
    """ValueError naming a bound outside (0, 1), a resolution ≤ 0 or one so fine that a
    60 m × 60 m lattice would exceed ``max_nodes`` nodes."""
    if not (isinstance(risk_bound, (int, float)) and 0 < risk_bound < 1):
        raise ValueError(f"risk_bound (δ) must be in (0, 1), got {risk_bound!r}")
    if not (isinstance(resolution, (int, float)) and math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"resolution must be a positive number of metres, got {resolution!r}")
    nodes = (REFERENCE_SIDE / resolution + 1) ** 2
    if nodes > max_nodes:
        raise ValueError(f"resolution {resolution!r} m is too fine: a {REFERENCE_SIDE:g} m square would need "
                         f"{nodes:.3g} lattice nodes, more than max_nodes = {max_nodes} (at least "
                         f"{REFERENCE_SIDE / (math.sqrt(max_nodes) - 1):.3g} m)")


def sigma_major(covs) -> np.ndarray:
    """(n,) the largest standard deviation of each 2×2 covariance (closed form)."""
    half_trace = 0.5 * (covs[:, 0, 0] + covs[:, 1, 1])
    det = covs[:, 0, 0] * covs[:, 1, 1] - covs[:, 0, 1] * covs[:, 1, 0]
    return np.sqrt(half_trace + np.sqrt(np.maximum(half_trace**2 - det, 0.0)))


def risk_grid(xs, ys, means, covs, radius, floor) -> np.ndarray:
    """(nx, ny) point risk p_any = 1 − Π(1 − p_i) at the lattice nodes (xs[i], ys[j])."""
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    keep = np.ones(X.shape)  # Π (1 − p_i)
    reach = sigma_major(covs) * math.sqrt(2.0 * math.log(1.0 / floor))
    for mu, cov, r in zip(means, covs, reach):
        d = np.hypot(X - mu[0], Y - mu[1])
        keep[d <= radius - r] = 0.0  # surely inside: p_i = 1
        band = np.abs(d - radius) < r
        if band.any():
            rel = np.column_stack([mu[0] - X[band], mu[1] - Y[band]])
            keep[band] *= 1.0 - collision_probability(rel, np.broadcast_to(cov, (len(rel), 2, 2)).copy(), radius)
    return 1.0 - keep


def plan_route(start, goal, means, covs, safety_radius: float, risk_bound: float, *, resolution: float = 0.5,
               max_nodes: int = MAX_NODES) -> Route:
    """The shortest route from ``start`` to ``goal`` whose point risk stays within
    ``risk_bound`` (δ), over the estimates N(μ_i, Σ_i) ((n, 2), (n, 2, 2)) with danger radius
    R_s = ``safety_radius``; the least-risk route, flagged, when none does.

    Within R_s of the start the bound is the larger of δ and the risk where the vehicle
    is (a vehicle inside a risky zone leaves it by the way the risk allows; beyond, δ)."""
    check_route_parameters(risk_bound, resolution, max_nodes)
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    means = np.ascontiguousarray(means, float).reshape(-1, 2)
    covs = np.ascontiguousarray(covs, float).reshape(-1, 2, 2)
    floor = 1e-3 * risk_bound
    reach = sigma_major(covs) * math.sqrt(2.0 * math.log(1.0 / floor))
    points = np.vstack([start, goal, means])
    pad = safety_radius + float(reach.max(initial=0.0)) + CLEARANCE
    lo, hi = points.min(axis=0) - pad, points.max(axis=0) + pad
    h = max(float(resolution), math.sqrt(float(np.prod(hi - lo)) / max_nodes))
    nx, ny = int(math.ceil((hi[0] - lo[0]) / h)) + 1, int(math.ceil((hi[1] - lo[1]) / h)) + 1
    xs, ys = lo[0] + h * np.arange(nx), lo[1] + h * np.arange(ny)
    s = (int(round((start[0] - lo[0]) / h)), int(round((start[1] - lo[1]) / h)))
    g = (int(round((goal[0] - lo[0]) / h)), int(round((goal[1] - lo[1]) / h)))
    radius = float(safety_radius)
    flags = np.zeros(1, np.bool_)
    here = node_risk(xs[s[0]], ys[s[1]], means, covs, radius, reach, flags, bool(BOUNDS_FIRST))
    escape2 = int((radius / h) ** 2)

    # the search evaluates the risk of the nodes it visits only (state −1: not yet known),
    # and of those only where their upper bound exceeds the bound searched under
    bound = float(risk_bound)
    bounds_first = bool(BOUNDS_FIRST)
    risk = np.full((nx, ny), np.nan)
    risk[s] = here
    upper = np.full((nx, ny), np.nan)  # the nodes' upper bounds, once computed

    def search(level):
        state = np.full((nx, ny), -1, np.int8)
        state[s] = 1  # the vehicle is where it is
        lazy = (xs, ys, means, covs, radius, reach, level, max(level, here), s[0], s[1], escape2, risk, upper,
                bounds_first)
        return _astar(state, h, *s, *g, lazy, flags), state, lazy

    path, state, lazy = search(bound)
    feasible = len(path) > 0
    if not flags[0] and not feasible and bounds_first:
        # the least-risk route: its bound by the bottleneck search over the same lazy risks,
        # then the route under it
        least = _lazy_bottleneck(*g, here, lazy, flags)
        if not flags[0]:
            bound = float(least)
            path, state, lazy = search(bound)
    if not flags[0] and len(path):
        pulled = _route_points(path, xs, ys, start, goal, state, h, lazy, flags)
        if bounds_first:  # the risks of the route's nodes that their bound decided
            for i, j in path[1:]:
                if risk[i, j] != risk[i, j]:
                    risk[i, j] = node_risk(xs[i], ys[j], means, covs, radius, reach, flags, True)
    if flags[0] or not len(path):
        bound = float(risk_bound)
        # the whole lattice: eq. (12) by collision_probability (where the ray rule did not
        # certify a node), or for the least bound under which a route exists
        risk = risk_grid(xs, ys, means, covs, radius, floor) if len(means) else np.zeros((nx, ny))
        here = float(risk[s])
        I, J = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
        near = (I - s[0]) ** 2 + (J - s[1]) ** 2 <= escape2

        def free_under(level):
            free = (risk <= level) | (near & (risk <= max(level, here)))
            free[s] = True
            return free

        free = free_under(bound)
        path = lattice_path(free, h, s, g)
        feasible = len(path) > 0
        if not feasible:  # the least bound under which a route exists: the bottleneck path's
            # (a node near the start no riskier than the start is passable under any bound)
            values = np.where(near & (risk <= here), -np.inf, risk)
            bound = bottleneck_level(values, s, g)
            free = free_under(bound)
            path = lattice_path(free, h, s, g)
        pulled = _route_points(path, xs, ys, start, goal, free.astype(np.int8), h, _NO_LAZY, flags)
    on_route = risk[path[1:, 0], path[1:, 1]]
    length = float(np.sum(np.hypot(*np.diff(pulled, axis=0).T)))
    return Route(pulled, length, float(np.nanmax(on_route, initial=0.0)), bound, feasible, h)


def _route_points(path, xs, ys, start, goal, state, h, lazy, flags):
    """The lattice path as points, its ends the exact start and goal, pulled straight."""
    nodes = np.column_stack([xs[path[:, 0]], ys[path[:, 1]]])
    nodes[0], nodes[-1] = start, goal
    pulled = _pull(nodes, state, float(h), float(xs[0]), float(ys[0]), lazy, flags)
    pulled[0], pulled[-1] = start, goal
    return pulled
