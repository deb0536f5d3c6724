"""Episode metrics, from the per-step arrays of one episode."""

from __future__ import annotations

import numpy as np


def union_probability(p: np.ndarray) -> np.ndarray:
    """P(any obstacle in the danger zone) = 1 − Π(1 − p_i) for independent obstacles
    (the risk of eq. (7)); p is (steps, n), the result (steps,)."""
    if p.shape[-1] == 0:
        return np.zeros(p.shape[:-1])
    return -np.expm1(np.sum(np.log1p(-np.minimum(p, 1.0)), axis=-1))


def wrap_angle(angle):
    """Angles wrapped to (−π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(angle), 2 * np.pi)


def path_length(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.sum(np.hypot(np.diff(x), np.diff(y))))


def heading_variation(heading: np.ndarray) -> float:
    """Total turning Σ|Δχ| [rad]: a smooth path has little, a fluctuating one much."""
    return float(np.sum(np.abs(wrap_angle(np.diff(heading)))))
