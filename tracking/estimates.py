"""What a tracker hands the planner: per-track Gaussian position estimates."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True, eq=False)
class EstimateSet:
    """Estimates of all tracks at one time, as arrays (vectorised for the planner).

    track_ids : (n,) int
    means : (n, 2) position means μ [m]
    covs : (n, 2, 2) position covariances Σ [m²]
    confirmed : (n,) bool, only confirmed tracks are handed to the planner
    last_update : (n,) time of the last measurement update [s]
    labels : (n,) index of the true obstacle a track follows (the origin of the last
        detection it took), −1 for clutter or unknown; from the simulation's ground truth,
        for evaluation only
    velocities, velocity_covs, cross_covs : (n, 2), (n, 2, 2), (n, 2, 2) the velocity
        estimate, its covariance and the position–velocity cross-covariance: with the
        position blocks, the full state covariance (zero for a static model)
    """

    track_ids: np.ndarray
    means: np.ndarray
    covs: np.ndarray
    confirmed: np.ndarray
    last_update: np.ndarray
    labels: np.ndarray | None = None
    velocities: np.ndarray | None = None
    velocity_covs: np.ndarray | None = None
    cross_covs: np.ndarray | None = None

    def __post_init__(self):
        n = len(self.track_ids)
        if self.labels is None:
            object.__setattr__(self, "labels", np.full(n, -1, int))
        for name, shape in (("velocities", (n, 2)), ("velocity_covs", (n, 2, 2)), ("cross_covs", (n, 2, 2))):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.zeros(shape))

    def __len__(self) -> int:
        return int(self.track_ids.shape[0])

    @staticmethod
    def from_arrays(means, covs, *, track_ids=None, confirmed=None, last_update=None, labels=None,
                    velocities=None, velocity_covs=None, cross_covs=None) -> "EstimateSet":
        means = np.asarray(means, float).reshape(-1, 2)
        covs = np.asarray(covs, float).reshape(-1, 2, 2)
        n = means.shape[0]
        return EstimateSet(
            np.arange(n) if track_ids is None else np.asarray(track_ids, int),
            means,
            covs,
            np.ones(n, bool) if confirmed is None else np.asarray(confirmed, bool),
            np.zeros(n) if last_update is None else np.asarray(last_update, float),
            None if labels is None else np.asarray(labels, int),
            velocities, velocity_covs, cross_covs,
        )

    @cached_property
    def _confirmed_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        if self.confirmed.all():
            return self.means, self.covs
        return self.means[self.confirmed], self.covs[self.confirmed]

    @property
    def states(self) -> np.ndarray:
        """(n, 4) state means (x, y, vx, vy); the velocity is 0 for a static model."""
        return np.concatenate([self.means, self.velocities], axis=1)

    @property
    def state_covs(self) -> np.ndarray:
        """(n, 4, 4) full state covariances, assembled from the position, cross and velocity
        blocks (for a constant-velocity track, the filter's P)."""
        top = np.concatenate([self.covs, self.cross_covs], axis=2)
        bottom = np.concatenate([np.swapaxes(self.cross_covs, 1, 2), self.velocity_covs], axis=2)
        return np.concatenate([top, bottom], axis=1)

    def velocities_for_planner(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Velocities, velocity covariances and cross-covariances of the confirmed tracks."""
        c = self.confirmed
        return self.velocities[c], self.velocity_covs[c], self.cross_covs[c]

    def for_planner(self) -> tuple[np.ndarray, np.ndarray]:
        """Means and covariances of the confirmed tracks."""
        return self._confirmed_arrays
