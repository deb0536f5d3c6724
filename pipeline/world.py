"""The true world of an episode: obstacle positions, moving with their true velocities."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def nearest_squared(positions, x, y):
    """The least squared distance from (x, y) to the rows of ``positions`` (n, 2); inf
    when there are none."""
    best = math.inf
    for i in range(positions.shape[0]):
        dx, dy = positions[i, 0] - x, positions[i, 1] - y
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
    return best


class World:
    """True obstacle positions (n, 2) at the current time.

    At the start, positions are drawn from the scenario's beliefs (or taken as given) and
    velocities from N(velocity, velocity_cov); each step the obstacles move with constant
    velocity, and where ``acceleration_noise`` is set the velocity takes a random
    acceleration. A static scenario draws nothing more than its positions.
    """

    def __init__(self, scenario, rng: np.random.Generator):
        self._rng = rng
        self.positions = scenario.draw_truth(rng)
        obstacles = scenario.obstacles
        self.moving = any(o.moving for o in obstacles)
        self.velocities = np.zeros_like(self.positions)
        self._accel = np.array([o.acceleration_noise for o in obstacles], float).reshape(-1)
        for i, o in enumerate(obstacles):
            self.velocities[i] = o.velocity
            if o.velocity_cov is not None:
                w, v = np.linalg.eigh(np.asarray(o.velocity_cov))
                self.velocities[i] += v @ (np.sqrt(np.maximum(w, 0.0)) * rng.standard_normal(2))

    def advance(self, dt: float) -> None:
        if not self.moving:
            return
        self.positions = self.positions + self.velocities * dt
        if self._accel.any():
            self.velocities = self.velocities + (self._accel[:, None] * dt) * self._rng.standard_normal(self.velocities.shape)
