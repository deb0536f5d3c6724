"""Range/bearing measurement geometry as pure vectorised functions.

A pose is (x, y, heading) [m, m, rad]; a measurement z = (r, b) is the range [m] and the
bearing relative to the sensor's heading [rad], wrapped to (−π, π].
"""

from __future__ import annotations

import math

import numpy as np

from papf.core.angles import wrap_angle, wrap_float, wrap_scalar

# Below this range the bearing of a point is undefined; Jacobians use it as a floor.
MIN_RANGE = 0.05


def range_bearing(positions, pose):
    """h(x): (n, 2) positions → (n, 2) measurements (r, b) seen from ``pose``."""
    positions = np.asarray(positions, float).reshape(-1, 2)
    dx, dy = positions[:, 0] - pose[0], positions[:, 1] - pose[1]
    return np.stack([np.hypot(dx, dy), wrap_angle(np.arctan2(dy, dx) - pose[2])], axis=-1)


def range_bearing_jacobian(positions, pose):
    """H = ∂h/∂(x, y): (n, 2, 2), with the range floored at MIN_RANGE.

    H = [[dx/r, dy/r], [−dy/r², dx/r²]].
    """
    positions = np.asarray(positions, float).reshape(-1, 2)
    dx, dy = positions[:, 0] - pose[0], positions[:, 1] - pose[1]
    r = np.maximum(np.hypot(dx, dy), MIN_RANGE)
    H = np.empty((positions.shape[0], 2, 2))
    H[:, 0, 0], H[:, 0, 1] = dx / r, dy / r
    H[:, 1, 0], H[:, 1, 1] = -dy / r**2, dx / r**2
    return H


def point_range_bearing(px: float, py: float, pose) -> tuple[float, float]:
    """h(x) of one point in scalar arithmetic (the filters' per-update form of
    :func:`range_bearing`): (r, b), the bearing wrapped."""
    dx, dy = px - pose[0], py - pose[1]
    return math.hypot(dx, dy), wrap_scalar(math.atan2(dy, dx) - pose[2])


def point_range_bearing_jacobian(px: float, py: float, pose, dim: int = 2) -> np.ndarray:
    """H = ∂h/∂x (2, dim) of one point: the range/bearing Jacobian of
    :func:`range_bearing_jacobian` in the position block, zeros elsewhere (a state of
    ``dim`` entries, position first), the squared range floored at MIN_RANGE²."""
    dx, dy = px - pose[0], py - pose[1]
    r2 = max(dx * dx + dy * dy, MIN_RANGE**2)
    r = math.sqrt(r2)
    H = np.zeros((2, dim))
    H[0, 0], H[0, 1] = dx / r, dy / r
    H[1, 0], H[1, 1] = -dy / r2, dx / r2
    return H


def polar_to_cartesian(z, pose):
    """Measured (r, b) → the measured position (m, 2) in the world frame."""
    z = np.asarray(z, float).reshape(-1, 2)
    angle = z[:, 1] + pose[2]
    return np.stack([pose[0] + z[:, 0] * np.cos(angle), pose[1] + z[:, 0] * np.sin(angle)], axis=-1)


def converted_covariance(z, R, pose):
    """J R Jᵀ: the measurement noise R (2, 2) of (r, b) carried to Cartesian coordinates at
    each measurement, J = ∂(x, y)/∂(r, b) = [[cos θ, −r sin θ], [sin θ, r cos θ]]. (m, 2, 2).

    The range is floored at MIN_RANGE so that the bearing noise never vanishes entirely.
    """
    z = np.asarray(z, float).reshape(-1, 2)
    angle = z[:, 1] + pose[2]
    r = np.maximum(z[:, 0], MIN_RANGE)
    J = np.empty((z.shape[0], 2, 2))
    J[:, 0, 0], J[:, 0, 1] = np.cos(angle), -r * np.sin(angle)
    J[:, 1, 0], J[:, 1, 1] = np.sin(angle), r * np.cos(angle)
    return J @ R @ np.swapaxes(J, -1, -2)


def point_converted(z, R, pose) -> tuple[np.ndarray, np.ndarray]:
    """One detection (r, b) as (position (2,), J R Jᵀ (2, 2)) in scalar arithmetic: the
    per-detection form of :func:`polar_to_cartesian` and :func:`converted_covariance`
    (a track started from one detection)."""
    r, b = float(z[0]), float(z[1])
    angle = b + pose[2]
    c, s = math.cos(angle), math.sin(angle)
    point = np.array([pose[0] + r * c, pose[1] + r * s])
    rr = max(r, MIN_RANGE)
    j00, j01, j10, j11 = c, -rr * s, s, rr * c
    r00, r01, r10, r11 = R[0, 0], R[0, 1], R[1, 0], R[1, 1]
    a00, a01 = j00 * r00 + j01 * r10, j00 * r01 + j01 * r11  # J R
    a10, a11 = j10 * r00 + j11 * r10, j10 * r01 + j11 * r11
    return point, np.array([[a00 * j00 + a01 * j01, a00 * j10 + a01 * j11],
                            [a10 * j00 + a11 * j01, a10 * j10 + a11 * j11]])


def measurement_residual(a, b):
    """a − b for (r, b) rows, the bearing wrapped: shapes (2,) or (k, 2) (the UKF's
    ``residual_z``). filterpy calls it once per sigma point with two (2,) float arrays:
    those take scalar arithmetic (the same operations as the array form, so the same
    bits, without NumPy's cost per call)."""
    if (type(a) is np.ndarray and type(b) is np.ndarray and a.shape == (2,) and b.shape == (2,)
            and a.dtype == np.float64 and b.dtype == np.float64):
        a0, a1 = a.tolist()
        b0, b1 = b.tolist()
        return np.array([a0 - b0, wrap_float(a1 - b1)])
    d = np.array(a, float) - np.asarray(b, float)
    d[..., 1] = wrap_angle(d[..., 1])
    return d


def circular_mean(sigmas, weights):
    """Weighted mean of (r, b) sigma points with the bearing averaged on the circle
    (the UKF's ``z_mean_fn``)."""
    r = np.dot(weights, sigmas[:, 0])
    b = np.arctan2(np.dot(weights, np.sin(sigmas[:, 1])), np.dot(weights, np.cos(sigmas[:, 1])))
    return np.array([r, b])
