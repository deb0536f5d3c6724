"""The potential-field forces of the paper as pure functions, vectorised over obstacles.

Positions are (2,) [m], obstacle arrays (n, 2) and (n, 2, 2); forces (2,) or (n, 2) in the
paper's (unitless) force units.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning.collision import risk_and_complement, risk_and_gradient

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
