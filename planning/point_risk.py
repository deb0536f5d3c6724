"""The point risk p_any(x) = 1 − Π_i (1 − p_i(x)) of one lattice node, compiled, for the
route search to evaluate only the nodes it visits (:mod:`papf.planning.route`).

p_i is eq. (12) by the compiled ray rule (:func:`papf.planning.rays.probability`), taken as
0 or 1 where a tail bound puts it within ``floor`` of either (see the route module); a
case the ray rule does not certify raises ``flags[0]``, and the caller computes the whole
lattice by :func:`papf.planning.collision.collision_probability` instead.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.planning import rays


@numba.njit(cache=True)
def node_risk(x, y, means, covs, radius, reach, flags):
    """p_any at (x, y) over the estimates ((n, 2), (n, 2, 2)); ``reach`` (n,) the distance
    beyond which (from R_s) each p_i is taken as 0 or 1."""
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
                flags[0] = True
                return 1.0
            keep *= 1.0 - out[0]
    return 1.0 - keep
