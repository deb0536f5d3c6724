"""The tracker's contract: scans in, per-track Gaussian estimates out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from papf.core.contracts import declared, stage_name


@runtime_checkable
class Tracker(Protocol):
    """Turns the detections of each scan into estimates for the planner.

    ``reset`` starts an episode (the scenario gives the prior map, if the tracker uses one);
    ``update`` is called every step with the sensor pose and the step's scan (``None``
    between scans) and returns the estimates of all tracks.

    Capabilities (class attributes; these defaults hold for a tracker that does not set
    them):

    needs_measurements : the loop builds a sensor and hands ``update`` its scans; when
        False there is no sensor and ``scan`` is always None (the oracle)
    reports : the runs-table columns :meth:`diagnostics` fills
        (:data:`papf.pipeline.schema.TRACKER_COLUMNS`); a column it does not report gets
        the declared value for a tracker that does not report it
    """

    name: str
    needs_measurements: bool = True
    reports: tuple[str, ...] = ()

    def reset(self, scenario, rng: np.random.Generator) -> None: ...

    def update(self, time: float, sensor_pose, scan) -> "EstimateSet": ...  # papf.tracking.estimates.EstimateSet

    def diagnostics(self) -> dict:
        """The episode's values of the columns in ``reports`` (called once, at its end)."""
        return {}


@dataclass(frozen=True)
class TrackerTraits:
    """What the loop knows of a tracker (:func:`traits`)."""

    name: str
    needs_measurements: bool
    reports: tuple[str, ...]


def traits(tracker) -> TrackerTraits:
    caps = declared(tracker, Tracker)
    return TrackerTraits(stage_name(tracker), bool(caps["needs_measurements"]), tuple(caps["reports"]))


def diagnostics(tracker, reports: tuple[str, ...]) -> dict:
    """The tracker's diagnostics, when it declares that it reports some."""
    return dict(tracker.diagnostics()) if reports else {}
