"""Tracking: noisy range/bearing measurements to per-obstacle Gaussian estimates."""

from papf.tracking.estimates import EstimateSet
from papf.tracking.oracle import OracleTracker
from papf.tracking.registry import TRACKERS, make_tracker
from papf.tracking.sensors import RangeBearingSensor, Scan
from papf.tracking.trackers import KalmanTracker, Tracker

__all__ = ["EstimateSet", "KalmanTracker", "OracleTracker", "RangeBearingSensor", "Scan", "TRACKERS", "Tracker",
           "make_tracker"]
