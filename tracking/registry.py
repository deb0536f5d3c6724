"""Trackers by name (a :class:`papf.core.registry.Registry`)."""

from __future__ import annotations

from functools import partial

from papf.core.registry import Registry
from papf.tracking.oracle import OracleTracker
from papf.tracking.trackers import KalmanTracker

TRACKERS = Registry("tracker", {
    "oracle": OracleTracker,
    "ekf": partial(KalmanTracker, filter="ekf"),
    "ukf": partial(KalmanTracker, filter="ukf"),
    "converted-kf": partial(KalmanTracker, filter="converted-kf"),
})


def make_tracker(name: str, **params):
    """A fresh tracker ``name`` built with ``params``."""
    return TRACKERS.build(name, **params)
