"""Tracking: noisy measurements to per-obstacle Gaussian estimates for the planner."""

from tracking.estimates import EstimateSet
from tracking.oracle import OracleTracker

__all__ = ["EstimateSet", "OracleTracker"]
