"""Planners: obstacle estimates (μ, Σ) and the goal in, a heading command out.

Every planner implements the :class:`papf.core.planner.Planner` protocol (``Command`` and
``Planner`` are importable from here too); the step is vectorised over obstacles.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from papf.planning import potentials
from papf.planning.collision import collision_probability, risk_and_gradient
from papf.planning.point_risk import first_bounded_heading
from papf.planning.prediction import predict_beliefs, velocity_arrays
from papf.core.planner import Command, Planner
from papf.core.validation import check_positive
from papf.planning.validation import check_estimates


_NO_OBSTACLES = np.zeros(0)


def _check_look_ahead(planner) -> None:
    """The parameters every look-ahead planner has: R_s, horizon, its points, and speed."""
    check_positive(planner.safety_radius, "safety_radius")
    check_positive(planner.horizon, "horizon")
    if int(planner.horizon_points) != planner.horizon_points or planner.horizon_points < 1:
        raise ValueError(f"horizon_points must be a positive integer, got {planner.horizon_points!r}")
    if planner.speed is not None:
        check_positive(planner.speed, "speed")


def _own_speed(configured, reported) -> float:
    """The vehicle speed a look-ahead assumes: the configured one, else the one the episode
    reports, else 1 m/s (eq. (5)'s u)."""
    if configured is not None:
        return float(configured)
    return 1.0 if reported is None else float(reported)


@dataclass(frozen=True)
class ProbabilisticAPF(Planner):
    """The paper's probability-based APF: eq. (13), eq. (16) read at δ = 0, eq. (17), eq. (18) and eq. (19).

    With ``exact=True`` the repulsion is the exact negative gradient of eq. (13),
    −η_p/(1 − p) ∇p (not in the paper; registered as ``papf-exact``).

    Parameters
    ----------
    epsilon : attraction gain ε of eq. (17)
    eta_p : repulsion gain η_p of eq. (13)
    safety_radius : R_s of eq. (6) [m]
    """

    epsilon: float = 0.2
    eta_p: float = 20.0
    safety_radius: float = 5.0
    exact: bool = False

    def __post_init__(self):
        check_positive(self.epsilon, "epsilon")
        check_positive(self.eta_p, "eta_p")
        check_positive(self.safety_radius, "safety_radius")

    @property
    def name(self) -> str:
        return "papf-exact" if self.exact else "papf"

    def command(self, position, heading, goal, means, covs, rng):
        # (eq. (12) checks the estimates: a NaN mean is its ValueError, as for every planner)
        p = _NO_OBSTACLES
        if not len(means):
            force = potentials.attraction_force(position, goal, self.epsilon)
        elif self.exact:
            p, q, grad = potentials.risk_gradient(position, means, covs, self.safety_radius)
            repulsion = potentials.exact_repulsion(grad, q, self.eta_p)
            # eq. (18): F_total = F_att + Σ F_rep,i
            force = potentials.attraction_force(position, goal, self.epsilon) + repulsion.sum(axis=0)
        else:
            # eq. (12), eq. (17) + eq. (16) summed, eq. (18): one compiled call
            force, p = potentials.paper_step(position, goal, means, covs, self.safety_radius, self.epsilon, self.eta_p)
        return Command(potentials.heading_from_force(force, heading), force, p)


@dataclass(frozen=True)
class ClassicAPF(Planner):
    """The paper's baseline: Khatib repulsion, eq. (3), and the attraction of eq. (17).

    It needs a point position per obstacle: each step it draws one fresh sample of each
    obstacle from N(μ, Σ) with the episode's generator (the paper's "sample-based
    approach", read as a noisy measurement per step).

    Parameters
    ----------
    epsilon : attraction gain ε
    eta : repulsion gain η of eq. (3)
    influence_range : ρ0 of eq. (3) [m]
    """

    epsilon: float = 0.2
    eta: float = 600.0
    influence_range: float = 15.0
    name: str = "apf"

    def __post_init__(self):
        check_positive(self.epsilon, "epsilon")
        check_positive(self.eta, "eta")
        check_positive(self.influence_range, "influence_range")

    def command(self, position, heading, goal, means, covs, rng):
        check_estimates(position, goal, means, covs)  # a NaN mean would be a NaN sample, heading 0
        force = potentials.attraction_force(position, goal, self.epsilon)
        if len(means):
            # one draw per obstacle: μ + L z with Σ = L Lᵀ (vectorised Cholesky of 2×2)
            z = rng.standard_normal((len(means), 2))
            l11 = np.sqrt(covs[:, 0, 0])
            l21 = covs[:, 1, 0] / l11
            l22 = np.sqrt(covs[:, 1, 1] - l21 * l21)
            samples = means + np.stack([l11 * z[:, 0], l21 * z[:, 0] + l22 * z[:, 1]], axis=-1)
            force = force + potentials.khatib_repulsion(position, samples, self.eta, self.influence_range).sum(axis=0)
        return Command(potentials.heading_from_force(force, heading), force, None)


@functools.lru_cache(maxsize=16)
def _fan_offsets(candidates: int) -> np.ndarray:
    """A fan's heading offsets from the goal direction over the full circle, the closest to
    the goal first (read-only: shared by every step of every planner of that size)."""
    offsets = np.linspace(-np.pi, np.pi, candidates, endpoint=False)
    offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]
    offsets.setflags(write=False)
    return offsets


@dataclass(frozen=True)
class RiskSampling(Planner):
    """A risk-bounded sampling baseline (the "discretised commands" family of the paper's
    introduction).

    Each step a fan of ``candidates`` headings around the goal direction is rolled out in a
    straight line at ``speed`` over ``horizon`` seconds; at ``horizon_points`` times along
    each rollout the risk of the union, 1 − Π(1 − p_i) with p_i from eq. (12), is
    evaluated, and a heading's risk is its worst one. Headings whose risk exceeds
    ``risk_bound`` (δ) are discarded and the one closest to the goal direction is taken;
    when none is admissible, the least risky one. Vectorised over candidates, times and
    obstacles (one call of the probability for all of them).

    Parameters
    ----------
    candidates : headings in the fan (spread over the full circle)
    horizon : look-ahead [s]
    horizon_points : evaluation times along the look-ahead
    risk_bound : δ, the admissible risk
    safety_radius : R_s [m]
    speed : the speed the rollouts assume [m/s]; None (the default) takes the vehicle's
        current speed as the episode reports it (``own_speed``), else 1 m/s

    Moving obstacles are predicted along with the rollouts (constant velocity, the
    covariance growing as in :func:`papf.planning.prediction.predict_beliefs`); static ones
    stay where they are.
    """

    candidates: int = 36
    horizon: float = 3.0
    horizon_points: int = 6
    risk_bound: float = 0.05
    safety_radius: float = 5.0
    speed: float | None = None
    name: str = "risk-sampling"
    uses_velocity = True

    def __post_init__(self):
        if int(self.candidates) != self.candidates or self.candidates < 3:
            raise ValueError(f"candidates must be an integer >= 3, got {self.candidates!r}")
        _check_look_ahead(self)
        if not 0 < self.risk_bound < 1:
            raise ValueError(f"risk_bound must be in (0, 1), got {self.risk_bound!r}")

    def command(self, position, heading, goal, means, covs, rng, velocities=None, velocity_covs=None,
                cross_covs=None, own_speed=None):
        check_estimates(position, goal, means, covs)
        to_goal = np.asarray(goal, float) - np.asarray(position, float)
        goal_heading = float(np.arctan2(to_goal[1], to_goal[0]))
        headings = goal_heading + _fan_offsets(int(self.candidates))
        if not len(means):
            return Command(goal_heading, to_goal, _NO_OBSTACLES)
        p_now, _ = potentials.relative_risk(position, means, covs, self.safety_radius)
        times = self.horizon * np.arange(1, int(self.horizon_points) + 1) / int(self.horizon_points)
        direction = np.stack([np.cos(headings), np.sin(headings)], axis=-1)
        steps = _own_speed(self.speed, own_speed) * times  # (H,): the distance driven by each time
        motion = velocity_arrays(len(means), velocities, velocity_covs, cross_covs)
        if not any(a.any() for a in motion):
            ahead, spread = means[None, :, :], covs[None, :]  # static: (1, N, 2), (1, N, 2, 2)
        else:
            ahead, spread = predict_beliefs(means, covs, *motion, times)
            ahead, spread = np.swapaxes(ahead, 0, 1), np.swapaxes(spread, 0, 1)  # (H, N, 2), (H, N, 2, 2)
        # An upper bound on each rollout's risk first (point_risk.case_bound), heading by
        # heading: the first heading whose bound is within δ is admissible, and only the
        # headings before it need eq. (12) to know whether one of them is (all of them when
        # none is)
        first = first_bounded_heading(np.asarray(position, float), steps, direction, np.ascontiguousarray(ahead),
                                      np.ascontiguousarray(spread), float(self.safety_radius), float(self.risk_bound))
        chosen = None
        if first:
            # one flat batch (the compiled fast path): every (candidate, time, obstacle) case
            # of the headings before it
            future = position + steps[None, :, None] * direction[:first, None, :]  # (first, H, 2)
            rel = ahead[None] - future[:, :, None, :]  # (first, H, N, 2)
            flat_cov = np.broadcast_to(spread[None], rel.shape[:-1] + (2, 2)).reshape(-1, 2, 2)
            p = collision_probability(rel.reshape(-1, 2), flat_cov, self.safety_radius).reshape(rel.shape[:-1])
            risk = 1.0 - np.prod(1.0 - p, axis=-1).min(axis=-1)  # worst time along each rollout
            admissible = np.flatnonzero(risk <= self.risk_bound)
            if admissible.size:
                chosen = float(headings[int(admissible[0])])
            elif first == len(headings):  # none is admissible: the least risky
                chosen = float(headings[int(np.argmin(risk))])
        if chosen is None:
            chosen = float(headings[first])
        return Command(chosen, np.array([np.cos(chosen), np.sin(chosen)]), p_now)


@dataclass(frozen=True)
class VelocityAwarePAPF(Planner):
    """The PAPF with velocity in the probability model (the paper's proposed next step).

    Each obstacle's position relative to the vehicle is predicted over the next ``horizon``
    seconds: the relative mean moves with the relative velocity (the obstacle's estimate
    minus the vehicle's current velocity, ``speed`` along its heading) and the covariance
    grows with the velocity uncertainty, Σ(τ) = Σ_pp + τ(Σ_pv + Σ_vp) + τ² Σ_vv (the
    position block of F(τ) P F(τ)ᵀ for constant velocity). The risk of an obstacle is that
    of the most dangerous time τ* among ``horizon_points`` + 1 times from now: acting on the
    worst predicted encounter, not the present one, is what lets the vehicle give way
    before a crossing obstacle arrives.

    The repulsion of an obstacle is the exact one of eq. (13), −η_p/(1 − p) ∇_p p, at the
    present or at τ*, whichever is stronger (a shift of the vehicle's position shifts
    every predicted relative position alike, so ∇_p is the gradient in the relative
    position). The present is not optional: at the worst time of a straight-line
    prediction the predicted vehicle passes closest to the obstacle, so when it heads
    straight at one the gradient at τ* vanishes (the centre of the Gaussian is a maximum
    of p) and the τ* term alone lets it drive in. For a static obstacle and a vehicle at
    rest it is ``papf-exact``.

    Parameters
    ----------
    epsilon, eta_p, safety_radius : as for :class:`ProbabilisticAPF`
    horizon : look-ahead [s]
    horizon_points : predicted times after now
    speed : the vehicle's speed for the prediction [m/s]; None (the default) takes the
        speed the episode reports (``own_speed``, the vehicle's current speed), else 1 m/s
    """

    epsilon: float = 0.2
    eta_p: float = 20.0
    safety_radius: float = 5.0
    horizon: float = 5.0
    horizon_points: int = 10
    speed: float | None = None
    name: str = "papf-velocity"
    uses_velocity = True

    def __post_init__(self):
        check_positive(self.epsilon, "epsilon")
        check_positive(self.eta_p, "eta_p")
        _check_look_ahead(self)

    def command(self, position, heading, goal, means, covs, rng, velocities=None, velocity_covs=None,
                cross_covs=None, own_speed=None):
        check_estimates(position, goal, means, covs)
        force = potentials.attraction_force(position, goal, self.epsilon)
        n = len(means)
        if not n:
            return Command(potentials.heading_from_force(force, heading), force, _NO_OBSTACLES)
        present, p_now = velocity_repulsion(position, heading, means, covs,
                                            velocity_arrays(n, velocities, velocity_covs, cross_covs),
                                            _own_speed(self.speed, own_speed), self.horizon, int(self.horizon_points),
                                            self.safety_radius, self.eta_p)
        force = force + present.sum(axis=0)
        return Command(potentials.heading_from_force(force, heading), force, p_now)


def velocity_repulsion(position, heading, means, covs, motion, speed, horizon, horizon_points, safety_radius, eta_p):
    """(n, 2) repulsions and (n,) present p_i of :class:`VelocityAwarePAPF`: per obstacle the
    stronger of the exact eq. (13) repulsion now and at its worst predicted encounter
    within ``horizon`` seconds (``horizon_points`` + 1 times), the vehicle moving at
    ``speed`` along ``heading``; ``motion`` the (velocities, velocity_covs, cross_covs)."""
    n = len(means)
    tau = horizon * np.arange(horizon_points + 1) / horizon_points  # (K,)
    own = speed * np.array([np.cos(heading), np.sin(heading)])
    predicted, cov_t = predict_beliefs(means, covs, *motion, tau)  # (N, K, 2), (N, K, 2, 2)
    rel = predicted - position - own * tau[None, :, None]  # relative to the vehicle's predicted position
    # (N, K): one flat batch, the planner's fast call
    p = collision_probability(rel.reshape(-1, 2), cov_t.reshape(-1, 2, 2), safety_radius).reshape(rel.shape[:-1])
    worst = np.argmax(p, axis=1)
    ahead = np.flatnonzero(worst > 0)
    rows = np.concatenate([np.arange(n), ahead])  # the present of every obstacle, then the worst times ahead
    times = np.concatenate([np.zeros(n, int), worst[ahead]])
    rel_w, cov_w = np.ascontiguousarray(rel[rows, times]), np.ascontiguousarray(cov_t[rows, times])
    _, q_w, grad = risk_and_gradient(rel_w, cov_w, safety_radius)
    push = potentials.exact_repulsion(grad, q_w, eta_p)
    present, later = push[:n], push[n:]
    stronger = np.hypot(*later.T) > np.hypot(*present[ahead].T)
    present[ahead[stronger]] = later[stronger]  # per obstacle the stronger of the two
    return present, p[:, 0].copy()
