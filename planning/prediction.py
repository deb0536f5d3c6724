"""Constant-velocity prediction of obstacle beliefs, for the planners that look ahead."""

from __future__ import annotations

import numpy as np


def predict_beliefs(means, covs, velocities, velocity_covs, cross_covs, tau):
    """Position beliefs τ seconds ahead under constant velocity: the position block of
    F(τ) P F(τ)ᵀ, with F(τ) = [[I, τI], [0, I]].

    means (n, 2), covs (n, 2, 2), velocities (n, 2), velocity_covs (n, 2, 2),
    cross_covs (n, 2, 2) (position–velocity block Σ_pv), tau (k,) [s].
    Returns means μ + τ v (n, k, 2) and covariances Σ_pp + τ(Σ_pv + Σ_vp) + τ² Σ_vv
    (n, k, 2, 2).
    """
    tau = np.asarray(tau, float)
    predicted = means[:, None, :] + velocities[:, None, :] * tau[None, :, None]
    sym = cross_covs + np.swapaxes(cross_covs, -1, -2)
    spread = (covs[:, None] + tau[None, :, None, None] * sym[:, None]
              + (tau**2)[None, :, None, None] * velocity_covs[:, None])
    return predicted, spread


def velocity_arrays(n, velocities=None, velocity_covs=None, cross_covs=None):
    """The velocity inputs as float arrays, zeros where not given (static obstacles)."""
    return (np.zeros((n, 2)) if velocities is None else np.asarray(velocities, float),
            np.zeros((n, 2, 2)) if velocity_covs is None else np.asarray(velocity_covs, float),
            np.zeros((n, 2, 2)) if cross_covs is None else np.asarray(cross_covs, float))
