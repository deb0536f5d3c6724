"""Motion models of a tracked obstacle: transition F(dt) and process noise Q(dt)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from papf.core.registry import Registry
from papf.core.validation import check_positive


@dataclass(frozen=True)
class StaticModel:
    """A static obstacle as a random walk: x = (x, y), F = I, Q = q dt I.

    q [m²/s] is small: it only keeps the filter from becoming overconfident."""

    q: float = 1e-6
    dim: int = 2
    name: str = "static"

    def __post_init__(self):
        check_positive(self.q, "static model q")

    def F(self, dt: float) -> np.ndarray:
        return np.eye(2)

    def Q(self, dt: float) -> np.ndarray:
        return self.q * dt * np.eye(2)

    has_velocity = False  # the state is the position only

    def initial(self, position, position_cov, velocity=None, velocity_cov=None):
        """(x0, P0) from a position belief (a velocity belief, if given, is not part of the state)."""
        return np.asarray(position, float).copy(), np.asarray(position_cov, float).copy()


@dataclass(frozen=True)
class ConstantVelocityModel:
    """Nearly constant velocity: x = (x, y, vx, vy), white-noise acceleration of spectral
    density q [m²/s³] (the continuous Wiener process acceleration model).

    initial_speed_sigma [m/s] is the velocity uncertainty of a track started from a position."""

    q: float = 0.05
    initial_speed_sigma: float = 2.0
    dim: int = 4
    name: str = "constant-velocity"

    def __post_init__(self):
        check_positive(self.q, "constant-velocity model q")
        check_positive(self.initial_speed_sigma, "initial_speed_sigma")

    def F(self, dt: float) -> np.ndarray:
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        return F

    def Q(self, dt: float) -> np.ndarray:
        block = self.q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
        Q = np.zeros((4, 4))
        Q[np.ix_([0, 2], [0, 2])] = block
        Q[np.ix_([1, 3], [1, 3])] = block
        return Q

    has_velocity = True  # the state is (x, y, vx, vy)

    def initial(self, position, position_cov, velocity=(0.0, 0.0), velocity_cov=None):
        x = np.concatenate([np.asarray(position, float), np.asarray(velocity, float)])
        P = np.zeros((4, 4))
        P[:2, :2] = position_cov
        P[2:, 2:] = (np.eye(2) * self.initial_speed_sigma**2 if velocity_cov is None
                     else np.asarray(velocity_cov, float))
        return x, P


MODELS = Registry("model", {"static": StaticModel, "constant-velocity": ConstantVelocityModel})
