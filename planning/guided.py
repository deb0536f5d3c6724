"""``papf-guided``: the probability field following a risk-bounded route.

Every other planner here is local: where the field's attraction to the goal and the
repulsion of eq. (13) balance (in front of case 2's O1–O2 gap once the beliefs are sharp,
in ``apf-trap``), the vehicle stays. The field's answer (the global/local split of
python_motion_planning's planners, and of chance-constrained planners such as CC-RRT*) is
a global layer that chooses the way round, a route over the beliefs on which the point
risk stays within δ (:mod:`papf.planning.route`), and a local layer that follows it: the
attraction of eq. (17) pointed at a look-ahead point on the route instead of the goal,
with the repulsion of eq. (13) unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from papf.core.planner import Command, Planner
from papf.core.validation import check_positive, check_positive_integer
from papf.planning import potentials
from papf.planning.planners import velocity_repulsion
from papf.planning.prediction import predict_beliefs, velocity_arrays
from papf.planning.route import MAX_NODES, check_route_parameters, plan_route, sigma_major
from papf.planning.validation import check_estimates

_NO_OBSTACLES = np.zeros(0)
MOVING = 0.05  # [m/s]: an estimate faster than this is a moving one


@dataclass
class GuidedPAPF(Planner):
    """The probability-field planner attracted to a look-ahead point on a route over the
    belief (registered as ``papf-guided``).

    Each step: the route (:func:`papf.planning.route.plan_route`) is replanned if the
    estimates changed materially since it was planned, else kept; the vehicle's position
    is projected onto it, and the attraction is eq. (17)'s, ε ρ toward the point
    ``look_ahead`` metres further along the route, with ρ the route's length left from the
    vehicle (so its size is eq. (17)'s; on the last leg it points at the goal itself).
    The repulsion is the exact negative gradient of eq. (13), −η_p/(1 − p_i) ∇p_i, as
    ``papf-exact``'s. Two departures, both near the goal, where eq. (17)'s pull ε ρ_g
    vanishes and any repulsion left holds the vehicle short of it (the "goal non-reachable
    with obstacles nearby" problem of potential fields): ρ is floored at the look-ahead,
    and within ``fade_radius`` of the goal the repulsion is scaled by (ρ_g / fade_radius)²
    (after Ge and Cui's repulsion, which vanishes at the goal as ρ_g²), so a goal that itself lies in
    a danger zone is reached.

    Moving estimates (speed above 0.05 m/s, when the loop hands velocities) repel as in
    ``papf-velocity``: the stronger of the repulsion now and at the worst predicted
    encounter within ``horizon`` seconds (``horizon_points`` times). The route is planned on
    their present beliefs and replanned as they move (``replan_shift``); with
    ``sweep_points`` > 0 it also keeps off their constant-velocity predictions at that many
    times over ``horizon``, each where the vehicle could be by then (within its own travel
    plus R_s). Off by default: on the moving worlds of the benchmark a route kept off a
    crossing obstacle's sweep chased it (the sweep moves with it).

    Replanned when (thresholds as parameters):

    - the number of estimates changes (a track appears or disappears);
    - a mean moved more than ``replan_shift`` [m] since the route was planned;
    - a covariance's major standard deviation fell below ``replan_shrink`` times, or rose
      above 1/``replan_shrink`` times, what it was;
    - the vehicle is farther than ``replan_deviation`` [m] from the route;
    - ``replan_period`` steps have passed.

    Parameters
    ----------
    epsilon, eta_p, safety_radius : as for :class:`papf.planning.planners.ProbabilisticAPF`
    risk_bound : δ, the point risk the route keeps to, in (0, 1)
    look_ahead : [m] along the route
    resolution : the route lattice's spacing [m]; a 60 m square at it may hold at most
        ``max_nodes`` nodes (a larger area takes a coarser lattice)
    """

    epsilon: float = 0.2
    eta_p: float = 20.0
    safety_radius: float = 5.0
    risk_bound: float = 0.05
    look_ahead: float = 3.0
    resolution: float = 0.5
    max_nodes: int = MAX_NODES
    replan_period: int = 50
    replan_shift: float = 0.5
    replan_shrink: float = 0.7
    replan_deviation: float = 2.0
    horizon: float = 5.0
    horizon_points: int = 10
    sweep_points: int = 0
    fade_radius: float = 5.0
    name: str = "papf-guided"
    uses_velocity = True
    keeps_state = True
    routes: list = field(default_factory=list, repr=False, compare=False)

    def __post_init__(self):
        for name in ("epsilon", "eta_p", "safety_radius", "look_ahead", "replan_shift", "replan_deviation",
                     "fade_radius", "horizon"):
            check_positive(getattr(self, name), name)
        for name in ("replan_period", "horizon_points"):
            check_positive_integer(getattr(self, name), name)
        if check_positive_integer(self.max_nodes, "max_nodes") < 4:
            raise ValueError(f"max_nodes must be at least 4, got {self.max_nodes!r}")
        if self.sweep_points != 0:
            check_positive_integer(self.sweep_points, "sweep_points (0: off)")
        check_route_parameters(self.risk_bound, self.resolution, self.max_nodes)
        if not 0 < self.replan_shrink < 1:
            raise ValueError(f"replan_shrink must be in (0, 1), got {self.replan_shrink!r}")
        self.reset()

    def params(self) -> dict:
        """The constructor's arguments (the rows' planner.* columns)."""
        return {k: getattr(self, k) for k in ("epsilon", "eta_p", "safety_radius", "risk_bound", "look_ahead",
                                               "resolution", "max_nodes", "replan_period", "replan_shift",
                                               "replan_shrink", "replan_deviation", "horizon", "horizon_points", "sweep_points",
                                               "fade_radius")}

    def reset(self) -> None:
        """Forget the route (the loop calls this at the start of every episode)."""
        self.route = None
        self.routes = []  # every route planned this episode
        self._basis = None
        self._since = 0
        self._segment = 0

    # --- the global layer ------------------------------------------------------------

    def _stale(self, means, covs, deviation) -> bool:
        if self.route is None or self._since >= self.replan_period or deviation > self.replan_deviation:
            return True
        old_means, old_sigma = self._basis
        if len(old_means) != len(means):
            return True
        if not len(means):
            return False
        if np.max(np.hypot(*(means - old_means).T)) > self.replan_shift:
            return True
        ratio = sigma_major(covs) / old_sigma
        return bool(np.any((ratio < self.replan_shrink) | (ratio > 1.0 / self.replan_shrink)))

    def _plan(self, position, goal, means, covs, velocities, velocity_covs, cross_covs, own_speed):
        route_means, route_covs = means, covs
        moving = _moving(velocities, len(means))
        if moving.size and self.sweep_points:
            motion = velocity_arrays(len(means), velocities, velocity_covs, cross_covs)
            tau = self.horizon * np.arange(1, int(self.sweep_points) + 1) / int(self.sweep_points)
            ahead, spread = predict_beliefs(means[moving], covs[moving], *(a[moving] for a in motion), tau)
            # only where the vehicle could be by then: within its own travel and R_s
            speed = 1.0 if own_speed is None else float(own_speed)
            near = np.hypot(*(ahead - position).transpose(2, 0, 1)) <= speed * tau[None, :] + self.safety_radius
            route_means = np.concatenate([means, ahead[near]])
            route_covs = np.concatenate([covs, spread[near]])
        self.route = plan_route(position, goal, route_means, route_covs, self.safety_radius, self.risk_bound,
                                resolution=self.resolution, max_nodes=int(self.max_nodes))
        self.routes.append(self.route)
        self._basis = (np.array(means, float), sigma_major(covs) if len(means) else _NO_OBSTACLES)
        self._since = 0
        self._segment = 0

    # --- the local layer -------------------------------------------------------------

    def _repulsion(self, position, heading, means, covs, velocities, velocity_covs, cross_covs, own_speed):
        """(n, 2) repulsions and (n,) p_i: eq. (13)'s exact one, and for a moving estimate
        papf-velocity's (the stronger of now and its worst predicted encounter)."""
        p, q, grad = potentials.risk_gradient(position, means, covs, self.safety_radius)
        push = potentials.exact_repulsion(grad, q, self.eta_p)
        moving = _moving(velocities, len(means))
        if moving.size:
            motion = tuple(a[moving] for a in velocity_arrays(len(means), velocities, velocity_covs, cross_covs))
            speed = 1.0 if own_speed is None else float(own_speed)
            push[moving], _ = velocity_repulsion(position, heading, means[moving], covs[moving], motion, speed,
                                                 self.horizon, int(self.horizon_points), self.safety_radius, self.eta_p)
        return push, p

    def _project(self, position):
        """(deviation from the route, arc length of the vehicle's projection on it), searched
        from the segment it was last projected on (one back, so a wobble does not skip)."""
        pts, cum = self.route.points, self.route.cumulative
        if len(pts) < 2:
            return float(np.hypot(*(pts[0] - position))), 0.0
        first = max(self._segment - 1, 0)
        a, b = pts[first:-1], pts[first + 1:]
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", position - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0.0, 1.0)
        closest = a + t[:, None] * ab
        dist = np.hypot(*(closest - position).T)
        k = int(np.argmin(dist))
        self._segment = first + k
        return float(dist[k]), float(cum[first + k] + t[k] * (cum[first + k + 1] - cum[first + k]))

    def _target(self, arc):
        """The point ``look_ahead`` metres along the route past ``arc``, and the route's
        length left beyond it."""
        pts, cum = self.route.points, self.route.cumulative
        s = arc + self.look_ahead
        if s >= cum[-1]:
            return pts[-1], 0.0
        k = int(np.searchsorted(cum, s, side="right")) - 1
        t = (s - cum[k]) / max(cum[k + 1] - cum[k], 1e-12)
        return pts[k] + t * (pts[k + 1] - pts[k]), float(cum[-1] - s)

    def command(self, position, heading, goal, means, covs, rng, velocities=None, velocity_covs=None,
                cross_covs=None, own_speed=None):
        check_estimates(position, goal, means, covs)
        position, goal = np.asarray(position, float), np.asarray(goal, float)
        means = np.asarray(means, float).reshape(-1, 2)
        covs = np.asarray(covs, float).reshape(-1, 2, 2)
        deviation, arc = self._project(position) if self.route is not None else (math.inf, 0.0)
        if self._stale(means, covs, deviation):
            self._plan(position, goal, means, covs, velocities, velocity_covs, cross_covs, own_speed)
            _, arc = self._project(position)
        self._since += 1
        target, beyond = self._target(arc)
        toward = target - position
        distance = float(np.hypot(*toward))
        # eq. (17)'s size, ε ρ, with ρ the route's length left (at least the look-ahead),
        # pointed at the look-ahead point
        pull = self.epsilon * max(distance + beyond, self.look_ahead)
        force = pull * (toward / distance) if distance > 0 else np.zeros(2)
        p = _NO_OBSTACLES
        if len(means):
            push, p = self._repulsion(position, heading, means, covs, velocities, velocity_covs, cross_covs, own_speed)
            # within fade_radius of the goal the repulsion fades with the distance to it
            fade = min(1.0, float(np.hypot(*(goal - position))) / self.fade_radius) ** 2
            force = force + fade * push.sum(axis=0)
        return Command(potentials.heading_from_force(force, heading), force, p)



def _moving(velocities, n) -> np.ndarray:
    """Indices of the estimates faster than MOVING (none without velocities)."""
    if velocities is None or not n:
        return np.zeros(0, int)
    v = np.asarray(velocities, float)
    return np.flatnonzero(np.hypot(v[:, 0], v[:, 1]) > MOVING)
