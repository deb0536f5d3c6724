"""Angle wrapping, written once: the array form and the scalar form of the per-step loops."""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def wrap_angle(angle):
    """Angles (any array shape) wrapped to (−π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, float), 2.0 * np.pi)


def wrap_float(angle: float) -> float:
    """One angle wrapped to (−π, π] as :func:`wrap_angle` wraps it, bit for bit (Python's
    float ``%`` is NumPy's ``mod``), without NumPy's per-call cost."""
    return math.pi - (math.pi - angle) % TWO_PI


def wrap_scalar(angle: float) -> float:
    """One angle wrapped to [−π, π] (IEEE remainder: ±π both possible), without NumPy's
    per-call cost; for the loops that wrap one number per step."""
    return math.remainder(angle, TWO_PI)
