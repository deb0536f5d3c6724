"""The paper's assumption as a tracker: the estimates are the given priors, unchanged."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tracking.estimates import EstimateSet


@dataclass
class OracleTracker:
    """Hands the planner the scenario's μ/Σ of every obstacle, whatever is measured."""

    name: str = "oracle"
    needs_measurements = False

    def reset(self, scenario, rng: np.random.Generator) -> None:
        n = len(scenario.obstacles)
        self._estimates = EstimateSet.from_arrays(scenario.means, scenario.covs, labels=np.arange(n))

    def update(self, time, sensor_pose, scan) -> EstimateSet:
        return self._estimates

    def diagnostics(self) -> dict:
        return {"dropped_measurements": 0, "repaired_covariances": 0, "reset_tracks": 0, "nis_mean": float("nan")}
