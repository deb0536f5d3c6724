"""Multi-obstacle trackers: detections in, per-track Gaussian estimates out.

A :class:`KalmanTracker` is composed of a filter (one filterpy filter per track: EKF, UKF
or converted-measurement KF), a motion model, an associator and its track-management
rules; swapping EKF for UKF is swapping the ``filter`` name.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from papf.core.tracker import Tracker
from papf.tracking.association import GNNAssociator
from papf.tracking.estimates import EstimateSet
from papf.tracking.filters import FILTERS
from papf.tracking.gating import association_weights, surely_in_view
from papf.tracking.management import (
    INITIATORS,
    MissDeletion,
    MOfNConfirmation,
    NISDivergenceReset,
    NoDivergenceReset,
    Track,
    detection_state,
)
from papf.tracking.measurements import MIN_RANGE
from papf.tracking.models import MODELS, ConstantVelocityModel, StaticModel
from papf.tracking.negative_information import MissHistory
from papf.tracking.sensors import check_update


@dataclass
class KalmanTracker(Tracker):
    """Kalman-filter tracker with GNN association and M-of-N track management.

    Parameters
    ----------
    filter : "ekf", "ukf" or "converted-kf" (filterpy ExtendedKalmanFilter,
        UnscentedKalmanFilter, KalmanFilter)
    model : motion model, by name or object; "auto" (the default) follows the scenario at
        each reset: :class:`papf.tracking.models.ConstantVelocityModel` when any obstacle moves,
        else :class:`papf.tracking.models.StaticModel` (a static model cannot follow a moving
        obstacle, and the grid spec check warns when one is asked for on such a scenario)
    start : "prior" starts one confirmed track per obstacle of the scenario from its μ/Σ
        (as from a map or AIS); "measurement" starts tentative tracks from detections only,
        with P0 = J R Jᵀ. Detections no track takes always start tentative tracks.
    confirm : (M, N), a tentative track is confirmed after M hits in its first N scans, and
        deleted when it can no longer reach M (4 of 6: a clutter pair rarely persists)
    delete_after : a confirmed track is deleted after this many consecutive misses, counted
        only while its predicted position was inside the sensor's range and field of view
        (a static obstacle behind the vehicle is not forgotten)
    divergence : what becomes of a track whose innovations stop fitting. "off" (the
        default): nothing special; a diverged track no longer gates its obstacle's
        detections, is deleted after ``delete_after`` misses in view, and the obstacle is
        found again from several detections (``confirm``), never from one. "nis": the NIS
        monitor, which restarts a track from its latest detection (P0 = J R Jᵀ, keeping its
        id) when the mean NIS of its last ``nis_window`` updates exceeds the
        ``nis_reset_probability`` quantile of χ²(2W)/W (counted in ``reset_tracks``); with
        ~1,500 updates a run its false-alarm rate restarts healthy tracks, from the outlier
        that raised the alarm. Or any object with ``diverged(track, nis) -> bool``.
    nis_window, nis_reset_probability : the NIS monitor's settings
    in_view_only : associate a track only while it is surely in view (its misses are counted
        only then either way). Off by default: every track takes the detections that gate with
        it, so a track whose own covariance puts its 3σ margin past the range stays associable
    confirmed_first : assign the detections to confirmed tracks first, tentative tracks
        sharing what they leave (on by default: a tentative track started from an outlier of
        a confirmed one must not take that track's later detections, its broad P0 making it
        look closer)
    clutter_test : admit a (track, detection) pair only when the detection is likelier from
        the track (P_d times the chance the obstacle is in view, times N(y; 0, S)) than from
        clutter (the scan's clutter density); on by default: a broad prior at the edge of
        coverage takes no clutter while its obstacle is away
    negative_information : in that test, weigh the chance that a track's obstacle is in
        view by the scans since its last detection in which nothing came inside its gate
        while it was not surely in view (:mod:`papf.tracking.negative_information`): a prior
        whose obstacle is just beyond the range does not take the clutter there
    soft_update : weigh each assigned detection's update by the probability that it is the
        track's obstacle rather than clutter (PDA with one validated detection:
        :func:`papf.tracking.gating.association_weights`), the estimate then the
        moment-matched mixture of the updated and the predicted state
        (:func:`papf.tracking.filters.moment_matched`). On by default: a broad prior at the
        edge of coverage that takes a clutter detection on uncertain odds keeps that doubt
        in its covariance, so its obstacle's detections still gate when they come. Elsewhere
        the update is nearly the filter's own: on case 2 (5 runs, 19,053 updates) half the
        weights fall short of 1 by about 2e-5 or less, 99 % by less than 1.2e-3, and 0.14 % by
        more than 0.01 (``benchmarks/soft_update.py``).
        A filter wrapper's ``update(z, pose, R, weight)`` takes the weight.

    ``start``, ``confirm`` and ``delete_after`` may likewise be a part: an object with
    ``initial_tracks(scenario, model)`` (an initiator), ``keep(track)`` (a confirmation,
    applied to tentative tracks; a deletion, applied to confirmed ones).

    Track management is composed of parts (:mod:`papf.tracking.management`): the
    initiator (``start``), the confirmation (``confirm``), the deletion (``delete_after``)
    and the divergence reset (``divergence``); each is swapped by its parameter.
    """

    filter: str = "ekf"
    model: object = "auto"
    associator: GNNAssociator = field(default_factory=GNNAssociator)
    start: str = "prior"
    confirm: tuple[int, int] = (4, 6)
    delete_after: int = 6
    nis_window: int = 5
    nis_reset_probability: float = 0.999
    divergence: object = "off"
    in_view_only: bool = False
    confirmed_first: bool = True
    clutter_test: bool = True
    negative_information: bool = False
    soft_update: bool = True

    def __post_init__(self):
        self.follows_scenario = isinstance(self.model, str) and self.model == "auto"
        self._model_label = self.model if isinstance(self.model, str) else getattr(self.model, "name", repr(self.model))
        if self.follows_scenario:
            self._motion = StaticModel()  # until reset sees the scenario
        elif isinstance(self.model, str):  # by name, as a grid spec gives it
            self._motion = MODELS.lookup(self.model)()
        else:
            self._motion = self.model
        if self.filter not in FILTERS:
            raise ValueError(f"unknown filter {self.filter!r}; known: {', '.join(FILTERS)}")
        # the parts of track management (papf.tracking.management): each parameter is a
        # part's setting, or the part itself
        if hasattr(self.start, "initial_tracks"):
            self.initiator = self.start
        elif isinstance(self.start, str) and self.start in INITIATORS:
            self.initiator = INITIATORS[self.start]()
        else:
            raise ValueError(f"start must be 'prior' or 'measurement', got {self.start!r}")
        if hasattr(self.confirm, "keep"):
            self.confirmation = self.confirm
        else:
            m, n = self.confirm
            if not (1 <= m <= n):
                raise ValueError(f"confirm must be (M, N) with 1 <= M <= N, got {self.confirm!r}")
            self.confirmation = MOfNConfirmation(m, n)
        self.deletion = self.delete_after if hasattr(self.delete_after, "keep") else MissDeletion(self.delete_after)
        monitor = NISDivergenceReset(self.nis_window, self.nis_reset_probability)  # checks them either way
        if isinstance(self.divergence, str) and self.divergence == "nis":
            self._divergence = monitor
        elif isinstance(self.divergence, str) and self.divergence == "off":
            self._divergence = NoDivergenceReset()
        elif hasattr(self.divergence, "diverged"):
            self._divergence = self.divergence
        else:
            raise ValueError(f"divergence must be 'off', 'nis' (the NIS monitor) or an object with diverged(track, nis), "
                             f"got {self.divergence!r}")
        if self.negative_information and not self.clutter_test:
            raise ValueError("negative_information weighs the clutter test: it needs clutter_test = true")
        self.name = self.filter
        self._tracks: list[Track] = []

    needs_measurements = True
    reports = ("dropped_measurements", "repaired_covariances", "reset_tracks", "nis_mean", "tracker_model")

    def params(self) -> dict:
        """The constructor's arguments as given (the model by name: "auto" follows the
        scenario, and the model a run used is its ``tracker_model``)."""
        params = {"filter": self.filter, "model": self._model_label, "associator": self.associator,
                  "start": self.start, "confirm": self.confirm, "delete_after": self.delete_after,
                  "divergence": self.divergence, "nis_window": self.nis_window,
                  "nis_reset_probability": self.nis_reset_probability, "in_view_only": self.in_view_only,
                  "confirmed_first": self.confirmed_first, "clutter_test": self.clutter_test,
                  "negative_information": self.negative_information, "soft_update": self.soft_update}
        return params

    @property
    def motion_model(self):
        """The motion model in use (with ``model="auto"``, the one the last reset chose)."""
        return self._motion

    def reset(self, scenario, rng):
        if self.follows_scenario:
            self._motion = ConstantVelocityModel() if any(o.moving for o in scenario.obstacles) else StaticModel()
        self._tracks = []
        self._next_id = 0
        self._time = 0.0
        self.dropped_measurements = 0
        self.repaired_covariances = 0
        self.reset_tracks = 0
        self.nis: list[float] = []
        for x0, P0, label in self.initiator.initial_tracks(scenario, self._motion):
            self._spawn(x0, P0, confirmed=True, label=label, time=0.0)

    def _spawn(self, x0, P0, *, confirmed, label, time):
        track = Track(self._next_id, FILTERS[self.filter](self._motion, x0, P0), confirmed, label, time)
        self._next_id += 1
        self._tracks.append(track)
        return track

    def update(self, time, sensor_pose, scan):
        check_update(time, sensor_pose, scan)
        dt = time - self._time
        if dt < 0:
            raise ValueError(f"tracker time went backwards: {time} after {self._time}")
        # predict even for dt = 0: the UKF draws its sigma points in predict
        for track in self._tracks:
            track.filter.predict(dt)
        self._time = time
        if scan is not None:
            self._scan(time, scan)
        return self.estimates()

    def _scan(self, time, scan):
        z = np.asarray(scan.z, float).reshape(-1, 2)
        valid = np.isfinite(z).all(axis=1) & (z[:, 0] >= MIN_RANGE)
        origin = np.asarray(scan.origin)
        if not valid.all():
            self.dropped_measurements += int((~valid).sum())  # NaN/inf, or at zero range (no bearing)
            z, origin = z[valid], origin[valid]
        z = np.ascontiguousarray(z)
        origin = origin.tolist()
        pose = np.asarray(scan.pose, float)
        means, covs, _, _ = self._gather()
        # A track's misses are counted only when its obstacle is surely in view: the predicted
        # mean inside the coverage by three standard deviations of its major axis (capped at
        # 15 % of the range), so that an obstacle behind the vehicle or beyond its range is
        # not forgotten. Every track takes the detections that gate with it, in view or not,
        # so that a track whose own covariance puts its margin outside the coverage stays
        # associable (with in_view_only, the rule before issue 12, a track is associated only
        # when surely in view).
        in_view = surely_in_view(means, covs, pose, scan.max_range, scan.field_of_view, sigmas=3.0, cap=0.15)
        eligible = in_view if self.in_view_only else None
        # (confirmed_first) confirmed tracks first: a tentative track started from an outlier of
        # a confirmed one must not take that track's later detections (its broad P0 makes it
        # look closer)
        first = np.array([t.confirmed for t in self._tracks], bool) if self.confirmed_first else None
        # and a detection goes to a track only if it is likelier from the track than from
        # clutter, the track's P_d weighted by the chance that its obstacle is in view: a
        # broad prior at the edge of coverage takes no clutter while its obstacle is away
        detection = clutter = None
        if (self.clutter_test or self.soft_update) and len(means):
            detection = scan.detection_probability * scan.view_probability(means, covs)
            clutter = scan.clutter_density(z[:, 0])
            if self.negative_information:
                for ti, track in enumerate(self._tracks):
                    if track.edge is not None:
                        detection[ti] *= track.edge.view_factor(means[ti], covs[ti], pose, scan.max_range,
                                                                scan.detection_probability)
        tested = self.clutter_test and detection is not None
        pairs, missed, unused, gated = self.associator.associate_gated(
            means, covs, z, scan.R, pose, eligible=eligible, first=first, detection=detection if tested else None,
            clutter=clutter if tested else None)
        if self.negative_information:
            paired = {ti for ti, _ in pairs}
            for ti, track in enumerate(self._tracks):
                if ti in paired:
                    track.edge = None
                elif not in_view[ti] and not gated[ti]:  # nothing came near it: a miss at the edge
                    if track.edge is None:
                        track.edge = MissHistory()
                    track.edge.miss(means[ti], covs[ti], pose, scan.max_range)
        if not self.in_view_only:
            seen = in_view.tolist()
            missed = [ti for ti in missed if seen[ti]]
        weights = [1.0] * len(pairs)
        if self.soft_update and pairs:
            weights = association_weights(pairs, means, covs, z, scan.R, pose, detection, clutter,
                                          getattr(self.associator, "gate_probability", 1.0)).tolist()
        for (ti, di), weight in zip(pairs, weights):
            track = self._tracks[ti]
            nis, repaired = track.filter.update(z[di], pose, scan.R, weight)
            self.nis.append(nis)
            self.repaired_covariances += int(repaired)
            track.last_update = time
            if origin[di] >= 0:  # evaluation only: which true obstacle this track now follows
                track.label = int(origin[di])
            track.misses = 0
            track.history.append(True)
            if self._divergence.diverged(track, nis):  # restarted from its latest detection, keeping its id
                track.filter = FILTERS[self.filter](self._motion, *detection_state(self._motion, z[di], scan.R, pose))
                self.reset_tracks += 1
        for ti in missed:
            track = self._tracks[ti]
            track.misses += 1
            track.history.append(False)
        # a tentative track has N scans to be confirmed, whether it was in view or not
        updated = {ti for ti, _ in pairs} | set(missed)
        for ti, track in enumerate(self._tracks):
            if not track.confirmed and ti not in updated:
                track.history.append(False)
        for di in unused:
            x0, P0 = detection_state(self._motion, z[di], scan.R, pose)
            track = self._spawn(x0, P0, confirmed=False, label=int(origin[di]), time=time)
            track.history.append(True)
        self._manage()

    def _manage(self):
        self._tracks = [track for track in self._tracks
                        if (self.deletion.keep(track) if track.confirmed else self.confirmation.keep(track))]

    def _gather(self):
        """The tracks' position means (n, 2) and covariances (n, 2, 2), and their full
        states (n, dim) and covariances (n, dim, dim), each gathered once."""
        dim = self._motion.dim
        views = [t.filter.state_view() for t in self._tracks]
        states = np.array([x for x, _ in views], float).reshape(-1, dim)
        covs = np.array([P for _, P in views], float).reshape(-1, dim, dim)
        return states[:, :2], covs[:, :2, :2], states, covs

    def estimates(self) -> EstimateSet:
        tracks = self._tracks
        means, covs, states, state_covs = self._gather()
        velocity = self._motion.has_velocity
        return EstimateSet(
            np.array([t.track_id for t in tracks], int),
            np.ascontiguousarray(means),
            np.ascontiguousarray(covs),
            np.array([t.confirmed for t in tracks], bool),
            np.array([t.last_update for t in tracks], float),
            labels=np.array([t.label for t in tracks], int),
            velocities=np.ascontiguousarray(states[:, 2:4]) if velocity else None,
            velocity_covs=np.ascontiguousarray(state_covs[:, 2:4, 2:4]) if velocity else None,
            cross_covs=np.ascontiguousarray(state_covs[:, :2, 2:4]) if velocity else None,
        )

    def diagnostics(self) -> dict:
        """Counts for the episode summary."""
        return {"dropped_measurements": self.dropped_measurements,
                "repaired_covariances": self.repaired_covariances,
                "reset_tracks": self.reset_tracks,
                "nis_mean": float(np.mean(self.nis)) if self.nis else float("nan"),
                "tracker_model": self._motion.name}
