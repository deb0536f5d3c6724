"""The potential-field forces of the paper as pure functions, vectorised over obstacles.

Positions are (2,) [m], obstacle arrays (n, 2) and (n, 2, 2); forces (2,) or (n, 2) in the
paper's (unitless) force units.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning.collision import _raise_defect, _risk_kernel, risk_and_complement, risk_and_gradient

# The repulsion of eq. (14)–(16) carries 1/(1 − p). Where the danger zone almost surely
# holds the obstacle, q = 1 − p is floored here: the force then stops growing (it is
# already 1e6 times the potential's slope far away) and keeps its direction, which is all
# that eq. (19) uses; without the floor q underflows to 0 and the force becomes inf/NaN.
MIN_COMPLEMENT = 1e-6
# eq. (3) is singular at ρ = 0: the distance is floored here for the magnitude.
MIN_DISTANCE = 0.1


def attraction_force(position, goal, epsilon):
    """eq. (17): F_att = ε ρ_g n_vg = ε (goal − p). (Not −∇ of eq. (4), which is 2ε ρ_g.)"""
    return epsilon * (np.asarray(goal, float) - np.asarray(position, float))


def probability_potential(p, eta_p, *, q=None):
    """eq. (13): U_p = −η_p ln(1 − p), from the complement q when given (accurate as p → 1)."""
    if q is None:
        return -eta_p * np.log1p(-np.asarray(p, float))
    return -eta_p * np.log(np.maximum(q, np.finfo(float).tiny))


def paper_repulsion(position, means, covs, p, q, eta_p):
    """eq. (16) read at δ_i = 0 (docs/paper-notes.md): F_rep,i = η_p p_i/(1 − p_i) Σ_i⁻¹ (p − μ_i).

    Returns (n, 2); along the Mahalanobis direction away from each obstacle mean.
    """
    away = np.asarray(position, float) - means
    # Σ⁻¹ = adj(Σ)/|Σ|, with the gain folded into 1/|Σ|
    a, b, c = covs[:, 0, 0], covs[:, 0, 1], covs[:, 1, 1]
    gain = (eta_p * p) / (np.maximum(q, MIN_COMPLEMENT) * (a * c - b * b))
    ax, ay = away[:, 0], away[:, 1]
    force = np.empty_like(away)
    force[:, 0] = gain * (c * ax - b * ay)
    force[:, 1] = gain * (a * ay - b * ax)
    return force


@numba.njit(cache=True)
def paper_field(px, py, gx, gy, epsilon, means, covs, p, q, eta_p):
    """eq. (18) of the paper's PAPF, F_att + Σ_i F_rep,i with eq. (17) and
    :func:`paper_repulsion`, in one compiled pass for the planner's step: (F_x, F_y).
    The same operations in the same order as those NumPy functions, so the same bits."""
    fx = fy = 0.0
    for i in range(means.shape[0]):
        a, b, c = covs[i, 0, 0], covs[i, 0, 1], covs[i, 1, 1]
        gain = (eta_p * p[i]) / (max(q[i], MIN_COMPLEMENT) * (a * c - b * b))
        ax, ay = px - means[i, 0], py - means[i, 1]
        rx, ry = gain * (c * ax - b * ay), gain * (a * ay - b * ax)
        if i == 0:
            fx, fy = rx, ry
        else:
            fx, fy = fx + rx, fy + ry
    return epsilon * (gx - px) + fx, epsilon * (gy - py) + fy


@numba.njit(cache=True)
def _paper_step_kernel(px, py, gx, gy, epsilon, eta_p, means, covs, radius, p, q):
    """eq. (12) and its complement (:func:`papf.planning.collision._risk_kernel`) at the
    relative means μ_i − p, then :func:`paper_field`: the PAPF's whole step in one compiled
    call. Returns (argument, code, index, F_x, F_y); argument ≥ 0 reports a defect or an
    uncertified case as ``_risk_kernel`` does."""
    n = means.shape[0]
    mu = np.empty((n, 2))
    for i in range(n):  # means − position, as NumPy subtracts
        mu[i, 0] = means[i, 0] - px
        mu[i, 1] = means[i, 1] - py
    argument, code, index = _risk_kernel(mu, covs, radius, p, q)
    if argument >= 0:
        return argument, code, index, 0.0, 0.0
    fx, fy = paper_field(px, py, gx, gy, epsilon, means, covs, p, q, eta_p)
    return -1, 0, -1, fx, fy


def _step_arrays(means, covs) -> bool:
    """Whether the estimates can go to the compiled step as they are: C-ordered float
    arrays of shapes (n, 2) and (n, 2, 2)."""
    return (type(means) is np.ndarray and type(covs) is np.ndarray and means.dtype == np.float64
            and covs.dtype == np.float64 and means.ndim == 2 and means.shape[1] == 2
            and covs.shape == (means.shape[0], 2, 2) and means.flags.c_contiguous and covs.flags.c_contiguous)


def paper_step(position, goal, means, covs, radius, epsilon, eta_p):
    """(F_total, p) of the paper's PAPF at ``position``: eq. (12) (with the complement
    where p > 1/2), eq. (16) read at δ = 0, eq. (17) and eq. (18), as
    :func:`relative_risk` followed by :func:`paper_field` (the same bits), in one compiled
    call when the estimates are C-ordered float arrays; the same ValueErrors."""
    px, py, gx, gy = float(position[0]), float(position[1]), float(goal[0]), float(goal[1])
    if not _step_arrays(means, covs):
        means, covs = np.asarray(means, float), np.asarray(covs, float)
        if not _step_arrays(means, covs):  # the two calls, which name what is wrong
            p, q = relative_risk(np.array([px, py]), means, covs, radius)
            return np.array(paper_field(px, py, gx, gy, epsilon, means, covs, p, q, eta_p)), p
    n = means.shape[0]
    p, q = np.empty(n), np.empty(n)
    argument, code, index, fx, fy = _paper_step_kernel(px, py, gx, gy, float(epsilon), float(eta_p), means, covs,
                                                       float(radius), p, q)
    if argument >= 0:
        _raise_defect(argument, code, index, means - np.array([px, py]), covs, radius)
    return np.array([fx, fy]), p


def exact_repulsion(grad_p, q, eta_p):
    """−∇U_p,i = −η_p/(1 − p_i) ∇_p p_i (eq. (14) with the exact gradient; our variant)."""
    return -(eta_p / np.maximum(q, MIN_COMPLEMENT))[:, None] * grad_p


def khatib_repulsion(position, obstacles, eta, rho0):
    """eq. (3)'s force η(1/ρ − 1/ρ0)/ρ² along the unit vector from obstacle to vehicle,
    for ρ <= ρ0 (0 beyond). ρ is floored at MIN_DISTANCE for the magnitude; an obstacle
    exactly on the vehicle gives no direction and so no force."""
    away = np.asarray(position, float) - obstacles
    rho = np.hypot(away[:, 0], away[:, 1])
    clamped = np.maximum(rho, MIN_DISTANCE)
    magnitude = np.where(rho <= rho0, eta * (1.0 / clamped - 1.0 / rho0) / clamped**2, 0.0)
    unit = away / np.where(rho > 0, rho, 1.0)[:, None]
    return magnitude[:, None] * unit


def heading_from_force(force, fallback):
    """eq. (19): χ = atan2(F_y, F_x); ``fallback`` where the forces cancel exactly (a local
    minimum, or no force at all), so the command is always defined."""
    fx, fy = float(force[0]), float(force[1])
    if fx == 0.0 and fy == 0.0 or not math.isfinite(fx + fy):
        return float(fallback)
    return math.atan2(fy, fx)


def relative_risk(position, means, covs, radius):
    """p_i and q_i = 1 − p_i for every obstacle, eq. (12)."""
    return risk_and_complement(means - np.asarray(position, float), covs, radius)


def risk_gradient(position, means, covs, radius):
    """p_i, q_i and ∇_p p_i for every obstacle."""
    return risk_and_gradient(means - np.asarray(position, float), covs, radius)
