"""The paper's assumption as a tracker: the estimates are the given priors, unchanged."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tracking.estimates import EstimateSet


@dataclass
class OracleTracker:
    """Hands the planner the scenario's μ/Σ of every obstacle, whatever is measured."""

    name: str = "oracle"

    def reset(self, scenario, rng: np.random.Generator) -> None:
        self._estimates = EstimateSet.from_arrays(scenario.means, scenario.covs)

    def update(self, time, sensor_pose, detections) -> EstimateSet:
        return self._estimates
