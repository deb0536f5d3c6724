"""The sensor's contract: true obstacle positions in, a scan of detections out."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Sensor(Protocol):
    """Measures the true obstacles from the vehicle's pose on the steps it scans at.

    ``scans_at(k)`` says whether step k has a scan; ``measure`` makes it from the pose
    (x, y, heading), the true positions (n, 2) and the sensor's own random stream. Used
    only for trackers whose ``needs_measurements`` is True.
    """

    def scans_at(self, step: int) -> bool: ...

    def measure(self, time: float, pose, truth, rng: np.random.Generator) -> "Scan": ...  # papf.tracking.sensors.Scan
