"""Adaptive Gauss–Kronrod quadrature of one integral over given break points, compiled.

The integrand is one of :mod:`papf.planning.integrands`, chosen by ``kind`` (up to three
components integrated together, e.g. a gradient and the mass it is judged against). The
interval with the largest error is halved until the summed error estimate is below the
tolerance, as QUADPACK's QAG does; the number of sub-intervals is bounded, so the time
and memory of one integral are too.
"""

from __future__ import annotations

from functools import lru_cache

import numba
import numpy as np
from numpy.polynomial import legendre

from papf.planning.integrands import integrand


@lru_cache(maxsize=None)
def kronrod_rule(n: int = 7) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss–Kronrod (n, 2n+1) rule on [-1, 1], computed from its definition.

    The n + 1 Kronrod nodes are the roots of the Stieltjes polynomial E_{n+1}, which is
    orthogonal to every polynomial of degree <= n under the weight P_n(x); the 2n + 1
    weights make the rule exact for P_0 ... P_{2n}.

    Returns
    -------
    nodes : (2n+1,) array, ascending
    kronrod_weights : (2n+1,) array
    gauss_weights : (2n+1,) array, zero at the Kronrod-only nodes
    """
    xg, wg_gauss = legendre.leggauss(n)
    xq, wq = legendre.leggauss(3 * n + 4)  # exact for the degree-(3n+2) products below

    def p(k: int, x: np.ndarray) -> np.ndarray:
        return legendre.legval(x, np.eye(k + 1)[k])

    pn = p(n, xq)
    # E = P_{n+1} + sum_{k<=n} c_k P_k with  integral P_n E P_j = 0  for j = 0..n
    a = np.array([[np.sum(wq * pn * p(k, xq) * p(j, xq)) for k in range(n + 1)] for j in range(n + 1)])
    rhs = -np.array([np.sum(wq * pn * p(n + 1, xq) * p(j, xq)) for j in range(n + 1)])
    coeffs = np.append(np.linalg.solve(a, rhs), 1.0)
    xk = legendre.legroots(coeffs).real
    nodes = np.sort(np.concatenate([xg, xk]))
    vander = np.stack([p(k, nodes) for k in range(2 * n + 1)])
    moments = np.zeros(2 * n + 1)
    moments[0] = 2.0
    wk = np.linalg.solve(vander, moments)
    wg = np.zeros_like(nodes)
    for x, w in zip(xg, wg_gauss):
        wg[np.argmin(np.abs(nodes - x))] = w
    return nodes, wk, wg


_NODES, _WK, _WG = kronrod_rule(7)
# Probabilists' Gauss–Hermite rules of 20 and 32 nodes, one table (nodes 0:20, then
# 20:52): two rules for an integrand that is a Gaussian bump times a smooth factor.
_X20, _W20 = np.polynomial.hermite_e.hermegauss(20)
_X32, _W32 = np.polynomial.hermite_e.hermegauss(32)
HERMITE_X = np.concatenate([_X20, _X32])
HERMITE_W = np.concatenate([_W20, _W32])
# The same for a Gaussian that is the integrand's own weight (the chord rule's interior
# case, :func:`papf.planning.chords.by_hermite`): rules of 10 and 16 nodes (0:10, then
# 10:26), the weights normalised to sum to 1, so that the rule is an expectation.
_X10, _W10 = np.polynomial.hermite_e.hermegauss(10)
_X16, _W16 = np.polynomial.hermite_e.hermegauss(16)
EXPECTATION_X = np.concatenate([_X10, _X16])
EXPECTATION_W = np.concatenate([_W10 / _W10.sum(), _W16 / _W16.sum()])
EXPECTATION_SPLIT = 10
MAX_INTERVALS = 200


@numba.njit(cache=True, error_model="numpy")
def _rule(kind, params, a, b):
    """Kronrod estimates of the three components on [a, b] and the Gauss–Kronrod
    differences."""
    half = 0.5 * (b - a)
    mid = 0.5 * (a + b)
    k0 = k1 = k2 = g0 = g1 = g2 = 0.0
    for i in range(_NODES.shape[0]):
        v0, v1, v2 = integrand(kind, mid + half * _NODES[i], params)
        k0 += _WK[i] * v0
        k1 += _WK[i] * v1
        k2 += _WK[i] * v2
        g0 += _WG[i] * v0
        g1 += _WG[i] * v1
        g2 += _WG[i] * v2
    return (half * k0, half * k1, half * k2, _error(half * k0, half * (k0 - g0)), _error(half * k1, half * (k1 - g1)),
            _error(half * k2, half * (k2 - g2)))


@numba.njit(cache=True, error_model="numpy")
def _error(value, difference):
    """QUADPACK's estimate of the Kronrod value's error from the Gauss–Kronrod difference,
    |I| min(1, (200 |K − G| / |I|)^1.5): the Kronrod rule converges much faster than the
    Gauss rule it is compared with, so |K − G| itself overstates the error by orders of
    magnitude once the integrand is resolved."""
    d = abs(difference)
    v = abs(value)
    if v == 0.0 or d == 0.0:
        return d
    return v * min(1.0, (200.0 * d / v) ** 1.5)


@numba.njit(cache=True, error_model="numpy")
def adaptive(kind, params, breaks, count, rtol, floor):
    """∫ f over [breaks[0], breaks[count − 1]], split at every break point.

    Components 0 and 1 are judged together against |I0| + |I1| + floor·|I2|, component 2
    against |I2|; the sum over sub-intervals of the Gauss–Kronrod differences, so scaled,
    must be below ``rtol``, or the sub-intervals run out (``MAX_INTERVALS``). Returns
    (I0, I1, I2, error), the error being that sum (QUADPACK's estimate, :func:`_error`).
    """
    a = np.empty(MAX_INTERVALS)
    b = np.empty(MAX_INTERVALS)
    val = np.empty((MAX_INTERVALS, 3))
    err = np.empty((MAX_INTERVALS, 3))
    n = 0
    for j in range(count - 1):
        if breaks[j + 1] > breaks[j] and n < MAX_INTERVALS:
            a[n], b[n] = breaks[j], breaks[j + 1]
            r = _rule(kind, params, a[n], b[n])
            val[n, 0], val[n, 1], val[n, 2] = r[0], r[1], r[2]
            err[n, 0], err[n, 1], err[n, 2] = r[3], r[4], r[5]
            n += 1
    while True:
        t0 = t1 = t2 = 0.0
        for i in range(n):
            t0 += val[i, 0]
            t1 += val[i, 1]
            t2 += val[i, 2]
        scale01 = abs(t0) + abs(t1) + floor * abs(t2)
        scale2 = abs(t2)
        worst, total = -1, 0.0
        worst_err = -1.0
        for i in range(n):
            e = 0.0
            if scale01 > 0.0:
                e += max(err[i, 0], err[i, 1]) / scale01
            if scale2 > 0.0:
                e += err[i, 2] / scale2
            total += e
            if e > worst_err:
                worst, worst_err = i, e
        if total <= rtol or worst < 0:
            return t0, t1, t2, total
        if n + 1 > MAX_INTERVALS:
            return t0, t1, t2, total
        lo, hi = a[worst], b[worst]
        mid = 0.5 * (lo + hi)
        if not (lo < mid < hi):  # the interval cannot be halved in floating point
            err[worst, 0] = err[worst, 1] = err[worst, 2] = 0.0
            continue
        r = _rule(kind, params, lo, mid)
        s = _rule(kind, params, mid, hi)
        b[worst] = mid
        val[worst, 0], val[worst, 1], val[worst, 2] = r[0], r[1], r[2]
        err[worst, 0], err[worst, 1], err[worst, 2] = r[3], r[4], r[5]
        a[n], b[n] = mid, hi
        val[n, 0], val[n, 1], val[n, 2] = s[0], s[1], s[2]
        err[n, 0], err[n, 1], err[n, 2] = s[3], s[4], s[5]
        n += 1
