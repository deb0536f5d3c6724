"""Track management as parts a :class:`~papf.tracking.trackers.KalmanTracker` is composed
of (as Stone Soup separates initiator, deleter and updater): how tracks start, when a
tentative track is confirmed, when a confirmed one is deleted, and when a diverged one is
restarted. Each is swapped by a parameter of the tracker."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from scipy.special import chdtri

from papf.core.validation import check_positive_integer
from papf.tracking.measurements import point_converted


@dataclass
class Track:
    """One track: its filter and the bookkeeping the parts below read and write."""

    track_id: int
    filter: object
    confirmed: bool
    label: int  # the true obstacle whose detection it took last (ground truth, for evaluation), −1 clutter
    last_update: float
    history: deque = field(default_factory=deque)  # hits/misses of scans it was in view for
    misses: int = 0  # consecutive misses counted while in view
    recent_nis: deque = field(default_factory=deque)
    edge: object = None  # its misses at the edge of the coverage (negative_information.MissHistory)


def detection_state(model, z, R, pose):
    """(x0, P0) of a track started from one detection: the converted position and
    covariance J R Jᵀ (:mod:`papf.tracking.measurements`)."""
    return model.initial(*point_converted(z, R, pose))


@dataclass(frozen=True)
class PriorInitiator:
    """``start="prior"``: one confirmed track per obstacle of the scenario from its μ/Σ
    (and velocity belief), as from a map or AIS."""

    name = "prior"

    def initial_tracks(self, scenario, model):
        """(x0, P0, label) of the tracks an episode starts with."""
        return [(*model.initial(o.mean, o.cov, o.velocity, o.velocity_cov), label)
                for label, o in enumerate(scenario.obstacles)]


@dataclass(frozen=True)
class MeasurementInitiator:
    """``start="measurement"``: no track at the start; every track from detections."""

    name = "measurement"

    def initial_tracks(self, scenario, model):
        return []


INITIATORS = {"prior": PriorInitiator, "measurement": MeasurementInitiator}


@dataclass(frozen=True)
class MOfNConfirmation:
    """A tentative track is confirmed after ``m`` hits in its first ``n`` scans, and
    deleted when it can no longer reach ``m``."""

    m: int = 3
    n: int = 5

    def __post_init__(self):
        if not (1 <= self.m <= self.n):
            raise ValueError(f"confirm must be (M, N) with 1 <= M <= N, got {(self.m, self.n)!r}")

    def keep(self, track: Track) -> bool:
        """Confirm ``track`` if it has its hits; False if it can no longer get them."""
        hits = sum(track.history)
        if hits >= self.m:
            track.confirmed = True
            return True
        return hits + (self.n - len(track.history)) >= self.m


@dataclass(frozen=True)
class MissDeletion:
    """A confirmed track is deleted after ``after`` consecutive misses (counted only while
    it was surely in view)."""

    after: int = 6

    def __post_init__(self):
        check_positive_integer(self.after, "delete_after")

    def keep(self, track: Track) -> bool:
        return track.misses < self.after


@dataclass(frozen=True)
class NISDivergenceReset:
    """Divergence monitoring: GNN's hard decisions occasionally update a track with
    clutter, and a static track's covariance is then too small to recover. When the mean
    NIS of a track's last ``window`` updates exceeds the ``probability`` quantile of
    χ²(2W)/W, the track is restarted from its latest detection (P0 = J R Jᵀ), keeping its id."""

    window: int = 5
    probability: float = 0.999

    def __post_init__(self):
        check_positive_integer(self.window, "nis_window")
        if not 0 < self.probability < 1:
            raise ValueError(f"nis_reset_probability must be in (0, 1), got {self.probability!r}")
        w = int(self.window)
        object.__setattr__(self, "_limit", float(chdtri(2 * w, 1.0 - self.probability) / w))  # chi2.ppf(p, 2w)/w

    def diverged(self, track: Track, nis: float) -> bool:
        """Record the update's NIS; whether the track has diverged (then its window is cleared)."""
        track.recent_nis.append(nis)
        if len(track.recent_nis) > self.window:
            track.recent_nis.popleft()
        if len(track.recent_nis) == self.window and np.mean(track.recent_nis) > self._limit:
            track.recent_nis.clear()
            return True
        return False


@dataclass(frozen=True)
class NoDivergenceReset:
    """No divergence monitoring: a track is never restarted."""

    def diverged(self, track: Track, nis: float) -> bool:
        return False
