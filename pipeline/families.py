"""Scenario families: procedurally generated worlds, one per replicate.

A family is a recipe with parameters; :meth:`draw` turns one random stream into a
:class:`~papf.pipeline.scenarios.Scenario` whose obstacles carry their beliefs N(μ, Σ) and
their true positions (each truth one draw from its belief). The grid runner draws the world
from the run's world stream (the root seed, the family with its parameters and the
replicate), so that every planner and tracker of a replicate sees the same world.

Every family drives from ``start = (0, 0)`` to ``goal = (length, 0)``; no true obstacle lies
within its collision radius of the start or the goal (a truth drawn there is drawn again).
A belief's standard deviations are σ along its major axis, drawn uniformly from ``sigma``,
and σ / a across it, a drawn uniformly from ``anisotropy``, at a uniformly random angle.

In a spec: ``scenario = { family = "random-static", obstacles = 10 }``; every parameter can
be an axis (``"scenario.obstacles" = [5, 10, 20]``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from papf.core.registry import Registry
from papf.core.validation import check_positive, check_positive_integer
from papf.pipeline.scenarios import ObstaclePrior, Scenario

DANGER_RADIUS = 5.0
COLLISION_RADIUS = 1.0
# attempts at placing one obstacle, or at drawing a truth clear of start and goal
ATTEMPTS = 1000


def _pair(value, name, *, low=0.0, strict=True) -> tuple[float, float]:
    """A (lo, hi) range, or one number for both; each above ``low`` (or at it, unless strict)."""
    values = (value, value) if isinstance(value, (int, float)) and not isinstance(value, bool) else value
    try:
        lo, hi = (float(v) for v in values)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or a [lo, hi] pair, got {value!r}") from None
    bad = (lo <= low or hi <= low) if strict else (lo < low or hi < low)
    if not (math.isfinite(lo) and math.isfinite(hi)) or bad or lo > hi:
        rel = ">" if strict else ">="
        raise ValueError(f"{name} must be a number or a [lo, hi] pair with {rel} {low:g} and lo <= hi, got {value!r}")
    return lo, hi


def _integer(value, name, minimum) -> int:
    """An integer count of at least ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or int(value) != value or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _size(value, name) -> tuple[float, float]:
    """A rectangle's (along, across) size [m], both > 0."""
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be [along, across] in metres, got {value!r}") from None
    if not (math.isfinite(a) and math.isfinite(b) and a > 0 and b > 0):
        raise ValueError(f"{name} must be [along, across] with both > 0, got {value!r}")
    return a, b


def _belief(rng, sigma, anisotropy) -> np.ndarray:
    """A covariance with major-axis σ ~ U(sigma), ratio a ~ U(anisotropy), random angle."""
    major = rng.uniform(*sigma)
    minor = major / rng.uniform(*anisotropy)
    angle = rng.uniform(0.0, math.pi)
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    return rot @ np.diag([major**2, minor**2]) @ rot.T


def _clear_truth(rng, mean, cov, points, radius) -> np.ndarray:
    """A draw from N(mean, cov) farther than ``radius`` from every one of ``points``."""
    chol = np.linalg.cholesky(cov)
    for _ in range(ATTEMPTS):
        truth = mean + chol @ rng.standard_normal(2)
        if all(math.hypot(*(truth - p)) > radius for p in points):
            return truth
    raise ValueError(f"no truth of an obstacle at {tuple(mean)} clear of the start and goal in {ATTEMPTS} draws")


@dataclass(frozen=True)
class _Family:
    """What every family shares: the straight start–goal line and its radii."""

    length: float = 40.0
    max_steps: int = 1500

    moving = False  # whether its obstacles move (a static tracker model cannot follow them)

    def _check_common(self):
        check_positive(self.length, "scenario.length")
        check_positive_integer(self.max_steps, "scenario.max_steps")

    @property
    def start(self):
        return (0.0, 0.0)

    @property
    def goal(self):
        return (float(self.length), 0.0)

    def params(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def key(self) -> str:
        """The family and its parameters as one string: what the world stream is seeded by."""
        return self.name + "(" + ",".join(f"{k}={v!r}" for k, v in sorted(self.params().items())) + ")"

    def _scenario(self, obstacles, rng) -> Scenario:
        ends = (np.array(self.start), np.array(self.goal))
        priors = []
        for mean, cov, extra in obstacles:
            truth = _clear_truth(rng, mean, cov, ends, COLLISION_RADIUS)
            priors.append(ObstaclePrior(tuple(mean), tuple(map(tuple, cov)), truth=tuple(truth), **extra))
        return Scenario(self.name, self.start, self.goal, tuple(priors), danger_radius=DANGER_RADIUS,
                        collision_radius=COLLISION_RADIUS, max_steps=int(self.max_steps), notes=self.key)


def _place(rng, n, box, separation, taken=()) -> list[np.ndarray]:
    """n points uniform in ``box`` ((x0, x1), (y0, y1)), each ``separation`` from the others."""
    points = [(float(q[0]), float(q[1])) for q in taken]
    new = []
    for _ in range(n):
        for _ in range(ATTEMPTS):
            x, y = rng.uniform(*box[0]), rng.uniform(*box[1])
            if all(math.hypot(x - qx, y - qy) >= separation for qx, qy in points):
                break
        else:
            raise ValueError(f"could not place {n} obstacles {separation:g} m apart in {box} in {ATTEMPTS} attempts")
        points.append((x, y))
        new.append(np.array([x, y]))
    return new


def _check_room(n, area, separation, name):
    """Refuse an area that cannot hold n obstacles ``separation`` apart (disks of radius
    separation/2 at the densest packing, 0.9069 of the plane, with the half-disk margin)."""
    if n <= 1 or separation <= 0:
        return
    width, height = area
    room = (width + separation) * (height + separation) * 0.9069
    need = n * math.pi * (separation / 2) ** 2
    if need > room:
        raise ValueError(f"{name}: an area of {width:g} m x {height:g} m cannot hold {n} obstacles "
                         f"{separation:g} m apart")


@dataclass(frozen=True)
class RandomStatic(_Family):
    """``random-static``: ``obstacles`` static obstacles placed uniformly without overlap
    (means at least ``min_separation`` apart) in a rectangle ``area`` = (along, across) [m]
    centred on the start–goal line's midpoint."""

    name = "random-static"
    obstacles: int = 10
    area: tuple = (30.0, 16.0)
    sigma: tuple = (0.3, 1.5)
    anisotropy: tuple = (1.0, 3.0)
    min_separation: float = 3.0

    def __post_init__(self):
        self._check_common()
        check_positive_integer(self.obstacles, "scenario.obstacles")
        area = _size(self.area, "scenario.area")
        object.__setattr__(self, "area", area)
        object.__setattr__(self, "sigma", _pair(self.sigma, "scenario.sigma"))
        object.__setattr__(self, "anisotropy", _pair(self.anisotropy, "scenario.anisotropy", low=1.0, strict=False))
        if not (math.isfinite(self.min_separation) and self.min_separation >= 0):
            raise ValueError(f"scenario.min_separation must be >= 0, got {self.min_separation!r}")
        if area[0] > self.length:
            raise ValueError(f"scenario.area: {area[0]:g} m along the line is longer than the line ({self.length:g} m)")
        _check_room(self.obstacles, area, self.min_separation, "scenario.area")

    def draw(self, rng: np.random.Generator) -> Scenario:
        mid = 0.5 * self.length
        box = ((mid - 0.5 * self.area[0], mid + 0.5 * self.area[0]), (-0.5 * self.area[1], 0.5 * self.area[1]))
        means = _place(rng, self.obstacles, box, self.min_separation)
        return self._scenario([(m, _belief(rng, self.sigma, self.anisotropy), {}) for m in means], rng)


@dataclass(frozen=True)
class GapFamily(_Family):
    """``gap``: a wall of ``obstacles`` (≥ 2) across the start–goal line at ``position`` (a
    fraction of the line), leaving on the line a gap whose width, the distance between the
    means of the two obstacles flanking it, is ``width`` in units of 2 R_s (below 1 their
    danger zones overlap: case 2's O1–O2 at 0.6); further wall obstacles continue outwards
    every ``spacing`` m. The gap's centre is offset across the line by U(``offset``) [m];
    ``clutter`` more obstacles lie at random beside the line, at least R_s from it."""

    name = "gap"
    width: float = 1.0
    obstacles: int = 2
    spacing: float = 3.0
    position: float = 0.5
    offset: tuple = (-1.0, 1.0)
    clutter: int = 0
    sigma: tuple = (0.3, 1.0)
    anisotropy: tuple = (1.0, 2.0)

    def __post_init__(self):
        self._check_common()
        check_positive(self.width, "scenario.width")
        _integer(self.obstacles, "scenario.obstacles of a gap", 2)
        check_positive(self.spacing, "scenario.spacing")
        if not 0 < self.position < 1:
            raise ValueError(f"scenario.position must be in (0, 1), got {self.position!r}")
        object.__setattr__(self, "offset", _pair(self.offset, "scenario.offset", low=-math.inf, strict=False))
        _integer(self.clutter, "scenario.clutter", 0)
        object.__setattr__(self, "sigma", _pair(self.sigma, "scenario.sigma"))
        object.__setattr__(self, "anisotropy", _pair(self.anisotropy, "scenario.anisotropy", low=1.0, strict=False))

    def draw(self, rng: np.random.Generator) -> Scenario:
        x = self.position * self.length
        centre = rng.uniform(*self.offset)
        half = 0.5 * self.width * 2 * DANGER_RADIUS
        ys = [centre - half, centre + half]
        for k in range(self.obstacles - 2):  # alternately below and above
            side = -1 if k % 2 == 0 else 1
            ys.append((ys[0] if side < 0 else ys[1]) + side * self.spacing * (k // 2 + 1))
        means = [np.array([x, y]) for y in ys]
        box = ((0.15 * self.length, 0.85 * self.length), (-3 * DANGER_RADIUS, 3 * DANGER_RADIUS))
        clutter = []
        for _ in range(self.clutter):
            for _ in range(ATTEMPTS):
                (p,) = _place(rng, 1, box, self.spacing, taken=means + clutter)
                if abs(p[1]) >= DANGER_RADIUS:
                    break
            else:
                raise ValueError(f"could not place {self.clutter} clutter obstacles beside the line")
            clutter.append(p)
        obstacles = [(m, _belief(rng, self.sigma, self.anisotropy), {}) for m in means + clutter]
        return self._scenario(obstacles, rng)


@dataclass(frozen=True)
class RandomMoving(_Family):
    """``random-moving``: ``static`` obstacles as in ``random-static``, and ``movers`` that
    cross the start–goal line at random: each reaches the line at the point the vehicle
    (at ``vehicle_speed``) reaches at a time ~ U(``cross_time``) [s], with a speed
    ~ U(``speed``) [m/s] at an angle to the line ~ U(``angle``) [rad] (either side), with
    constant velocity or, with ``acceleration`` > 0, a random acceleration of that standard
    deviation [m/s²]. A mover's velocity belief is its true velocity with σ_v
    (``velocity_sigma``, m/s per axis)."""

    name = "random-moving"
    moving = True
    static: int = 3
    movers: int = 2
    area: tuple = (30.0, 16.0)
    sigma: tuple = (0.3, 1.0)
    anisotropy: tuple = (1.0, 2.0)
    min_separation: float = 3.0
    cross_time: tuple = (10.0, 30.0)
    speed: tuple = (0.5, 2.0)
    angle: tuple = (0.5, 2.6)
    acceleration: float = 0.0
    velocity_sigma: float = 0.1
    vehicle_speed: float = 1.0

    def __post_init__(self):
        self._check_common()
        _integer(self.static, "scenario.static", 0)
        check_positive_integer(self.movers, "scenario.movers")
        area = _size(self.area, "scenario.area")
        object.__setattr__(self, "area", area)
        object.__setattr__(self, "sigma", _pair(self.sigma, "scenario.sigma"))
        object.__setattr__(self, "anisotropy", _pair(self.anisotropy, "scenario.anisotropy", low=1.0, strict=False))
        object.__setattr__(self, "cross_time", _pair(self.cross_time, "scenario.cross_time"))
        object.__setattr__(self, "speed", _pair(self.speed, "scenario.speed"))
        angle = _pair(self.angle, "scenario.angle")
        if angle[1] >= math.pi:
            raise ValueError(f"scenario.angle must lie in (0, π), got {self.angle!r}")
        object.__setattr__(self, "angle", angle)
        if not (math.isfinite(self.acceleration) and self.acceleration >= 0):
            raise ValueError(f"scenario.acceleration must be >= 0, got {self.acceleration!r}")
        check_positive(self.velocity_sigma, "scenario.velocity_sigma")
        check_positive(self.vehicle_speed, "scenario.vehicle_speed")
        if not (math.isfinite(self.min_separation) and self.min_separation >= 0):
            raise ValueError(f"scenario.min_separation must be >= 0, got {self.min_separation!r}")
        _check_room(int(self.static), area, self.min_separation, "scenario.area")

    def draw(self, rng: np.random.Generator) -> Scenario:
        mid = 0.5 * self.length
        box = ((mid - 0.5 * self.area[0], mid + 0.5 * self.area[0]), (-0.5 * self.area[1], 0.5 * self.area[1]))
        obstacles = [(m, _belief(rng, self.sigma, self.anisotropy), {}) for m in _place(rng, int(self.static), box,
                                                                                       self.min_separation)]
        vcov = ((self.velocity_sigma**2, 0.0), (0.0, self.velocity_sigma**2))
        for _ in range(self.movers):
            t = rng.uniform(*self.cross_time)
            crossing = np.array([min(self.vehicle_speed * t, self.length), 0.0])
            heading = rng.uniform(*self.angle) * (1 if rng.random() < 0.5 else -1)
            velocity = rng.uniform(*self.speed) * np.array([math.cos(heading), math.sin(heading)])
            start = crossing - velocity * t
            extra = {"velocity": tuple(velocity), "velocity_cov": vcov, "acceleration_noise": float(self.acceleration)}
            obstacles.append((start, _belief(rng, self.sigma, self.anisotropy), extra))
        return self._scenario(obstacles, rng)


def is_family(scenario) -> bool:
    """Whether a cell's scenario is a family (its world drawn per replicate) rather than a
    :class:`~papf.pipeline.scenarios.Scenario`."""
    return isinstance(scenario, _Family)


FAMILIES = Registry("scenario family", {"random-static": RandomStatic, "gap": GapFamily, "random-moving": RandomMoving})


def make_family(name: str, **params):
    """A family by name with its parameters (a ValueError names an unknown one)."""
    return FAMILIES.build(name, **params)
