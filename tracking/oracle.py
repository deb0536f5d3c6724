"""The paper's assumption as a tracker: the estimates are the given priors, unchanged."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from papf.core.tracker import Tracker
from papf.tracking.estimates import EstimateSet
from papf.tracking.sensors import check_update


@dataclass
class OracleTracker(Tracker):
    """Hands the planner the scenario's μ/Σ of every obstacle, whatever is measured."""

    name: str = "oracle"
    needs_measurements = False
    reports = ("tracker_model",)

    def reset(self, scenario, rng: np.random.Generator) -> None:
        obstacles = scenario.obstacles
        n = len(obstacles)
        self._moving = any(o.moving for o in obstacles)
        self._velocity = np.array([o.velocity for o in obstacles], float).reshape(n, 2)
        self._velocity_cov = np.array([o.velocity_cov if o.velocity_cov is not None else np.zeros((2, 2))
                                       for o in obstacles], float).reshape(n, 2, 2)
        self._accel = np.array([o.acceleration_noise for o in obstacles], float).reshape(n)
        self._means, self._covs = scenario.means, scenario.covs
        self._estimates = EstimateSet.from_arrays(self._means, self._covs, labels=np.arange(n),
                                                  velocities=self._velocity, velocity_covs=self._velocity_cov)

    def update(self, time, sensor_pose, scan) -> EstimateSet:
        check_update(time, sensor_pose, scan)
        if not self._moving:
            return self._estimates
        # the prior carried forward by the constant-velocity model: μ + v̄ t, Σ + t² Σ_v,
        # and the random acceleration's σ_a² t³/3 per axis
        t = float(time)
        accel = (self._accel**2 * t**3 / 3.0)[:, None, None] * np.eye(2)
        covs = self._covs + t * t * self._velocity_cov + accel
        return EstimateSet.from_arrays(self._means + self._velocity * t, covs, labels=np.arange(len(covs)),
                                       velocities=self._velocity,
                                       velocity_covs=self._velocity_cov + (self._accel**2 * t)[:, None, None] * np.eye(2),
                                       cross_covs=t * self._velocity_cov + (self._accel**2 * t * t / 2)[:, None, None] * np.eye(2))

    def diagnostics(self) -> dict:
        return {"tracker_model": "prior"}  # it counts nothing: the other columns take their absent values
