"""Trackers by name: a read-only mapping from registry name to a constructor."""

from __future__ import annotations

from functools import partial
from types import MappingProxyType

from tracking.oracle import OracleTracker
from tracking.trackers import KalmanTracker

TRACKERS = MappingProxyType({
    "oracle": OracleTracker,
    "ekf": partial(KalmanTracker, filter="ekf"),
    "ukf": partial(KalmanTracker, filter="ukf"),
    "converted-kf": partial(KalmanTracker, filter="converted-kf"),
})


def make_tracker(name: str, **params):
    """A fresh tracker ``name`` built with ``params``; unknown names and keyword arguments
    are a ValueError that lists the valid ones."""
    try:
        factory = TRACKERS[name]
    except KeyError:
        raise ValueError(f"unknown tracker {name!r}; known: {', '.join(TRACKERS)}") from None
    try:
        return factory(**params)
    except TypeError as err:
        raise ValueError(f"tracker {name!r}: {err}") from None
