"""Input checks shared by the planning math: each names the argument and the defect."""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning.eigenframe import determinant, power_of_two_scale

# Relative asymmetry tolerated in a covariance (round-off from a filter update).
SYMMETRY_RTOL = 1e-9

_DEFECTS = {
    1: "holds NaN or infinite values",
    2: "is not symmetric: Σ[0,1] != Σ[1,0]",
    3: "is not positive definite",
}


@numba.njit(cache=True)
def _covariance_defect(flat):
    """(code, index) of the first defective 2×2 matrix in ``flat`` (n, 2, 2); code 0 if none."""
    for i in range(flat.shape[0]):
        sxx, sxy, syx, syy = flat[i, 0, 0], flat[i, 0, 1], flat[i, 1, 0], flat[i, 1, 1]
        if not (math.isfinite(sxx) and math.isfinite(sxy) and math.isfinite(syx)
                and math.isfinite(syy)):
            return 1, i
        if abs(sxy - syx) > SYMMETRY_RTOL * max(abs(sxx), abs(syy)):
            return 2, i
        if sxx <= 0.0 or syy <= 0.0:
            return 3, i
        # the determinant of the matrix scaled by a power of two (exact), without
        # cancellation: entries of any magnitude, correlations to within 1e-16 of ±1
        k = power_of_two_scale(sxx, syy)
        if determinant(math.ldexp(sxx, -2 * k), math.ldexp(0.5 * (sxy + syx), -2 * k), math.ldexp(syy, -2 * k)) <= 0.0:
            return 3, i
    return 0, -1


@numba.njit(cache=True)
def _first_nonfinite(flat):
    """Index of the first NaN/inf in the 1-D array ``flat``, or −1."""
    for i in range(flat.shape[0]):
        if not math.isfinite(flat[i]):
            return i
    return -1


@numba.njit(cache=True)
def _batch_defect(mu, cov, radius):
    """(argument, code, index) of the first defect of a flat batch: argument 0 mu, 1 cov,
    2 radius; code 1 NaN/inf, 2 asymmetric, 3 not positive definite, 4 radius <= 0."""
    for i in range(mu.shape[0]):
        if not (math.isfinite(mu[i, 0]) and math.isfinite(mu[i, 1])):
            return 0, 1, i
    code, index = _covariance_defect(cov)
    if code:
        return 1, code, index
    for i in range(radius.shape[0]):
        if not math.isfinite(radius[i]):
            return 2, 1, i
        if radius[i] <= 0.0:
            return 2, 4, i
    return -1, 0, -1


def check_batch(mu: np.ndarray, cov: np.ndarray, radius: np.ndarray, names=("mu_rel", "cov", "radius")) -> None:
    """All of check_vectors, check_covariance and check_radius on flat (n, 2), (m, 2, 2),
    (k,) float arrays in one compiled pass (the planner's per-step call)."""
    argument, code, index = _batch_defect(mu, cov, radius)
    if argument < 0:
        return
    name = names[argument]
    if argument == 2 and code == 4:
        raise ValueError(f"{name} must be positive, got {radius[index]:g}")
    message = _DEFECTS[code] if argument == 1 else "holds NaN or infinite values"
    raise ValueError(f"{name} {message}{_where(index, (len(radius) if argument == 2 else len(mu if argument == 0 else cov),))}")


def _where(index: int, batch_shape: tuple[int, ...]) -> str:
    if not batch_shape:
        return ""
    position = tuple(int(i) for i in np.unravel_index(index, batch_shape))
    return f" (first at batch index {position})"


def as_float_array(value, name: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {type(value).__name__}") from None


def check_finite(array: np.ndarray, name: str) -> None:
    index = _first_nonfinite(np.ascontiguousarray(array).reshape(-1))
    if index >= 0:
        where = _where(index, array.shape) if array.ndim else ""
        raise ValueError(f"{name} holds NaN or infinite values{where.replace('batch index', 'index')}")


def check_vectors(value, name: str) -> np.ndarray:
    """An (..., 2) array of finite floats."""
    array = as_float_array(value, name)
    if array.ndim < 1 or array.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (..., 2), got {array.shape}")
    check_finite(array, name)
    return array


def check_covariance(value, name: str) -> np.ndarray:
    """An (..., 2, 2) array of finite, symmetric, positive definite matrices."""
    array = as_float_array(value, name)
    if array.ndim < 2 or array.shape[-2:] != (2, 2):
        raise ValueError(f"{name} must have shape (..., 2, 2), got {array.shape}")
    code, index = _covariance_defect(np.ascontiguousarray(array).reshape(-1, 2, 2))
    if code:
        raise ValueError(f"{name} {_DEFECTS[code]}{_where(index, array.shape[:-2])}")
    return array


def check_semidefinite(value, name: str) -> np.ndarray:
    """A finite, symmetric, positive semi-definite (2, 2) matrix (zero allowed)."""
    array = as_float_array(value, name)
    if array.shape != (2, 2):
        raise ValueError(f"{name} must have shape (2, 2), got {array.shape}")
    check_finite(array, name)
    scale = max(abs(array[0, 0]), abs(array[1, 1]))
    if abs(array[0, 1] - array[1, 0]) > SYMMETRY_RTOL * scale:
        raise ValueError(f"{name} is not symmetric: Σ[0,1] != Σ[1,0]")
    if np.linalg.eigvalsh(array).min() < -1e-12 * max(scale, 1e-300):
        raise ValueError(f"{name} is not positive semi-definite")
    return array


def check_radius(value, name: str) -> np.ndarray:
    """Finite positive radii (a scalar or an array)."""
    array = as_float_array(value, name)
    if array.ndim == 0:
        number = float(array)
        if not math.isfinite(number):
            raise ValueError(f"{name} holds NaN or infinite values")
        if number <= 0:
            raise ValueError(f"{name} must be positive, got {number:g}")
        return array
    check_finite(array, name)
    bad = array <= 0
    if bad.any():
        raise ValueError(f"{name} must be positive, got {array[bad].flat[0]:g}")
    return array


def check_estimates(position, goal, means, covs) -> None:
    """What every planner checks before it plans: a finite position and goal, and
    estimates whose means are finite and whose covariances are symmetric positive
    definite (a ValueError naming the first bad one, as eq. (12) itself would)."""
    for value, name in ((position, "position"), (goal, "goal")):
        if type(value) is np.ndarray and value.shape == (2,) and value.dtype == np.float64:  # once a step: scalars
            x, y = value.tolist()
            if math.isfinite(x) and math.isfinite(y):
                continue
        array = np.asarray(value, dtype=float)
        if array.shape != (2,) or not np.all(np.isfinite(array)):
            raise ValueError(f"{name} must be two finite numbers, got {value!r}")
    means = np.asarray(means, dtype=float)
    if len(means) == 0:
        return
    covs = np.asarray(covs, dtype=float)
    if means.ndim != 2 or means.shape[1] != 2 or covs.shape != (means.shape[0], 2, 2):
        raise ValueError(f"estimate means (n, 2) and covariances (n, 2, 2) expected, got {means.shape} and {covs.shape}")
    check_batch(np.ascontiguousarray(means), np.ascontiguousarray(covs), np.ones(1),
                names=("estimate means", "estimate covariances", "radius"))
