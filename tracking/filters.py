"""One obstacle's Kalman filter, wrapping filterpy.

Each wrapper holds one filterpy filter and offers the same three operations: ``predict``,
``update`` with a range/bearing detection (returning its NIS), and ``mean``/``cov`` copied
out. After every update the covariance is checked and, if it lost symmetry or positive
definiteness, repaired (symmetrised, eigenvalues floored) and counted.

filterpy 2.0 pitfalls avoided here: ``ExtendedKalmanFilter.predict_update`` is never used
(predict, then update); the EKF's state is kept as a column (dim_x, 1) and every
measurement passed as one, so no silent broadcasting; the UKF gets a circular mean and a
wrapped residual for the bearing, and its covariance (no Joseph form) is repaired when
needed; the cubature filter, which ignores ``z_mean_fn``, is not used.

The EKF and KF wrappers hold filterpy's classes as they are. The UKF's holds a subclass
(:mod:`papf.tracking.unscented`) whose sigma-point sums are compiled, through the hooks
filterpy's UnscentedKalmanFilter offers; its predict and update are filterpy's.
"""

from __future__ import annotations

import functools

import numba
import numpy as np

from papf.core.angles import wrap_scalar
from papf.core.registry import Registry
from papf.tracking.measurements import (
    MIN_RANGE,
    circular_mean,
    converted_covariance,
    measurement_residual,
    point_range_bearing,
    point_range_bearing_jacobian,
    polar_to_cartesian,
)

# Smallest eigenvalue a repaired covariance keeps, relative to its largest (and absolute).
EIGENVALUE_FLOOR = 1e-9


def _filterpy():
    """filterpy.kalman, imported when the first filter is made (it imports scipy.stats: a
    second that a process which tracks nothing, a summary or an oracle grid, need not pay)."""
    from filterpy import kalman

    return kalman


@functools.lru_cache(maxsize=128)
def _cached_motion(model, dt):
    F, Q = np.array(model.F(dt), float), np.array(model.Q(dt), float)
    F.setflags(write=False)
    Q.setflags(write=False)
    return F, Q


def motion_matrices(model, dt) -> tuple[np.ndarray, np.ndarray]:
    """(F(dt), Q(dt)) of a motion model, read-only and shared by every track of that model
    (built once per step length; a model that cannot be hashed builds them each time)."""
    try:
        return _cached_motion(model, float(dt))
    except TypeError:
        return model.F(dt), model.Q(dt)


def repair_covariance(P: np.ndarray) -> tuple[np.ndarray, bool]:
    """(P', repaired): P symmetrised; if it was not symmetric (beyond round-off) or is not
    positive definite, repaired (eigenvalues floored) and reported."""
    if P.shape == (2, 2):  # the static model's covariance, in scalar arithmetic
        a, b, c, d = float(P[0, 0]), float(P[0, 1]), float(P[1, 0]), float(P[1, 1])
        off = 0.5 * (b + c)
        scale = max(abs(a), abs(off), abs(d))
        asym = abs(b - c) > 1e-9 * scale + 1e-15
        if a > 0 and a * d - off * off > EIGENVALUE_FLOOR * scale * scale:
            return np.array([[a, off], [off, d]]), asym
    sym = 0.5 * (P + P.T)
    scale = float(np.abs(sym).max())
    asym = float(np.abs(P - P.T).max()) > 1e-9 * scale + 1e-15
    if P.shape == (2, 2):
        pd = sym[0, 0] > 0 and sym[0, 0] * sym[1, 1] - sym[0, 1] ** 2 > EIGENVALUE_FLOOR * scale * scale
    else:
        try:
            np.linalg.cholesky(sym)
            pd = True
        except np.linalg.LinAlgError:
            pd = False
    if pd:
        return sym, asym
    w, v = np.linalg.eigh(sym)
    floor = max(EIGENVALUE_FLOOR * max(w.max(), 0.0), EIGENVALUE_FLOOR)
    return (v * np.maximum(w, floor)) @ v.T, True


@numba.njit(cache=True)
def moment_matched(x0, P0, x1, P1, weight):
    """(x, P) of the mixture (1 − w) N(x0, P0) + w N(x1, P1) matched by its first two
    moments: x = x0 + w d, P = (1 − w) P0 + w P1 + w (1 − w) d dᵀ with d = x1 − x0 (the
    PDA update of a track with one detection that is its obstacle's with probability w).
    Compiled: it runs once per update, where NumPy's per-call cost is the whole cost."""
    n = x0.shape[0]
    x = np.empty(n)
    P = np.empty((n, n))
    spread = weight * (1.0 - weight)
    for i in range(n):
        x[i] = x0[i] + weight * (x1[i] - x0[i])
    for i in range(n):
        for j in range(n):
            P[i, j] = (1.0 - weight) * P0[i, j] + weight * P1[i, j] + spread * (x1[i] - x0[i]) * (x1[j] - x0[j])
    return x, P


@numba.njit(cache=True)
def settled_2x2(P, x0, P0, x1, weight):
    """After an update of a 2-D state: the covariance ``P`` symmetrised as
    :func:`repair_covariance` does when no eigenvalue needs flooring, then, with
    ``weight`` < 1, the mixture with the state before (:func:`moment_matched`), in one
    compiled call (the same operations, so the same bits). Returns (x, P, asymmetric, ok);
    ``ok`` False: P needs the eigenvalue floor, and nothing was done."""
    a, b, c, d = P[0, 0], P[0, 1], P[1, 0], P[1, 1]
    off = 0.5 * (b + c)
    scale = max(abs(a), abs(off), abs(d))
    asym = abs(b - c) > 1e-9 * scale + 1e-15
    if not (a > 0 and a * d - off * off > EIGENVALUE_FLOOR * scale * scale):
        return x1, P, asym, False
    S = np.empty((2, 2))
    S[0, 0], S[0, 1], S[1, 0], S[1, 1] = a, off, off, d
    if weight < 1.0:
        x, S = moment_matched(x0, P0, x1, S, weight)
        return x, S, asym, True
    return x1, S, asym, True


def _position_jacobian(x, pose, dim):
    """H = ∂h/∂x for one state column: the range/bearing Jacobian in the position block."""
    return point_range_bearing_jacobian(x[0, 0], x[1, 0], pose, dim)


def _position_measurement(x, pose):
    r, b = point_range_bearing(x[0, 0], x[1, 0], pose)
    return np.array([[r], [b]])


def _wrapped_residual(a, b):
    """z − ẑ for (2, 1) columns with the bearing wrapped (the EKF's ``residual``)."""
    return np.array([[a[0, 0] - b[0, 0]], [wrap_scalar(a[1, 0] - b[1, 0])]])


class _ColumnStateFilter:
    """What the EKF and KF wrappers share: a filterpy filter ``kf`` with a column state, and
    the motion model's F and Q built once per step length (a scan period is constant)."""

    _dt = None

    def _set_motion(self, dt):
        if dt != self._dt:
            (self.kf.F, self.kf.Q), self._dt = motion_matrices(self.model, dt), dt

    def _prior(self, weight):
        """The state before an update that will be weighted, else None (the arrays
        themselves: filterpy's update assigns new ones, it does not write into them)."""
        return (self.kf.x[:, 0], self.kf.P) if weight < 1.0 else None

    def _after_update(self, prior=None, weight=1.0):
        """Repair the covariance and, for a weighted update, replace the updated state by
        its moment-matched mixture with ``prior`` (:func:`moment_matched`); (NIS of the
        update, whether the covariance was repaired). A 2-D state whose covariance needs
        no eigenvalue floor takes both in one compiled call (:func:`settled_2x2`)."""
        x1, P1 = self.kf.x[:, 0], self.kf.P
        done = False
        if P1.shape == (2, 2):
            x0, P0 = (x1, P1) if prior is None else prior
            x, P, repaired, done = settled_2x2(P1, x0, P0, x1, weight)
            if done:
                if prior is not None:
                    self.kf.x = x.reshape(2, 1)
                self.kf.P = P
        if not done:
            P, repaired = repair_covariance(P1)
            if prior is not None:
                x, P = moment_matched(prior[0], prior[1], x1, P, weight)
                self.kf.x = x.reshape(-1, 1)
            self.kf.P = P
        y = self.kf.y.reshape(2)
        return float(y @ self.kf.SI @ y), bool(repaired)

    @property
    def mean(self):
        return self.kf.x.reshape(-1).copy()

    @property
    def cov(self):
        return self.kf.P.copy()

    def state_view(self):
        """(mean, cov) as views of the filter's own arrays, for a tracker to gather into
        its tables without copying twice (not to be written to)."""
        return self.kf.x[:, 0], self.kf.P


class EKFFilter(_ColumnStateFilter):
    """filterpy ExtendedKalmanFilter with the range/bearing Jacobian and a wrapped bearing
    residual."""

    def __init__(self, model, x0, P0):
        self.model = model
        self.kf = _filterpy().ExtendedKalmanFilter(dim_x=model.dim, dim_z=2)
        self.kf.x = np.asarray(x0, float).reshape(model.dim, 1)
        self.kf.P = np.array(P0, float)

    def predict(self, dt):
        self._set_motion(dt)
        self.kf.predict()

    def update(self, z, pose, R, weight=1.0):
        """Update with one detection; with ``weight`` < 1, the probability that it is this
        track's obstacle, the result is the mixture of updated and not (the PDA update)."""
        prior = self._prior(weight)
        dim = self.model.dim
        self.kf.update(np.asarray(z, float).reshape(2, 1), _position_jacobian, _position_measurement, R=R,
                       args=(pose, dim), hx_args=(pose,), residual=_wrapped_residual)
        return self._after_update(prior, weight)


class UKFFilter:
    """filterpy UnscentedKalmanFilter (Merwe sigma points) with a circular mean for the
    bearing and a wrapped residual; its inner sums compiled (:mod:`papf.tracking.unscented`)."""

    def __init__(self, model, x0, P0, *, alpha=1.0, beta=2.0):
        from papf.tracking.unscented import SigmaPoints, UnscentedFilter

        self.model = model
        n = model.dim
        self.kf = UnscentedFilter(n, self._hx, SigmaPoints(n, alpha, beta, max(3.0 - n, 0.0)))
        self.kf.x = np.asarray(x0, float).reshape(n).copy()
        self.kf.P = np.array(P0, float)

    @staticmethod
    def _hx(x, pose):
        return np.array(point_range_bearing(x[0], x[1], pose))

    def predict(self, dt):
        self.kf.F, self.kf.Q = motion_matrices(self.model, dt)
        self.kf.predict(dt=dt)
        self.kf.P, _ = repair_covariance(self.kf.P)

    def update(self, z, pose, R, weight=1.0):
        """As :meth:`EKFFilter.update`."""
        prior = (np.asarray(self.kf.x).reshape(-1).copy(), self.kf.P.copy()) if weight < 1.0 else None
        self.kf.update(np.asarray(z, float).reshape(2), R=R, pose=pose)
        self.kf.P, repaired = repair_covariance(self.kf.P)
        if prior is not None:
            self.kf.x, self.kf.P = moment_matched(prior[0], prior[1], np.asarray(self.kf.x).reshape(-1), self.kf.P,
                                                  weight)
        y = np.asarray(self.kf.y).reshape(2)
        return float(y @ self.kf.SI @ y), repaired

    @property
    def mean(self):
        return np.asarray(self.kf.x).reshape(-1).copy()

    @property
    def cov(self):
        return self.kf.P.copy()

    def state_view(self):
        """(mean, cov) as views of the filter's own arrays (not to be written to)."""
        return np.asarray(self.kf.x).reshape(-1), self.kf.P


class ConvertedKFFilter(_ColumnStateFilter):
    """filterpy KalmanFilter on the detection converted to Cartesian coordinates, with the
    converted covariance J R Jᵀ (a common baseline; biased at long range and large σ_b)."""

    def __init__(self, model, x0, P0):
        self.model = model
        self.kf = _filterpy().KalmanFilter(dim_x=model.dim, dim_z=2)
        self.kf.x = np.asarray(x0, float).reshape(model.dim, 1)
        self.kf.P = np.array(P0, float)
        self.kf.H = np.zeros((2, model.dim))
        self.kf.H[0, 0] = self.kf.H[1, 1] = 1.0

    def predict(self, dt):
        self._set_motion(dt)
        self.kf.predict()

    def update(self, z, pose, R, weight=1.0):
        """As :meth:`EKFFilter.update`."""
        prior = self._prior(weight)
        z = np.asarray(z, float).reshape(1, 2)
        point = polar_to_cartesian(z, pose)[0]
        self.kf.update(point.reshape(2, 1), R=converted_covariance(z, R, pose)[0])
        return self._after_update(prior, weight)


FILTERS = Registry("filter", {"ekf": EKFFilter, "ukf": UKFFilter, "converted-kf": ConvertedKFFilter})
__all__ = ["EKFFilter", "UKFFilter", "ConvertedKFFilter", "FILTERS", "MIN_RANGE", "repair_covariance"]
