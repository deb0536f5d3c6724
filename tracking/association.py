"""Data association: which detection updates which track."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.stats import chi2

from papf.core.angles import wrap_angle
from papf.tracking.measurements import range_bearing, range_bearing_jacobian


@dataclass(frozen=True)
class GNNAssociator:
    """Global nearest neighbour with a chi-square gate on the innovation.

    Each track's predicted position N(μ, P) is carried to (r, b) by the linearised
    measurement function: ẑ = h(μ), S = H P Hᵀ + R. A pair (track, detection) is admissible
    when its squared Mahalanobis distance yᵀS⁻¹y (y with the bearing wrapped) is inside the
    gate, the ``gate_probability`` quantile of χ²₂; the admissible pairs of least total
    distance are taken (``scipy.optimize.linear_sum_assignment``).
    """

    gate_probability: float = 0.999

    def __post_init__(self):
        if not 0 < self.gate_probability < 1:
            raise ValueError(f"gate_probability must be in (0, 1), got {self.gate_probability!r}")
        object.__setattr__(self, "gate", float(chi2.ppf(self.gate_probability, 2)))

    def distances(self, means, covs, z, R, pose) -> np.ndarray:
        """(n_tracks, n_detections) squared Mahalanobis distances of the innovations."""
        predicted = range_bearing(means, pose)
        H = range_bearing_jacobian(means, pose)
        S = H @ covs @ np.swapaxes(H, -1, -2) + R
        y = z[None, :, :] - predicted[:, None, :]
        y[..., 1] = wrap_angle(y[..., 1])
        S_inv = np.linalg.inv(S)
        return np.einsum("tdi,tij,tdj->td", y, S_inv, y)

    def associate(self, means, covs, z, R, pose, eligible=None):
        """(pairs, missed_tracks, free_detections).

        pairs : (track index, detection index) of the assignment over the ``eligible``
            tracks (default all)
        missed_tracks : eligible tracks that got no detection
        free_detections : detections inside no track's gate, eligible or not (these may
            start new tracks)
        """
        n, m = len(means), len(z)
        eligible = np.ones(n, bool) if eligible is None else np.asarray(eligible, bool)
        if n == 0 or m == 0:
            return [], [int(i) for i in np.flatnonzero(eligible)], list(range(m))
        d2 = self.distances(means, covs, z, R, pose)
        gate = self.gate
        inside = d2 <= gate
        cost = np.where(inside & eligible[:, None], d2, 1e12)
        rows, cols = linear_sum_assignment(cost)
        pairs = [(int(r), int(c)) for r, c in zip(rows, cols) if cost[r, c] < 1e12]
        used_t = {r for r, _ in pairs}
        used_d = {c for _, c in pairs}
        missed = [i for i in range(n) if eligible[i] and i not in used_t]
        free = [j for j in range(m) if j not in used_d and not inside[:, j].any()]
        return pairs, missed, free
