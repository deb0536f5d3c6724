"""Tracking: noisy range/bearing measurements to per-obstacle Gaussian estimates."""

from papf.core import numba_cache

numba_cache.configure()  # before any compiled module: numba's cache keyed by papf's sources

from papf.tracking.estimates import EstimateSet  # noqa: E402
from papf.tracking.oracle import OracleTracker  # noqa: E402
from papf.tracking.registry import TRACKERS, make_tracker  # noqa: E402
from papf.tracking.sensors import RangeBearingSensor, Scan  # noqa: E402
from papf.tracking.trackers import KalmanTracker, Tracker  # noqa: E402

__all__ = ["EstimateSet", "KalmanTracker", "OracleTracker", "RangeBearingSensor", "Scan", "TRACKERS", "Tracker",
           "make_tracker"]
