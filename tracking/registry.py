"""Trackers by name: a read-only mapping from registry name to a constructor."""

from __future__ import annotations

from functools import partial
from types import MappingProxyType

from planning.registry import build
from tracking.oracle import OracleTracker
from tracking.trackers import KalmanTracker

TRACKERS = MappingProxyType({
    "oracle": OracleTracker,
    "ekf": partial(KalmanTracker, filter="ekf"),
    "ukf": partial(KalmanTracker, filter="ukf"),
    "converted-kf": partial(KalmanTracker, filter="converted-kf"),
})


def make_tracker(name: str, **params):
    """A fresh tracker ``name`` built with ``params``."""
    return build("tracker", TRACKERS, name, params)
