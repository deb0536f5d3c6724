"""The point risk p_any(x) = 1 − Π_i (1 − p_i(x)) of one lattice node, compiled, for the
route search to evaluate only the nodes it visits (:mod:`papf.planning.route`).

p_i is eq. (12) by the compiled ray rule (:func:`papf.planning.rays.probability`), taken as
0 or 1 where a tail bound puts it within ``floor`` of either (see the route module); a
case the ray rule does not certify goes to the general method (``settle``), the same
values as :func:`papf.planning.collision.collision_probability`, or raises ``flags[0]``,
and the caller computes the whole lattice by that function instead.

:func:`node_bound` is an upper bound on that p_any that costs one error function per
obstacle: the route search decides a node by it first and computes eq. (12) only where the
bound does not settle the node against the bound it is searched under.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning import general, rays


@numba.njit(cache=True)
def node_risk(x, y, means, covs, radius, reach, flags, settle=False):
    """p_any at (x, y) over the estimates ((n, 2), (n, 2, 2)); ``reach`` (n,) the distance
    beyond which (from R_s) each p_i is taken as 0 or 1. A case the ray rule does not
    certify is computed by the general method (:func:`papf.planning.general.probability_case`,
    as :func:`papf.planning.collision.collision_probability` does) with ``settle``, and
    raises ``flags[0]`` otherwise or where that method cannot certify it either."""
    keep = 1.0
    mu = np.empty((1, 2))
    cov = np.empty((1, 2, 2))
    rad = np.full(1, radius)
    out = np.empty(1)
    certified = np.empty(1, np.bool_)
    for k in range(means.shape[0]):
        d = math.hypot(x - means[k, 0], y - means[k, 1])
        if d <= radius - reach[k]:
            return 1.0
        if abs(d - radius) < reach[k]:
            mu[0, 0], mu[0, 1] = means[k, 0] - x, means[k, 1] - y
            cov[0] = covs[k]
            rays.probability(mu, cov, rad, False, out, certified)
            if not certified[0]:
                if not settle:
                    flags[0] = True
                    return 1.0
                p, _, status = general.probability_case(mu[0, 0], mu[0, 1], covs[k, 0, 0], covs[k, 0, 1],
                                                        covs[k, 1, 1], radius)
                if status != general.OK:
                    flags[0] = True
                    return 1.0
                out[0] = p
            keep *= 1.0 - out[0]
    return 1.0 - keep


# The bound is widened by this relative margin, far beyond the ray rule's 1e-9 relative
# error and the rounding of the bound itself, so that it bounds the computed p_any too.
BOUND_MARGIN = 1e-6


@numba.njit(cache=True)
def node_bound(x, y, means, covs, radius, reach):
    """An upper bound on :func:`node_risk` at (x, y): with d the distance from μ_i to the
    node and e their direction, every point of the disk lies where e·(ξ − μ_i) ≥ d − R_s,
    so p_i ≤ Φ(−(d − R_s)/σ_e) with σ_e² = eᵀΣ_i e (the half-plane beyond the disk's
    tangent); 1 for a node within R_s of a mean; widened by ``BOUND_MARGIN``. An obstacle
    beyond ``reach`` of R_s counts 0, as in :func:`node_risk`, whose value it bounds."""
    keep = 1.0
    r2 = radius * radius
    for k in range(means.shape[0]):
        dx, dy = x - means[k, 0], y - means[k, 1]
        d2 = dx * dx + dy * dy
        if d2 <= r2:
            return 1.0
        if d2 >= (radius + reach[k]) ** 2:
            continue
        spread = (dx * dx * covs[k, 0, 0] + dx * dy * (covs[k, 0, 1] + covs[k, 1, 0]) + dy * dy * covs[k, 1, 1]) / d2
        u = 0.5 * math.erfc((math.sqrt(d2) - radius) / math.sqrt(2.0 * spread)) * (1.0 + BOUND_MARGIN)
        keep *= 1.0 - min(u, 1.0)
    return 1.0 - keep


def probability_bound(mu_rel, cov, radius) -> np.ndarray:
    """(...) upper bounds on eq. (12) for relative means ``mu_rel`` (..., 2) and
    covariances ``cov`` (..., 2, 2) (broadcast), in NumPy: :func:`node_bound`'s
    Φ(−(d − R)/σ_e) per case, widened by ``BOUND_MARGIN``; 1 where d ≤ R."""
    from scipy.special import ndtr

    d = np.hypot(mu_rel[..., 0], mu_rel[..., 1])
    x, y = mu_rel[..., 0], mu_rel[..., 1]
    spread = (x * x * cov[..., 0, 0] + x * y * (cov[..., 0, 1] + cov[..., 1, 0]) + y * y * cov[..., 1, 1])
    outside = d > radius
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(outside, (d - radius) * d / np.sqrt(np.where(outside, spread, 1.0)), 0.0)
    return np.where(outside, np.minimum(ndtr(-t) * (1.0 + BOUND_MARGIN), 1.0), 1.0)
