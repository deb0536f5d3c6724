"""Probability that an uncertain obstacle lies in the vehicle's danger zone, eq. (12), and its gradient.

The integral is the "2-D probability of collision" of conjunction analysis. Two exact
one-dimensional forms of it are used, each where it is cheap and certain:
:mod:`papf.planning.rays` (rays from the obstacle mean, a self-certifying trapezoid rule with an
exp per node; compiled) for moderate condition numbers, and the general method
(:mod:`papf.planning.general`: chords along the minor axis, :mod:`papf.planning.chords`, and q
and ∇p around the circle, :mod:`papf.planning.contour`; rules that certify themselves, adaptive
Gauss–Kronrod where they do not; compiled) for every case the first does not certify. See
``docs/collision-probability.md``.
"""

from __future__ import annotations

import numba
import numpy as np

from papf.planning import general, rays
from papf.planning.validation import _batch_defect, check_batch, check_covariance, check_radius, check_vectors


def _prepare(mu_rel, cov, radius):
    """Validate, broadcast and flatten to (n, 2), (n, 2, 2), (n,) contiguous arrays."""
    if _flat_batch(mu_rel, cov, radius):
        # a flat batch, (n, 2), (n, 2, 2) and a scalar (the planner's call) or (n,);
        # checked in one compiled pass
        n = mu_rel.shape[0]
        mu, cov = np.ascontiguousarray(mu_rel), np.ascontiguousarray(cov)
        radii = np.full(n, float(radius)) if np.isscalar(radius) else np.ascontiguousarray(radius)
        check_batch(mu, cov, radii)
        return (n,), mu, cov, radii
    mu = check_vectors(mu_rel, "mu_rel")
    cov = check_covariance(cov, "cov")
    radius = check_radius(radius, "radius")
    try:
        shape = np.broadcast_shapes(mu.shape[:-1], cov.shape[:-2], radius.shape)
    except ValueError:
        raise ValueError(
            f"mu_rel {mu.shape}, cov {cov.shape} and radius {radius.shape} do not broadcast "
            "to a common batch shape (mu_rel is (..., 2), cov (..., 2, 2))"
        ) from None
    mu = np.ascontiguousarray(np.broadcast_to(mu, shape + (2,)).reshape(-1, 2))
    cov = np.ascontiguousarray(np.broadcast_to(cov, shape + (2, 2)).reshape(-1, 2, 2))
    radius = np.ascontiguousarray(np.broadcast_to(radius, shape).reshape(-1))
    return shape, mu, cov, radius


def _raise_outside(code, i, mu, cov, radius):
    """ValueError for case ``i``, which the general method could not certify (status ``code``)."""
    if code == general.OUTSIDE_DOMAIN:
        sa = float(np.sqrt(np.linalg.eigvalsh(cov[i])[0]))
        span = (float(np.hypot(*mu[i])) + float(radius[i])) / sa
        raise ValueError(
            f"eq. (12) is certified for (|mu_rel| + radius)/sigma_minor <= {general.MAX_SPAN:g}; "
            f"case {i} has {span:.3g} (|mu_rel| = {np.hypot(*mu[i]):.6g}, radius = {radius[i]:.6g}, "
            f"sigma_minor = {sa:.3g}) and is not in the far field, where p is exactly 0 or 1"
        )
    raise ValueError(f"eq. (12) did not converge for case {i} (mu_rel = {mu[i].tolist()}, "
                     f"cov = {cov[i].tolist()}, radius = {radius[i]!r})")


@numba.njit(cache=True)
def _probability_kernel(mu, cov, radius, complement, out):
    """p (or q) of a flat validated batch into ``out`` in one compiled pass: the ray rule,
    and the general method for the cases it does not certify. Returns (status, index) of
    the first case the general method could not certify, or (0, −1)."""
    n = radius.shape[0]
    certified = np.empty(n, dtype=np.bool_)
    rays.probability(mu, cov, radius, complement, out, certified)
    for i in range(n):
        if not certified[i]:
            p, q, status = general.probability_case(mu[i, 0], mu[i, 1], cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 1],
                                                    radius[i])
            if status != general.OK:
                return status, i
            out[i] = q if complement else p
    return 0, -1


@numba.njit(cache=True)
def _gradient_kernel(mu, cov, radius, out):
    """∇_p p of a flat validated batch into ``out`` (n, 2) in one compiled pass, as
    :func:`_probability_kernel`."""
    n = radius.shape[0]
    certified = np.empty(n, dtype=np.bool_)
    rays.gradient(mu, cov, radius, out, certified)
    for i in range(n):
        if not certified[i]:
            gx, gy, status = general.gradient_case(mu[i, 0], mu[i, 1], cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 1],
                                                   radius[i])
            if status != general.OK:
                return status, i
            out[i, 0], out[i, 1] = gx, gy
    return 0, -1


@numba.njit(cache=True)
def _checked_probability_kernel(mu, cov, radius, complement, out):
    """The defect of a flat batch (:func:`papf.planning.validation._batch_defect`), then
    :func:`_probability_kernel`, in one compiled call: (argument, code, index) as
    :func:`_risk_kernel` reports them, or (−1, 0, −1)."""
    argument, code, index = _batch_defect(mu, cov, radius)
    if argument >= 0:
        return argument, code, index
    code, index = _probability_kernel(mu, cov, radius, complement, out)
    if code:
        return 3, code, index
    return -1, 0, -1


@numba.njit(cache=True)
def _one_radius_probability_kernel(mu, cov, r, complement, out):
    """:func:`_checked_probability_kernel` with one radius ``r`` for every case."""
    radius = np.empty(mu.shape[0])
    radius[:] = r
    return _checked_probability_kernel(mu, cov, radius, complement, out)


def _probability(mu, cov, radius, complement):
    """p (or q) for flat validated inputs (n, 2), (n, 2, 2), (n,)."""
    value = np.empty(radius.shape[0])
    code, index = _probability_kernel(mu, cov, radius, complement, value)
    if code:
        _raise_outside(code, index, mu, cov, radius)
    return value


def _gradient(mu, cov, radius):
    grad = np.empty((radius.shape[0], 2))
    code, index = _gradient_kernel(mu, cov, radius, grad)
    if code:
        _raise_outside(code, index, mu, cov, radius)
    return grad


def direct_complement(mu_rel, cov, radius, p):
    """q_i = 1 − p_i of (n, 2), (n, 2, 2) cases with probabilities ``p``, computed directly
    where p > 1/2 (below that 1 − p loses no digits)."""
    q = 1.0 - p
    if p.max(initial=0.0) > 0.5:
        high = p > 0.5
        q[high] = collision_probability(np.asarray(mu_rel)[high], np.asarray(cov)[high], radius, complement=True)
    return q


@numba.njit(cache=True)
def _risk_kernel(mu, cov, r, p, q):
    """p and q = 1 − p of a flat batch in one compiled pass: the defect of the inputs
    (:func:`papf.planning.validation._batch_defect`), the ray rule, the general method
    for the cases it does not certify, and q computed directly where p > 1/2 (as
    :func:`collision_probability` with and without ``complement``). Returns (argument,
    code, index) of the first defect, or (3, status, index) of the first case the general
    method could not certify, or (−1, 0, −1). ``r`` is the one radius of every case."""
    argument, code, index = _one_radius_probability_kernel(mu, cov, r, False, p)
    if argument >= 0:
        return argument, code, index
    n = mu.shape[0]
    for i in range(n):
        q[i] = 1.0 - p[i]
    high = 0
    for i in range(n):
        if p[i] > 0.5:
            high += 1
    if high:  # q where p > 1/2, as a batch of those cases alone (the complement's own call)
        rows = np.empty(high, dtype=np.int64)
        j = 0
        for i in range(n):
            if p[i] > 0.5:
                rows[j] = i
                j += 1
        sub_q = np.empty(high)
        radius = np.empty(high)
        radius[:] = r
        code, index = _probability_kernel(mu[rows], cov[rows], radius, True, sub_q)
        if code:
            return 3, code, rows[index]
        for j in range(high):
            q[rows[j]] = sub_q[j]
    return -1, 0, -1


@numba.njit(cache=True)
def _risk_gradient_kernel(mu, cov, r, p, q, grad):
    """:func:`_risk_kernel` and ∇_p p (the ray rule's boundary integral, the general
    method where it does not certify itself) in one compiled pass."""
    argument, code, index = _risk_kernel(mu, cov, r, p, q)
    if argument >= 0:
        return argument, code, index
    radius = np.empty(mu.shape[0])
    radius[:] = r
    code, index = _gradient_kernel(mu, cov, radius, grad)
    if code:
        return 3, code, index
    return -1, 0, -1


# Float arrays in native byte order have this dtype object itself (NumPy caches the builtin
# dtypes): comparing by identity is a fifth of the time of ``dtype == float``. An equal dtype
# that is another object only sends the call down the general path, to the same values.
_F64 = np.dtype(np.float64)


def _planner_batch(mu_rel, cov, radius) -> bool:
    """Whether the arguments are the planner's call: (n, 2) and (n, 2, 2) float arrays and one radius."""
    return (isinstance(mu_rel, np.ndarray) and isinstance(cov, np.ndarray) and mu_rel.dtype is _F64
            and cov.dtype is _F64 and mu_rel.ndim == 2 and mu_rel.shape[1] == 2
            and cov.shape == (mu_rel.shape[0], 2, 2) and np.isscalar(radius))


def _flat_batch(mu_rel, cov, radius) -> bool:
    """Whether the arguments are a flat batch: the planner's call, or one with an (n,) float
    array of radii."""
    if isinstance(radius, np.ndarray):
        return (radius.dtype is _F64 and radius.ndim == 1 and isinstance(mu_rel, np.ndarray)
                and mu_rel.ndim >= 1 and radius.shape[0] == mu_rel.shape[0] and _planner_batch(mu_rel, cov, 1.0))
    return _planner_batch(mu_rel, cov, radius)


def _raise_defect(argument, code, index, mu, cov, radius):
    """The ValueError of a defect or an uncertified case the planner kernels reported
    (``radius`` one number, or one per case)."""
    radii = np.full(mu.shape[0], float(radius)) if np.isscalar(radius) else np.asarray(radius, float)
    if argument == 3:
        _raise_outside(code, index, mu, cov, radii)
    check_batch(mu, cov, radii)  # names the defect
    raise AssertionError("unreachable: the kernel found a defect that check_batch does not")


def risk_and_gradient(mu_rel: np.ndarray, cov: np.ndarray, radius: float):
    """(p, q, ∇_p p) for the planner's call, as :func:`risk_and_complement` and
    ``collision_probability_gradient``, in one compiled pass."""
    if not _planner_batch(mu_rel, cov, radius):
        p, q = risk_and_complement(mu_rel, cov, radius)
        return p, q, collision_probability_gradient(mu_rel, cov, radius)
    n = mu_rel.shape[0]
    mu, cov = np.ascontiguousarray(mu_rel), np.ascontiguousarray(cov)
    p, q, grad = np.empty(n), np.empty(n), np.empty((n, 2))
    argument, code, index = _risk_gradient_kernel(mu, cov, float(radius), p, q, grad)
    if argument >= 0:
        _raise_defect(argument, code, index, mu, cov, radius)
    return p, q, grad


def risk_and_complement(mu_rel: np.ndarray, cov: np.ndarray, radius: float):
    """(p, q) of eq. (12) for the planner's call, (n, 2) relative means, (n, 2, 2)
    covariances and one radius, in one compiled pass; the same values as
    ``collision_probability`` and, where p > 1/2, ``collision_probability(...,
    complement=True)`` (q = 1 − p elsewhere), and the same ValueErrors."""
    if not _planner_batch(mu_rel, cov, radius):
        p = collision_probability(mu_rel, cov, radius)
        return p, direct_complement(mu_rel, cov, radius, p)
    n = mu_rel.shape[0]
    mu, cov = np.ascontiguousarray(mu_rel), np.ascontiguousarray(cov)
    p, q = np.empty(n), np.empty(n)
    argument, code, index = _risk_kernel(mu, cov, float(radius), p, q)
    if argument >= 0:
        _raise_defect(argument, code, index, mu, cov, radius)
    return p, q


def collision_probability(mu_rel, cov, radius, *, complement: bool = False):
    """Probability that an obstacle lies within ``radius`` of the vehicle, eq. (12): the
    density of the relative position δ = o − p (eq. (8)) integrated over the danger disk
    (eq. (10)), written in the polar coordinates of eq. (11); eq. (2) with S the danger disk.

    Parameters
    ----------
    mu_rel : (..., 2) array [m]
        Mean of the obstacle position relative to the vehicle, μ_δ = μ_o − p, δ ~ N(μ_δ, Σ_o) (eq. (9)).
    cov : (..., 2, 2) array [m²]
        Covariance Σ_o of the obstacle position; symmetric positive definite.
    radius : float or (...) array [m]
        Radius R_s of the danger zone C (eq. (6)); positive.
    complement : bool
        Return q = 1 − p, computed directly (to full relative accuracy when p → 1)
        rather than as 1 − p in floating point. Needed for ln(1 − p) in eq. (13).

    Returns
    -------
    (...) array
        p (or q) for each case of the broadcast batch.

    Raises
    ------
    ValueError
        When an argument holds NaN/inf, a covariance is not symmetric positive definite,
        a radius is not positive, or the shapes do not broadcast.

    References
    ----------
    Tam & Anh, eq. (8)–(12). Relative error <= 1e-9 for p and q from 1e-15 up, and within
    1e-23 absolute below, in any units, wherever (|mu_rel| + radius)/σ_minor <= 1e5 (the
    README's certified domain; tests/test_collision_accuracy.py, tests/test_collision_extremes.py).
    """
    if _flat_batch(mu_rel, cov, radius):  # (n, 2), (n, 2, 2), one radius or (n,): one compiled call
        mu, cov = np.ascontiguousarray(mu_rel), np.ascontiguousarray(cov)
        out = np.empty(mu.shape[0])
        if np.isscalar(radius):
            argument, code, index = _one_radius_probability_kernel(mu, cov, float(radius), complement, out)
        else:
            radius = np.ascontiguousarray(radius)
            argument, code, index = _checked_probability_kernel(mu, cov, radius, complement, out)
        if argument >= 0:
            _raise_defect(argument, code, index, mu, cov, radius)
        return out
    shape, mu, cov, radius = _prepare(mu_rel, cov, radius)
    return _probability(mu, cov, radius, complement).reshape(shape)


def collision_probability_gradient(mu_rel, cov, radius, *, with_probability: bool = False):
    """Exact gradient of p (eq. (12)) with respect to the vehicle position.

    ∇_p p = −∂p/∂μ_δ is the density integrated over the circle |δ| = R_s times the
    outward normal (Leibniz rule), equivalently p Σ⁻¹(μ_δ − m) with m = E[δ | |δ| <= R_s].
    It is computed as that boundary integral by the trapezoid rule where the rule certifies
    itself, and otherwise as the derivative of the minor-axis chord integral with respect
    to the offsets, on adaptive nodes (no subtraction, so no cancellation as p → 1).
    At zero offset it is 0 by symmetry.

    Parameters
    ----------
    mu_rel, cov, radius
        As for :func:`collision_probability`.
    with_probability : bool
        Also return p.

    Returns
    -------
    (..., 2) array [1/m], or (p, gradient) with ``with_probability``.

    References
    ----------
    Tam & Anh, eq. (12) and eq. (14); the paper's eq. (15) differentiates the density at one
    point instead (see docs/paper-notes.md).
    """
    shape, mu, cov, radius = _prepare(mu_rel, cov, radius)
    grad = _gradient(mu, cov, radius).reshape(shape + (2,))
    if with_probability:
        return _probability(mu, cov, radius, False).reshape(shape), grad
    return grad
