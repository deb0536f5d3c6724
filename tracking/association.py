"""Data association: which detection updates which track."""

from __future__ import annotations


from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.special import chdtri

from papf.tracking.gating import admission, innovation_distances, uncontended_pairs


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
        object.__setattr__(self, "gate", float(chdtri(2, 1.0 - self.gate_probability)))  # chi2.ppf(p, 2)

    def distances(self, means, covs, z, R, pose, *, with_log_det=False):
        """(n_tracks, n_detections) squared Mahalanobis distances of the innovations (and
        ln det S of each track's innovation covariance, when asked)."""
        d2, log_det = innovation_distances(means, covs, z, R, pose)  # compiled (papf.tracking.gating)
        return (d2, log_det) if with_log_det else d2

    def associate(self, means, covs, z, R, pose, eligible=None, first=None, detection=None, clutter=None):
        """(pairs, missed_tracks, free_detections).

        pairs : (track index, detection index) of the assignment over the ``eligible``
            tracks (default all); the tracks flagged in ``first`` (e.g. the confirmed ones)
            are assigned first, the others share the detections they left
        missed_tracks : eligible tracks that got no detection
        free_detections : detections inside no track's gate, eligible or not (these may
            start new tracks)

        With ``detection`` (n,), the probability that each track's obstacle is detected in
        this scan (P_d times the probability that it is in view), and ``clutter`` (m,), the
        clutter density at each detection in (r, b), a pair is admissible only when the
        detection is likelier from the track than from clutter: P N(y; 0, S) ≥ λ_c (the
        clutter alternative of GNN's assignment). A track whose obstacle is likely out of
        view then takes no clutter, and one in view takes its detections.
        """
        return self.associate_gated(means, covs, z, R, pose, eligible, first, detection, clutter)[:3]

    def associate_gated(self, means, covs, z, R, pose, eligible=None, first=None, detection=None, clutter=None):
        """:meth:`associate`'s (pairs, missed_tracks, free_detections), and (n,) whether any
        detection fell inside each track's gate."""
        n, m = len(means), len(z)
        eligible = np.ones(n, bool) if eligible is None else np.asarray(eligible, bool)
        if n == 0 or m == 0:
            return [], [int(i) for i in np.flatnonzero(eligible)], list(range(m)), np.zeros(n, bool)
        d2, log_det = self.distances(means, covs, z, R, pose, with_log_det=True)
        # the gate, and the likelihood test on top of it when detection and clutter are given
        inside, admissible = admission(d2, log_det, self.gate, detection, clutter)
        admissible &= eligible[:, None]
        if first is None:
            pairs = _assign(d2, admissible)
        else:
            first = np.asarray(first, bool)
            pairs = _assign(d2, admissible & first[:, None])
            later = admissible & ~first[:, None]
            for _, c in pairs:  # the detections the first tracks took are gone
                later[:, c] = False
            pairs += _assign(d2, later)
        used_t = {r for r, _ in pairs}
        used_d = {c for _, c in pairs}
        taken_by_gate = inside.any(axis=0)  # detections inside some track's gate start no track
        missed = [i for i in range(n) if eligible[i] and i not in used_t]
        free = [j for j in range(m) if j not in used_d and not taken_by_gate[j]]
        return pairs, missed, free, inside.any(axis=1)


_NO = 1e12  # the cost of an inadmissible pair


def _assign(d2, admissible):
    """The admissible pairs of least total distance (``linear_sum_assignment``; without
    contention, no detection admissible for two tracks nor a track for two detections,
    that is every admissible pair, taken directly)."""
    direct, pairs = uncontended_pairs(admissible)
    if direct:
        return [(int(r), int(c)) for r, c in pairs]
    cost = np.where(admissible, d2, _NO)
    rows, cols = linear_sum_assignment(cost)
    return [(int(r), int(c)) for r, c in zip(rows, cols) if cost[r, c] < _NO]
