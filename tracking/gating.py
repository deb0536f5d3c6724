"""The per-scan geometry of association, compiled: every (track, detection) innovation's
squared Mahalanobis distance, each track's ln det S, and the chance that each track's
obstacle is in view.

These run once a scan on a handful of tracks and detections, where NumPy's cost per call
(a few microseconds, some thirty calls a scan) outweighs the arithmetic; one compiled call
does the whole table. The formulas are those of :mod:`papf.tracking.measurements`
(ẑ = h(μ), H = ∂h/∂x with the range floored at MIN_RANGE, S = H P Hᵀ + R, the bearing
residual wrapped to (−π, π]); ``tests/test_tracking.py`` checks them against the NumPy
forms they replace (``tests/references.py``) to 1e-12.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.tracking.measurements import MIN_RANGE

_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, error_model="numpy")
def _wrap(a):
    """(−π, π], as :func:`papf.core.angles.wrap_angle`."""
    return math.pi - (math.pi - a) % _TWO_PI


@numba.njit(cache=True, error_model="numpy")
def _predicted(means, covs, R, pose, t):
    """Track t's predicted measurement ẑ = h(μ) = (ρ, b) and its innovation covariance
    S = H P Hᵀ + R, as (ρ, b, s00, s01, s10, s11)."""
    dx, dy = means[t, 0] - pose[0], means[t, 1] - pose[1]
    rho = math.hypot(dx, dy)
    bearing = _wrap(math.atan2(dy, dx) - pose[2])
    r = max(rho, MIN_RANGE)
    h00, h01, h10, h11 = dx / r, dy / r, -dy / (r * r), dx / (r * r)
    p00, p01, p10, p11 = covs[t, 0, 0], covs[t, 0, 1], covs[t, 1, 0], covs[t, 1, 1]
    a00, a01 = h00 * p00 + h01 * p10, h00 * p01 + h01 * p11  # H P
    a10, a11 = h10 * p00 + h11 * p10, h10 * p01 + h11 * p11
    s00 = a00 * h00 + a01 * h01 + R[0, 0]  # H P Hᵀ + R
    s01 = a00 * h10 + a01 * h11 + R[0, 1]
    s10 = a10 * h00 + a11 * h01 + R[1, 0]
    s11 = a10 * h10 + a11 * h11 + R[1, 1]
    return rho, bearing, s00, s01, s10, s11


@numba.njit(cache=True, error_model="numpy")
def _distance(z, d, rho, bearing, s00, s01, s10, s11):
    """Detection d's squared Mahalanobis distance yᵀS⁻¹y from ẑ = (ρ, b), and det S."""
    det = s00 * s11 - s01 * s10
    i00, i01, i10, i11 = s11 / det, -s01 / det, -s10 / det, s00 / det
    y0 = z[d, 0] - rho
    y1 = _wrap(z[d, 1] - bearing)
    return y0 * (i00 * y0 + i01 * y1) + y1 * (i10 * y0 + i11 * y1), det


@numba.njit(cache=True, error_model="numpy")
def _innovations(means, covs, z, R, pose):
    n, m = means.shape[0], z.shape[0]
    d2 = np.empty((n, m))
    log_det = np.empty(n)
    for t in range(n):
        rho, bearing, s00, s01, s10, s11 = _predicted(means, covs, R, pose, t)
        log_det[t] = math.log(s00 * s11 - s01 * s10)
        for d in range(m):
            d2[t, d] = _distance(z, d, rho, bearing, s00, s01, s10, s11)[0]
    return d2, log_det


@numba.njit(cache=True, error_model="numpy")
def _pair_weights(means, covs, z, R, pose, tracks, detections, detection, clutter, gate_probability):
    out = np.empty(tracks.shape[0])
    for i in range(tracks.shape[0]):
        t, d = tracks[i], detections[i]
        rho, bearing, s00, s01, s10, s11 = _predicted(means, covs, R, pose, t)
        d2, det = _distance(z, d, rho, bearing, s00, s01, s10, s11)
        log_track = math.log(detection[t]) - 0.5 * d2 - math.log(_TWO_PI) - 0.5 * math.log(det)
        rest = 1.0 - detection[t] * gate_probability
        if rest <= 0.0 or clutter[d] <= 0.0:
            out[i] = 1.0
        else:
            out[i] = 1.0 / (1.0 + math.exp(math.log(rest) + math.log(clutter[d]) - log_track))
    return out


def association_weights(pairs, means, covs, z, R, pose, detection, clutter, gate_probability: float) -> np.ndarray:
    """(k,) the probability that each assigned detection came from its track rather than
    from clutter: PDA's weight for a single validated detection (Bar-Shalom and Tse),
    β = L₁ / (L₁ + L₀) with L₁ = P N(y; 0, S), P the track's chance of being detected
    (``detection``: P_d times the chance its obstacle is in view), and L₀ = (1 − P P_G) λ_c,
    the detection being clutter while the obstacle went undetected (P_G the gate
    probability, λ_c = ``clutter``, the clutter density at the detection)."""
    tracks = np.array([t for t, _ in pairs], np.int64)
    detections = np.array([d for _, d in pairs], np.int64)
    return _pair_weights(_floats(means, (-1, 2)), _floats(covs, (-1, 2, 2)), _floats(z, (-1, 2)), _floats(R, (2, 2)),
                         _floats(pose), tracks, detections, _floats(detection), _floats(clutter),
                         float(gate_probability))


def innovation_distances(means, covs, z, R, pose) -> tuple[np.ndarray, np.ndarray]:
    """((n, m) squared Mahalanobis distances yᵀS⁻¹y, (n,) ln det S) of n tracks' position
    estimates N(μ, P) ((n, 2), (n, 2, 2)) against m detections (r, b) ((m, 2)) with noise
    R, seen from ``pose``."""
    return _innovations(_floats(means, (-1, 2)), _floats(covs, (-1, 2, 2)), _floats(z, (-1, 2)), _floats(R, (2, 2)),
                        _floats(pose))


@numba.njit(cache=True, error_model="numpy")
def _ndtr(x):
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


@numba.njit(cache=True, error_model="numpy")
def _view(means, covs, pose, max_range, field_of_view):
    n = means.shape[0]
    out = np.empty(n)
    for t in range(n):
        dx, dy = means[t, 0] - pose[0], means[t, 1] - pose[1]
        r = max(math.hypot(dx, dy), 1e-9)
        ux, uy = dx / r, dy / r
        p00, p01, p10, p11 = covs[t, 0, 0], covs[t, 0, 1], covs[t, 1, 0], covs[t, 1, 1]
        radial = math.sqrt(max(ux * (p00 * ux + p01 * uy) + uy * (p10 * ux + p11 * uy), 1e-18))
        inside = _ndtr((max_range - r) / radial)
        if field_of_view < _TWO_PI:
            vx, vy = -uy, ux
            across = math.sqrt(max(vx * (p00 * vx + p01 * vy) + vy * (p10 * vx + p11 * vy), 1e-18)) / r
            off = abs(_wrap(math.atan2(dy, dx) - pose[2]))
            inside *= _ndtr((0.5 * field_of_view - off) / across)
        out[t] = inside
    return out


def view_probabilities(means, covs, pose, max_range: float, field_of_view: float) -> np.ndarray:
    """(n,) the probability that each obstacle N(μ, P) lies in the coverage (range
    ``max_range``, ``field_of_view`` centred on the heading), from the normal along the line
    of sight (range) and across it (angle)."""
    return _view(_floats(means, (-1, 2)), _floats(covs, (-1, 2, 2)), _floats(pose), float(max_range),
                 float(field_of_view))


@numba.njit(cache=True, error_model="numpy")
def _admission(d2, log_det, gate, detection, clutter):
    n, m = d2.shape
    inside = d2 <= gate
    admissible = inside.copy()
    if detection.shape[0] == n and clutter.shape[0] == m:
        log_clutter = np.empty(m)
        for d in range(m):
            log_clutter[d] = math.log(clutter[d])  # ln 0 = −inf: no clutter, every pair in the gate
        for t in range(n):
            log_detection = math.log(detection[t])
            for d in range(m):
                if inside[t, d]:
                    log_track = log_detection - 0.5 * d2[t, d] - math.log(_TWO_PI) - 0.5 * log_det[t]
                    admissible[t, d] = log_track >= log_clutter[d]
    return inside, admissible


def admission(d2, log_det, gate: float, detection=None, clutter=None) -> tuple[np.ndarray, np.ndarray]:
    """((n, m) inside the gate, (n, m) admissible): a pair is admissible inside the gate and,
    given ``detection`` (n,), each track's chance of being detected, and ``clutter`` (m,),
    the clutter density at each detection, when the detection is likelier from the track
    than from clutter: P N(y; 0, S) ≥ λ_c."""
    if detection is None or clutter is None:
        detection = clutter = _NONE
    else:
        detection, clutter = _floats(detection), _floats(clutter)
    return _admission(d2, log_det, float(gate), detection, clutter)


_NONE = np.empty(0)


def _floats(values, shape=(-1,)):
    """``values`` as a C-ordered float array of ``shape`` (no copy when it already is one)."""
    return np.ascontiguousarray(values, float).reshape(shape)


@numba.njit(cache=True)
def uncontended_pairs(admissible):
    """(True, (k, 2) pairs) when no detection is admissible for two tracks nor a track for
    two detections (every admissible pair is then the assignment); (False, empty) when
    there is contention, for ``linear_sum_assignment`` to settle."""
    n, m = admissible.shape
    per_track = np.zeros(n, np.int64)
    per_detection = np.zeros(m, np.int64)
    k = 0
    for t in range(n):
        for d in range(m):
            if admissible[t, d]:
                per_track[t] += 1
                per_detection[d] += 1
                k += 1
    pairs = np.empty((k, 2), np.int64)
    for t in range(n):
        if per_track[t] > 1:
            return False, pairs[:0]
    for d in range(m):
        if per_detection[d] > 1:
            return False, pairs[:0]
    k = 0
    for t in range(n):
        for d in range(m):
            if admissible[t, d]:
                pairs[k, 0], pairs[k, 1] = t, d
                k += 1
    return True, pairs


@numba.njit(cache=True, error_model="numpy")
def _surely_in_view(means, covs, pose, max_range, field_of_view, sigmas, cap):
    n = means.shape[0]
    out = np.empty(n, np.bool_)
    for t in range(n):
        c00, c01, c10, c11 = covs[t, 0, 0], covs[t, 0, 1], covs[t, 1, 0], covs[t, 1, 1]
        half_trace = 0.5 * (c00 + c11)
        major = half_trace + math.sqrt(max(half_trace * half_trace - (c00 * c11 - c01 * c10), 0.0))
        margin = min(sigmas * math.sqrt(major), cap * max_range)
        dx, dy = means[t, 0] - pose[0], means[t, 1] - pose[1]
        r = math.hypot(dx, dy)
        inside = r + margin <= max_range
        if field_of_view < _TWO_PI:
            off_axis = abs(_wrap(math.atan2(dy, dx) - pose[2]))
            inside = inside and off_axis + margin / max(r, 1e-9) <= 0.5 * field_of_view
        out[t] = inside
    return out


def surely_in_view(means, covs, pose, max_range: float, field_of_view: float, *, sigmas: float = 3.0,
                   cap: float = 0.15) -> np.ndarray:
    """(n,) whether each track's mean lies inside the coverage by ``sigmas`` standard
    deviations of its major axis, the margin capped at ``cap`` of the range (the rule by
    which a tracker counts a miss: :meth:`papf.tracking.sensors.Scan.in_view` with these
    margins)."""
    return _surely_in_view(_floats(means, (-1, 2)), _floats(covs, (-1, 2, 2)), _floats(pose), float(max_range),
                           float(field_of_view), float(sigmas), float(cap))
