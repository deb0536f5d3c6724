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
def case_bound(dx, dy, c00, c01, c10, c11, radius):
    """An upper bound on eq. (12) for a disk of ``radius`` whose centre lies (dx, dy) from
    the belief's mean, covariance [[c00, c01], [c10, c11]]: every point of the disk lies
    where e·(ξ − μ) ≥ d − R, e the direction of the offset, so p ≤ Φ(−(d − R)/σ_e) with
    σ_e² = eᵀΣe (the half-plane beyond the disk's tangent); 1 for d ≤ R. Widened by
    ``BOUND_MARGIN``."""
    d2 = dx * dx + dy * dy
    if d2 <= radius * radius:
        return 1.0
    spread = (dx * dx * c00 + dx * dy * (c01 + c10) + dy * dy * c11) / d2
    u = 0.5 * math.erfc((math.sqrt(d2) - radius) / math.sqrt(2.0 * spread)) * (1.0 + BOUND_MARGIN)
    return min(u, 1.0)


@numba.njit(cache=True)
def node_bound(x, y, means, covs, radius, reach):
    """An upper bound on :func:`node_risk` at (x, y): 1 − Π(1 − :func:`case_bound`) over the
    obstacles; an obstacle beyond ``reach`` of R_s counts 0, as in :func:`node_risk`, whose
    value it bounds."""
    keep = 1.0
    for k in range(means.shape[0]):
        dx, dy = x - means[k, 0], y - means[k, 1]
        if dx * dx + dy * dy >= (radius + reach[k]) ** 2:
            continue
        u = case_bound(dx, dy, covs[k, 0, 0], covs[k, 0, 1], covs[k, 1, 0], covs[k, 1, 1], radius)
        if u >= 1.0:
            return 1.0
        keep *= 1.0 - u
    return 1.0 - keep


@numba.njit(cache=True)
def _case_bounds(mu, cov, radius, out):
    for i in range(mu.shape[0]):
        out[i] = case_bound(mu[i, 0], mu[i, 1], cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 0], cov[i, 1, 1], radius)


@numba.njit(cache=True)
def first_bounded_heading(position, steps, direction, ahead, spread, radius, risk_bound):
    """The first heading of a fan whose straight rollout is surely within ``risk_bound``:
    the least c with 1 − min over times of Π over obstacles (1 − :func:`case_bound`) ≤ δ,
    the rollout at ``position`` + ``steps``[h] · ``direction``[c] (H times, C headings), the
    obstacles at ``ahead`` (T, N, 2) with ``spread`` (T, N, 2, 2), T = H or 1 (static);
    C when none is. The headings after it are never looked at. The same operations, in
    the same order, as :func:`probability_bound` over the whole fan and NumPy's product
    over the obstacles (tests/test_planning.py)."""
    C, H, N = direction.shape[0], steps.shape[0], ahead.shape[1]
    for c in range(C):
        worst = np.inf
        for h in range(H):
            t = h if ahead.shape[0] > 1 else 0
            fx = position[0] + steps[h] * direction[c, 0]
            fy = position[1] + steps[h] * direction[c, 1]
            keep = 1.0
            for n in range(N):
                S = spread[t, n]
                keep *= 1.0 - case_bound(ahead[t, n, 0] - fx, ahead[t, n, 1] - fy, S[0, 0], S[0, 1], S[1, 0], S[1, 1],
                                         radius)
            worst = min(worst, keep)
        if 1.0 - worst <= risk_bound:
            return c
    return C


def probability_bound(mu_rel, cov, radius) -> np.ndarray:
    """(...) :func:`case_bound` of each case: relative means ``mu_rel`` (..., 2) and
    covariances ``cov`` (..., 2, 2), broadcast, one ``radius``; one compiled pass."""
    mu_rel, cov = np.asarray(mu_rel, float), np.asarray(cov, float)
    shape = np.broadcast_shapes(mu_rel.shape[:-1], cov.shape[:-2])
    mu = np.ascontiguousarray(np.broadcast_to(mu_rel, shape + (2,)).reshape(-1, 2))
    flat = np.ascontiguousarray(np.broadcast_to(cov, shape + (2, 2)).reshape(-1, 2, 2))
    out = np.empty(mu.shape[0])
    _case_bounds(mu, flat, float(radius), out)
    return out.reshape(shape)
