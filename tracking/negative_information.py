"""What scans without a detection say about whether a track's obstacle is in view.

A broad prior waiting at the edge of the range, its obstacle in fact just beyond it, believes
its obstacle likely in view (its mean is inside), so a clutter detection there looks likelier
from it than from clutter, and it takes it. But every scan in which nothing came near the
track is evidence that its obstacle is not inside the coverage: after such misses
j = 1 … K with the range edge at e_j, the belief that the obstacle lies at distance s along
the line of sight is

    p(s | misses) ∝ N(s; uᵀm, σ²) Π_j (1 − P_d 1[s ≤ e_j])

(Koch's "negative information"). Its weight is piecewise constant, (1 − P_d)^i between the
i-th and (i+1)-th largest edge, so the probability that the obstacle is inside today's
coverage is a ratio of sums of normal masses (:func:`inside_after_misses`). The track's
Gaussian itself is left as it is (moment-matching that one-sided belief into it made the
EKF overconfident where the obstacle was found); what changes is the weight of a detection
against clutter in the association's likelihood test.

Only the range edge is used (a limited field of view's side edges are not).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ndtr

# beyond this many misses the weight (1 − P_d)^i is negligible for any P_d a user sets
MAX_EDGES = 24


def inside_after_misses(edge, misses, detection_probability) -> float:
    """P(s ≤ edge | misses) for s ~ N(0, 1) weighted by Π_j (1 − P_d 1[s ≤ a_j]): the
    probability that an obstacle is inside today's range edge (standardized position
    ``edge``) after misses whose edges lay at the standardized positions ``misses``."""
    a = np.sort(np.asarray(misses, float))[::-1]
    q = 1.0 - float(detection_probability)
    bounds = np.concatenate([[np.inf], a, [-np.inf]])  # interval i = (bounds[i+1], bounds[i]], weight q^i
    weight = q ** np.arange(len(bounds) - 1)
    total = float(weight @ (ndtr(bounds[:-1]) - ndtr(bounds[1:])))
    inside = float(weight @ (ndtr(np.minimum(bounds[:-1], edge)) - ndtr(np.minimum(bounds[1:], edge))))
    return inside / total if total > 0 else 0.0


class MissHistory:
    """A track's misses since its last detection, each as how far the range edge lay beyond
    its mean along the line of sight [m] (a miss: no detection inside its gate while it was
    not surely in view)."""

    def __init__(self):
        self.offsets: list[float] = []

    @staticmethod
    def _geometry(mean, cov, pose, max_range):
        d = np.asarray(mean, float)[:2] - np.asarray(pose, float)[:2]
        r = max(math.hypot(d[0], d[1]), 1e-9)
        u = d / r
        return max_range - r, math.sqrt(max(float(u @ np.asarray(cov, float)[:2, :2] @ u), 1e-18))

    def miss(self, mean, cov, pose, max_range):
        offset, _ = self._geometry(mean, cov, pose, max_range)
        self.offsets.append(offset)
        if len(self.offsets) > MAX_EDGES:  # keep the edges reaching furthest
            self.offsets.remove(min(self.offsets))

    def view_factor(self, mean, cov, pose, max_range, detection_probability) -> float:
        """P(inside the range | the misses) / P(inside the range): what the misses make of
        the chance that the obstacle is in view."""
        offset, sigma = self._geometry(mean, cov, pose, max_range)
        prior = float(ndtr(offset / sigma))
        if prior <= 0.0:
            return 1.0
        after = inside_after_misses(offset / sigma, np.array(self.offsets) / sigma, detection_probability)
        return min(after / prior, 1.0)
