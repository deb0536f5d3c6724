"""Tracking: noisy range/bearing measurements to per-obstacle Gaussian estimates."""

from tracking.estimates import EstimateSet
from tracking.oracle import OracleTracker
from tracking.registry import TRACKERS, make_tracker
from tracking.sensors import RangeBearingSensor, Scan
from tracking.trackers import KalmanTracker, Tracker

__all__ = ["EstimateSet", "KalmanTracker", "OracleTracker", "RangeBearingSensor", "Scan", "TRACKERS", "Tracker",
           "make_tracker"]
