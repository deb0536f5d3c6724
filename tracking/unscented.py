"""The unscented filter's inner sums, compiled, for filterpy's UnscentedKalmanFilter.

filterpy's UKF runs its predict and update in Python: per step it makes the sigma points
twice, passes each through f and h one call at a time, and sums the unscented transforms
and the cross covariance over the sigma points in Python loops, several NumPy calls per
point. Those loops, not the algebra, were most of a tracked episode with the UKF
(benchmarks/tracker_steps.py :func:`profile_split`). Here the same sums are compiled, and
handed to filterpy through what it offers for the purpose: a sigma-point object
(``points``), the ``UT`` argument of ``predict`` and ``update``, the ``inv`` attribute, and
the two methods a subclass may replace (``compute_process_sigmas``, ``cross_variance``).
filterpy's ``predict`` and ``update`` themselves run unchanged: the gain, the state and
covariance update and every attribute it records are its own.

The sums are taken in sigma-point order, where NumPy's BLAS takes its own order: the
results agree with filterpy's to round-off (tests/test_tracking.py), not to the bit.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter, unscented_transform

from papf.tracking.gating import _wrap
from papf.tracking.measurements import circular_mean, measurement_residual


@numba.njit(cache=True, error_model="numpy")
def merwe_sigmas(x, P, scale):
    """Merwe's 2n + 1 sigma points of N(x, P): x, x + Uₖ, x − Uₖ with Uᵀ U = scale·P (U upper
    triangular, by rows as filterpy takes them, in LAPACK's unblocked order: the
    off-diagonal entries multiplied by the reciprocal of the pivot). Returns (sigmas, ok);
    ``ok`` False: scale·P is not positive definite, nothing else is meaningful."""
    n = x.shape[0]
    U = np.zeros((n, n))
    sigmas = np.empty((2 * n + 1, n))
    for j in range(n):
        rest = scale * P[j, j]
        for k in range(j):
            rest -= U[k, j] * U[k, j]
        if not (rest > 0.0 and math.isfinite(rest)):
            return sigmas, False
        U[j, j] = math.sqrt(rest)
        inverse = 1.0 / U[j, j]
        for i in range(j + 1, n):
            value = scale * P[j, i]
            for k in range(j):
                value -= U[k, j] * U[k, i]
            U[j, i] = value * inverse
    for i in range(n):
        sigmas[0, i] = x[i]
    for k in range(n):
        for i in range(n):
            sigmas[k + 1, i] = x[i] + U[k, i]
            sigmas[n + k + 1, i] = x[i] - U[k, i]
    return sigmas, True


@numba.njit(cache=True, error_model="numpy")
def state_transform(sigmas, Wm, Wc, noise):
    """The unscented transform of state sigma points (plain mean and difference):
    x = Σ Wmₖ χₖ, P = Σ Wcₖ (χₖ − x)(χₖ − x)ᵀ + noise."""
    m, n = sigmas.shape
    x = np.zeros(n)
    for k in range(m):
        for i in range(n):
            x[i] += Wm[k] * sigmas[k, i]
    P = np.zeros((n, n))
    for k in range(m):
        for i in range(n):
            di = sigmas[k, i] - x[i]
            for j in range(n):
                P[i, j] += Wc[k] * (di * (sigmas[k, j] - x[j]))
    for i in range(n):
        for j in range(n):
            P[i, j] += noise[i, j]
    return x, P


@numba.njit(cache=True, error_model="numpy")
def measurement_transform(sigmas, Wm, Wc, R):
    """The unscented transform of (r, b) sigma points with the bearing averaged on the
    circle and its differences wrapped (:func:`circular_mean`, :func:`measurement_residual`):
    ẑ = (Σ Wmₖ rₖ, atan2(Σ Wmₖ sin bₖ, Σ Wmₖ cos bₖ)), S = Σ Wcₖ yₖ yₖᵀ + R."""
    m = sigmas.shape[0]
    r = s = c = 0.0
    for k in range(m):
        r += Wm[k] * sigmas[k, 0]
        s += Wm[k] * math.sin(sigmas[k, 1])
        c += Wm[k] * math.cos(sigmas[k, 1])
    z = np.empty(2)
    z[0], z[1] = r, math.atan2(s, c)
    S = np.zeros((2, 2))
    for k in range(m):
        y0, y1 = sigmas[k, 0] - z[0], _wrap(sigmas[k, 1] - z[1])
        S[0, 0] += Wc[k] * (y0 * y0)
        S[0, 1] += Wc[k] * (y0 * y1)
        S[1, 0] += Wc[k] * (y1 * y0)
        S[1, 1] += Wc[k] * (y1 * y1)
    for i in range(2):
        for j in range(2):
            S[i, j] += R[i, j]
    return z, S


@numba.njit(cache=True, error_model="numpy")
def cross_covariance(sigmas_f, x, sigmas_h, z, Wc):
    """Pxz = Σ Wcₖ (χₖ − x)(ζₖ − ẑ)ᵀ, the bearing's differences wrapped."""
    m, n = sigmas_f.shape
    Pxz = np.zeros((n, 2))
    for k in range(m):
        y0, y1 = sigmas_h[k, 0] - z[0], _wrap(sigmas_h[k, 1] - z[1])
        for i in range(n):
            di = sigmas_f[k, i] - x[i]
            Pxz[i, 0] += Wc[k] * (di * y0)
            Pxz[i, 1] += Wc[k] * (di * y1)
    return Pxz


@numba.njit(cache=True, error_model="numpy")
def propagated(sigmas, F):
    """F χₖ for every sigma point (a linear motion model's f)."""
    m, n = sigmas.shape
    out = np.zeros((m, n))
    for k in range(m):
        for i in range(n):
            for j in range(n):
                out[k, i] += F[i, j] * sigmas[k, j]
    return out


@numba.njit(cache=True, error_model="numpy")
def _inverse_2x2(S):
    a, b, c, d = S[0, 0], S[0, 1], S[1, 0], S[1, 1]
    det = a * d - b * c
    out = np.empty((2, 2))
    if not (det != 0.0 and math.isfinite(det)):
        out[0, 0] = math.nan
        return out, False
    out[0, 0], out[0, 1], out[1, 0], out[1, 1] = d / det, -b / det, -c / det, a / det
    return out, True


def inverse(S):
    """S⁻¹ (the filter's ``inv``): a (2, 2) innovation covariance in closed form, anything
    else, or a singular S (whose error NumPy names), by ``numpy.linalg.inv``."""
    if type(S) is np.ndarray and S.shape == (2, 2) and S.dtype == np.float64:
        out, ok = _inverse_2x2(S)
        if ok:
            return out
    return np.linalg.inv(S)


def transform(sigmas, Wm, Wc, noise_cov=None, mean_fn=None, residual_fn=None):
    """filterpy's ``unscented_transform``, with its mean and residual for the state (none
    given, or ``np.subtract``) or ours for a detection (:func:`circular_mean`,
    :func:`measurement_residual`) computed by a compiled sum; any other pair by filterpy's."""
    sigmas = np.asarray(sigmas, float)
    noise = np.zeros((sigmas.shape[1],) * 2) if noise_cov is None else np.asarray(noise_cov, float)
    if mean_fn is None and residual_fn in (None, np.subtract):
        return state_transform(sigmas, Wm, Wc, noise)
    if mean_fn is circular_mean and residual_fn is measurement_residual and sigmas.shape[1] == 2:
        return measurement_transform(sigmas, Wm, Wc, noise)
    return unscented_transform(sigmas, Wm, Wc, noise_cov, mean_fn, residual_fn)


class SigmaPoints(MerweScaledSigmaPoints):
    """filterpy's Merwe scaled sigma points, made by :func:`merwe_sigmas` (a covariance
    that is not positive definite goes to filterpy's own, whose square root names the
    error)."""

    def __init__(self, n, alpha, beta, kappa):
        super().__init__(n, alpha=alpha, beta=beta, kappa=kappa)
        self._scale = alpha**2 * (n + kappa)  # λ + n

    def sigma_points(self, x, P):
        x, P = np.asarray(x, float).reshape(-1), np.asarray(P, float)
        if x.shape == (self.n,) and P.shape == (self.n, self.n):
            sigmas, ok = merwe_sigmas(x, P, self._scale)
            if ok:
                return sigmas
        return super().sigma_points(x, P)


class UnscentedFilter(UnscentedKalmanFilter):
    """filterpy's UnscentedKalmanFilter for a linear motion model (``F``, set before each
    predict) and range/bearing detections: the sigma points propagated in one compiled
    call, the cross covariance by :func:`cross_covariance`, and :func:`transform` and
    :func:`inverse` as its unscented transform and inverse."""

    F = None

    def __init__(self, dim_x, hx, points):
        super().__init__(dim_x=dim_x, dim_z=2, dt=1.0, hx=hx, fx=self._linear_fx, points=points,
                         z_mean_fn=circular_mean, residual_z=measurement_residual)
        self.inv = inverse

    def _linear_fx(self, x, dt):
        return self.F @ x

    def compute_process_sigmas(self, dt, fx=None, **fx_args):
        if fx is not None or fx_args:
            return super().compute_process_sigmas(dt, fx, **fx_args)
        self.sigmas_f = propagated(self.points_fn.sigma_points(self.x, self.P), self.F)

    def cross_variance(self, x, z, sigmas_f, sigmas_h):
        if self.residual_x is np.subtract and self.residual_z is measurement_residual:
            return cross_covariance(np.asarray(sigmas_f, float), np.asarray(x, float), np.asarray(sigmas_h, float),
                                    np.asarray(z, float), self.Wc)
        return super().cross_variance(x, z, sigmas_f, sigmas_h)

    def predict(self, dt=None, UT=None, fx=None, **fx_args):
        super().predict(dt, transform if UT is None else UT, fx, **fx_args)

    def update(self, z, R=None, UT=None, hx=None, **hx_args):
        super().update(z, R, transform if UT is None else UT, hx, **hx_args)
