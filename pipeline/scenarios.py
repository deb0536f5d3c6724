"""Scenarios: start, goal and obstacles with their prior Gaussian beliefs (μ, Σ)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from papf.core.registry import Registry
from papf.core.validation import check_positive
from papf.planning.validation import check_covariance, check_semidefinite, check_vectors


@dataclass(frozen=True)
class ObstaclePrior:
    """An obstacle's position belief N(mean, cov) [m, m²].

    truth : its true position, if fixed; otherwise each episode draws it from the belief
        (so the belief is the prior and the world one draw from it)
    velocity : mean velocity [m/s]; the obstacle moves with constant velocity
    velocity_cov : covariance of the velocity [m²/s²], positive semi-definite; the true
        velocity is drawn from N(velocity, velocity_cov) (None: exactly ``velocity``)
    acceleration_noise : standard deviation of a white random acceleration of the truth
        [m/s²] (0: exactly constant velocity)
    """

    mean: tuple[float, float]
    cov: tuple[tuple[float, float], tuple[float, float]]
    truth: tuple[float, float] | None = None
    velocity: tuple[float, float] = (0.0, 0.0)
    velocity_cov: tuple[tuple[float, float], tuple[float, float]] | None = None
    acceleration_noise: float = 0.0

    def __post_init__(self):
        mean = check_vectors(self.mean, "obstacle mean")
        cov = check_covariance(self.cov, "obstacle cov")
        if mean.shape != (2,) or cov.shape != (2, 2):
            raise ValueError(f"obstacle mean must be (2,) and cov (2, 2), got {mean.shape}, {cov.shape}")
        object.__setattr__(self, "mean", tuple(float(v) for v in mean))
        object.__setattr__(self, "cov", tuple(tuple(float(v) for v in row) for row in cov))
        if self.truth is not None:
            truth = check_vectors(self.truth, "obstacle truth")
            if truth.shape != (2,):
                raise ValueError(f"obstacle truth must be a point (x, y), got shape {truth.shape}")
            object.__setattr__(self, "truth", (float(truth[0]), float(truth[1])))
        velocity = check_vectors(self.velocity, "obstacle velocity")
        if velocity.shape != (2,):
            raise ValueError(f"obstacle velocity must be (vx, vy), got shape {velocity.shape}")
        object.__setattr__(self, "velocity", (float(velocity[0]), float(velocity[1])))
        if self.velocity_cov is not None:
            vcov = check_semidefinite(self.velocity_cov, "obstacle velocity_cov")
            object.__setattr__(self, "velocity_cov", tuple(tuple(float(v) for v in row) for row in vcov))
        if not (np.isfinite(self.acceleration_noise) and self.acceleration_noise >= 0):
            raise ValueError(f"obstacle acceleration_noise must be >= 0, got {self.acceleration_noise!r}")

    @property
    def moving(self) -> bool:
        return self.velocity != (0.0, 0.0) or self.velocity_cov is not None or self.acceleration_noise > 0


@dataclass(frozen=True)
class Scenario:
    """Where the vehicle starts, where it goes, and what is in the way.

    danger_radius : R_s of eq. (6) used for the reported probability of collision [m]
    collision_radius : a true obstacle this close is a collision, which ends the episode [m]
    goal_tolerance : the goal counts as reached within this distance [m]
    max_steps : the episode ends with ``timeout`` after this many steps
    """

    name: str
    start: tuple[float, float]
    goal: tuple[float, float]
    obstacles: tuple[ObstaclePrior, ...]
    danger_radius: float = 5.0
    collision_radius: float = 1.0
    goal_tolerance: float = 0.5
    max_steps: int = 1500
    start_heading: float | None = None
    notes: str = field(default="", compare=False)

    def __post_init__(self):
        for label in ("start", "goal"):
            value = check_vectors(getattr(self, label), label)
            if value.shape != (2,):
                raise ValueError(f"{label} must be a point (x, y), got shape {value.shape}")
            object.__setattr__(self, label, (float(value[0]), float(value[1])))
        check_positive(self.danger_radius, "danger_radius")
        check_positive(self.collision_radius, "collision_radius")
        check_positive(self.goal_tolerance, "goal_tolerance")
        if int(self.max_steps) != self.max_steps or self.max_steps <= 0:
            raise ValueError(f"max_steps must be a positive integer, got {self.max_steps!r}")
        object.__setattr__(self, "obstacles", tuple(self.obstacles))

    @property
    def means(self) -> np.ndarray:
        return np.array([o.mean for o in self.obstacles], dtype=float).reshape(-1, 2)

    @property
    def covs(self) -> np.ndarray:
        return np.array([o.cov for o in self.obstacles], dtype=float).reshape(-1, 2, 2)

    def draw_truth(self, rng: np.random.Generator) -> np.ndarray:
        """True obstacle positions (n, 2): the fixed ones, and one draw from N(μ, Σ) for the rest."""
        truth = np.empty((len(self.obstacles), 2))
        for i, obstacle in enumerate(self.obstacles):
            if obstacle.truth is not None:
                truth[i] = obstacle.truth
            else:
                truth[i] = np.asarray(obstacle.mean) + np.linalg.cholesky(np.asarray(obstacle.cov)) @ rng.standard_normal(2)
        return truth

    @property
    def heading0(self) -> float:
        """Initial heading: given, or straight at the goal."""
        if self.start_heading is not None:
            return float(self.start_heading)
        return float(np.arctan2(self.goal[1] - self.start[1], self.goal[0] - self.start[0]))


# The paper's obstacles (section "Numerical simulation").
O1 = ObstaclePrior((12.0, 9.0), ((3.6, 1.2), (1.2, 2.4)))
O2 = ObstaclePrior((12.0, 15.0), ((3.6, -1.2), (-1.2, 2.4)))
# Printed as [[3.6, -1.2], [-2, 2.4]], which is not symmetric and so not a covariance; we
# read it as O2's matrix (docs/paper-notes.md). ObstaclePrior rejects the printed one.
PRINTED_O3_COVARIANCE = ((3.6, -1.2), (-2.0, 2.4))
O3 = ObstaclePrior((20.0, 28.0), ((3.6, -1.2), (-1.2, 2.4)))

# The paper gives no start or goal; (0, 0) → (30, 30) is our assumption (docs/paper-notes.md).
PAPER_START = (0.0, 0.0)
PAPER_GOAL = (30.0, 30.0)

SCENARIOS = Registry("scenario", sort_known=True, entries={
    "paper-case1": Scenario("paper-case1", PAPER_START, PAPER_GOAL, (O1,),
                            notes="case 1 of the paper: O1 alone"),
    "paper-case2": Scenario("paper-case2", PAPER_START, PAPER_GOAL, (O1, O2, O3),
                            notes="case 2 of the paper: O1, O2, O3 (O3's Σ corrected)"),
    # a wall of five obstacles straight across the line to the goal, symmetric about it: in
    # front of it the attraction and the repulsions cancel, and the outer obstacles push a
    # vehicle that strays sideways back onto the line, so for the classic APF this is a
    # true local minimum (a stable one, which its per-step sampling noise does not shake),
    # not a saddle (one obstacle, or a row of three, is a saddle that noise escapes)
    "apf-trap": Scenario("apf-trap", (0.0, 0.0), (30.0, 0.0),
                         tuple(ObstaclePrior((15.0, y), ((0.01, 0.0), (0.0, 0.01)), truth=(15.0, y))
                               for y in (-6.0, -3.0, 0.0, 3.0, 6.0)),
                         max_steps=900, notes="a symmetric wall of five obstacles across the line to the goal"),
})


def _moving(mean, velocity, cov=((0.5, 0.0), (0.0, 0.5)), velocity_cov=((0.02, 0.0), (0.0, 0.02))):
    return ObstaclePrior(mean, cov, velocity=velocity, velocity_cov=velocity_cov)


# Moving obstacles: the vehicle goes from (0, 0) to (40, 0) at 1 m/s; each moving obstacle
# goes at 2 m/s, twice the vehicle's speed, and would meet it around t = 13–20 s if neither
# gave way. A planner that sees only where an obstacle is now reacts late to one this fast.
_EAST = dict(start=(0.0, 0.0), goal=(40.0, 0.0), max_steps=900)
MOVING_SCENARIOS = Registry("scenario", sort_known=True, entries={
    "crossing": Scenario("crossing", obstacles=(_moving((20.0, -40.0), (0.0, 2.0)),), **_EAST,
                         notes="an obstacle crossing the path from the right at 2 m/s"),
    "head-on": Scenario("head-on", obstacles=(_moving((60.0, 0.5), (-2.0, 0.0)),), **_EAST,
                        notes="an obstacle coming straight at the vehicle at 2 m/s"),
    "overtaking": Scenario("overtaking", obstacles=(_moving((-12.0, 0.5), (2.0, 0.0)),), **_EAST,
                           notes="a faster obstacle coming up from behind at 2 m/s to overtake"),
    "mixed": Scenario("mixed", obstacles=(ObstaclePrior((12.0, 3.0), ((2.0, 0.5), (0.5, 1.5))),
                                          _moving((26.0, 52.0), (0.0, -2.0))), **_EAST,
                      notes="a static obstacle, then one crossing from the left at 2 m/s"),
})
SCENARIOS = SCENARIOS | MOVING_SCENARIOS


def get_scenario(name: str) -> Scenario:
    """The registered scenario of that name."""
    return SCENARIOS.lookup(name)
