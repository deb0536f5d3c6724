"""Sensors: the true world in, noisy detections out."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from papf.core.angles import wrap_angle
from papf.core.sensor import Sensor
from papf.core.validation import check_positive
from papf.tracking.gating import _wrap, view_probabilities


@dataclass(frozen=True, eq=False)
class Scan:
    """One scan: detections (r, b) with their noise covariance and the sensor's pose.

    z : (m, 2) range [m] and bearing relative to the heading [rad]
    R : (2, 2) measurement noise covariance of every detection
    pose : (3,) sensor pose (x, y, heading) at the scan
    origin : (m,) index of the true obstacle a detection came from, −1 for clutter
        (ground truth, for evaluation only: trackers must not use it except to label)
    max_range, field_of_view : the sensor's coverage, so a tracker can tell whether a
        track was in view when it was missed
    detection_probability, clutter_rate : the sensor's P_d and mean number of false
        detections per scan (uniform over the area in view), so that a tracker can weigh a
        detection's fit to a track against its being clutter (a sensor that does not know
        them leaves the defaults: every detection, no clutter)
    """

    time: float
    z: np.ndarray
    R: np.ndarray
    pose: np.ndarray
    origin: np.ndarray
    max_range: float
    field_of_view: float
    detection_probability: float = 1.0
    clutter_rate: float = 0.0

    def clutter_density(self, ranges=None) -> np.ndarray:
        """The clutter's density in measurement space (r, b) [1/(m rad)] at each detection, or
        at ``ranges``: uniform over the area in view, λ 2r / (R_max² FOV)."""
        r = np.asarray(self.z, float).reshape(-1, 2)[:, 0] if ranges is None else np.asarray(ranges, float)
        return self.clutter_rate * 2.0 * r / (self.max_range**2 * self.field_of_view)

    def view_probability(self, means, covs) -> np.ndarray:
        """The probability that each track's obstacle, N(mean, cov) (n, 2), (n, 2, 2), lies in
        the coverage, from the normal along the line of sight (range) and across it (angle)."""
        return view_probabilities(means, covs, self.pose, self.max_range, self.field_of_view)  # compiled

    def in_view(self, positions, margins=None) -> np.ndarray:
        """Whether each of the (n, 2) positions is inside the sensor's range and field of
        view, by at least ``margins`` (n,) [m] (e.g. three standard deviations of a track,
        so that a track whose obstacle may lie just outside is not counted as missed)."""
        positions = np.asarray(positions, float).reshape(-1, 2)
        margins = np.zeros(len(positions)) if margins is None else np.asarray(margins, float)
        dx, dy = positions[:, 0] - self.pose[0], positions[:, 1] - self.pose[1]
        r = np.hypot(dx, dy)
        inside = r + margins <= self.max_range
        if self.field_of_view < 2 * math.pi:
            off_axis = np.abs(wrap_angle(np.arctan2(dy, dx) - self.pose[2]))
            inside &= off_axis + margins / np.maximum(r, 1e-9) <= 0.5 * self.field_of_view
        return inside


def check_update(time, sensor_pose, scan) -> None:
    """What a tracker checks of its inputs: a finite time, a finite pose (x, y, heading)
    and, when there is a scan, a well-formed one (a ValueError naming the defect)."""
    if isinstance(time, bool) or not isinstance(time, (int, float, np.floating, np.integer)) or not math.isfinite(time):
        raise ValueError(f"tracker time must be a finite number of seconds, got {time!r}")
    if not _finite_pose(sensor_pose):
        raise ValueError(f"sensor pose must be three finite numbers (x, y, heading), got {sensor_pose!r}")
    if scan is None:
        return
    z = scan.z if isinstance(scan.z, np.ndarray) and scan.z.dtype == float else np.asarray(scan.z, dtype=float)
    if z.ndim != 2 or z.shape[1] != 2:
        raise ValueError(f"scan.z must be (m, 2) ranges and bearings, got shape {z.shape}")
    origin = np.asarray(scan.origin)
    if origin.shape != (z.shape[0],):
        raise ValueError(f"scan.origin must hold one entry per detection ({z.shape[0]}), got shape {origin.shape}")
    R = np.asarray(scan.R, dtype=float)
    if R.shape != (2, 2) or not _finite(R[0, 0], R[0, 1], R[1, 0], R[1, 1]) or R[0, 0] <= 0 or R[1, 1] <= 0:
        raise ValueError(f"scan.R must be a finite (2, 2) noise covariance with positive variances, got {scan.R!r}")
    if not _finite_pose(scan.pose):
        raise ValueError(f"scan.pose must be three finite numbers (x, y, heading), got {scan.pose!r}")


def _finite(*values) -> bool:
    return all(math.isfinite(v) for v in values)


def _finite_pose(pose) -> bool:
    """Whether ``pose`` is three finite numbers (checked in scalar arithmetic: once a step)."""
    if isinstance(pose, np.ndarray) and pose.shape == (3,) and pose.dtype == float:
        x, y, heading = pose.tolist()
        return math.isfinite(x) and math.isfinite(y) and math.isfinite(heading)
    try:
        pose = np.asarray(pose, dtype=float)
    except (TypeError, ValueError):
        return False
    return pose.shape == (3,) and _finite(pose[0], pose[1], pose[2])


@dataclass(frozen=True)
class RangeBearingSensor(Sensor):
    """Range and bearing to each true obstacle, on the vehicle.

    Parameters
    ----------
    sigma_range : σ_r [m] of the Gaussian range noise
    sigma_bearing : σ_b [rad] of the Gaussian bearing noise (default 2°)
    max_range : [m]
    field_of_view : total angle [rad] centred on the heading (2π: all round)
    detection_probability : P_d of detecting an obstacle in view
    clutter_rate : mean number λ of false detections per scan (Poisson), uniform over
        the area in view
    scan_period : a scan every this many steps
    """

    sigma_range: float = 0.5
    sigma_bearing: float = math.radians(2.0)
    max_range: float = 30.0
    field_of_view: float = 2 * math.pi
    detection_probability: float = 0.95
    clutter_rate: float = 0.5
    scan_period: int = 1

    def __post_init__(self):
        check_positive(self.sigma_range, "sensor sigma_range")
        check_positive(self.sigma_bearing, "sensor sigma_bearing")
        check_positive(self.max_range, "sensor max_range")
        if not 0 < self.field_of_view <= 2 * math.pi:
            raise ValueError(f"sensor field_of_view must be in (0, 2π], got {self.field_of_view!r}")
        if not 0 <= self.detection_probability <= 1:
            raise ValueError(f"sensor detection_probability must be in [0, 1], got {self.detection_probability!r}")
        if not (math.isfinite(self.clutter_rate) and self.clutter_rate >= 0):
            raise ValueError(f"sensor clutter_rate must be >= 0, got {self.clutter_rate!r}")
        if int(self.scan_period) != self.scan_period or self.scan_period < 1:
            raise ValueError(f"sensor scan_period must be a positive integer, got {self.scan_period!r}")

    @property
    def noise(self) -> np.ndarray:
        return np.diag([self.sigma_range**2, self.sigma_bearing**2])

    def scans_at(self, step: int) -> bool:
        return step % int(self.scan_period) == 0

    def measure(self, time: float, pose, truth, rng: np.random.Generator) -> Scan:
        """A scan of the true obstacle positions ``truth`` (n, 2) from ``pose``: each obstacle
        in view detected with probability P_d, its range and bearing with Gaussian noise
        (the range's magnitude, the bearing wrapped), then Poisson clutter uniform over the
        area in view. The geometry is compiled (:func:`_in_view` and :func:`_detections`:
        the operations of :func:`papf.tracking.measurements.range_bearing` and NumPy's, so
        the same bits but for arctan2, which numba takes from the C library and NumPy 2.x
        may take from its SIMD routines, a last-bit difference on some inputs); the draws
        are the generator's, in the same order."""
        pose = np.asarray(pose, float)
        truth = np.ascontiguousarray(np.asarray(truth, float).reshape(-1, 2))
        half_fov = 0.5 * self.field_of_view
        r, b, visible = _in_view(truth, float(pose[0]), float(pose[1]), float(pose[2]), float(self.max_range),
                                 half_fov)
        detected = visible & (rng.random(truth.shape[0]) < self.detection_probability)
        noise = rng.standard_normal((int(np.count_nonzero(detected)), 2))
        n_clutter = rng.poisson(self.clutter_rate)
        clutter_range, clutter_bearing = rng.random(n_clutter), rng.uniform(-half_fov, half_fov, n_clutter)
        z, origin = _detections(r, b, detected, noise, float(self.sigma_range), float(self.sigma_bearing),
                                clutter_range, clutter_bearing, float(self.max_range))
        return Scan(time, z, self.noise, pose, origin,
                    self.max_range, self.field_of_view, self.detection_probability, self.clutter_rate)


@numba.njit(cache=True, error_model="numpy")
def _in_view(truth, x, y, heading, max_range, half_fov):
    """(r, b, visible) of each true position (n, 2) seen from (x, y, heading): h(x) of
    :func:`papf.tracking.measurements.range_bearing` and whether it lies within the range
    and the field of view."""
    n = truth.shape[0]
    r, b = np.empty(n), np.empty(n)
    visible = np.empty(n, dtype=np.bool_)
    for i in range(n):
        dx, dy = truth[i, 0] - x, truth[i, 1] - y
        r[i] = np.hypot(dx, dy)
        b[i] = _wrap(np.arctan2(dy, dx) - heading)
        visible[i] = r[i] <= max_range and abs(b[i]) <= half_fov
    return r, b, visible


@numba.njit(cache=True, error_model="numpy")
def _detections(r, b, detected, noise, sigma_range, sigma_bearing, clutter_range, clutter_bearing, max_range):
    """(z (m, 2), origin (m,)): the detected obstacles' (|r + σ_r n₀|, wrap(b + σ_b n₁)) in
    index order with their indices, then the clutter (R_max √u, its bearing) with −1."""
    count = 0
    for i in range(detected.shape[0]):
        if detected[i]:
            count += 1
    m = count + clutter_range.shape[0]
    z = np.empty((m, 2))
    origin = np.empty(m, dtype=np.int64)
    j = 0
    for i in range(detected.shape[0]):
        if detected[i]:
            z[j, 0] = abs(r[i] + noise[j, 0] * sigma_range)
            z[j, 1] = _wrap(b[i] + noise[j, 1] * sigma_bearing)
            origin[j] = i
            j += 1
    for k in range(clutter_range.shape[0]):
        z[count + k, 0] = max_range * np.sqrt(clutter_range[k])
        z[count + k, 1] = clutter_bearing[k]
        origin[count + k] = -1
    return z, origin
