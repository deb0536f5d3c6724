"""Vectorised adaptive Gauss–Kronrod quadrature over many independent integrals at once.

Each case (one obstacle, one vehicle position) has its own interval; the integrand is
evaluated for all open sub-intervals of all cases in one array operation per level, and a
sub-interval is halved only where its Gauss/Kronrod pair disagrees.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.polynomial import legendre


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


def adaptive_gauss_kronrod(fun, lo, hi, *, rtol, atol, floor=None, order=7, exponent=1.0,
                           max_levels=30, give_up=False):
    """Integrate ``fun`` over ``[lo[i], hi[i]]`` for every case ``i``.

    Parameters
    ----------
    fun : callable(case, x) -> (k, m, q) array
        ``case`` is an (m,) integer array of case indices, ``x`` an (m, q) array of
        abscissae (or (1, q) when every case shares its interval); it returns k
        integrand components at those points.
    lo, hi : (n,) arrays
        The interval of each case (``lo == hi`` gives an integral of zero).
    rtol : float
        A sub-interval is accepted when, for every component, its Gauss/Kronrod
        difference is at most ``rtol`` times the case's current estimate of that
        component, times the fraction of the case's interval it covers, plus ``atol``
        (a (k, n) array or scalar, scaled the same way).
    floor : (k, n) array, optional
        Adds ``floor[j] * |estimate of component 0|`` to component j's scale, so that a
        component that is zero by symmetry is judged against the size of the first.
    order : int
        Gauss order n of the (n, 2n+1) pair.
    exponent : float
        The error of the Kronrod value is taken as scale·(|K − G|/scale)^exponent: the
        Kronrod rule converges faster than the Gauss rule it is compared with (QUADPACK
        uses 1.5).
    max_levels : int
        Number of halvings allowed.
    give_up : bool
        If true, sub-intervals still unconverged after ``max_levels`` are reported in the
        returned mask instead of accepted.

    Returns
    -------
    values : (k, n) array of Kronrod estimates
    converged : (n,) bool array (all true unless ``give_up``)
    """
    nodes, wk, wg = kronrod_rule(order)
    n = lo.shape[0]
    width = hi - lo
    safe_width = np.where(width > 0, width, 1.0)
    case = np.arange(n)
    a, b = lo, hi
    done = None
    converged = np.ones(n, dtype=bool)
    uniform = n > 0 and lo.min() == lo.max() and hi.min() == hi.max()
    for level in range(max_levels):
        half = 0.5 * (b - a)
        mid = 0.5 * (b + a)
        if level == 0 and uniform:
            x = (mid[:1, None] + half[:1, None] * nodes)  # one row serves every case
        else:
            x = mid[:, None] + half[:, None] * nodes
        f = fun(case, x)
        k = f.shape[0]
        kr = half * (f @ wk)
        err = np.abs(kr - half * (f @ wg))
        if done is None:
            done = np.zeros((k, n))
            atol = np.broadcast_to(np.asarray(atol, dtype=float), (k, n))
        level_sum = np.stack([np.bincount(case, kr[j], minlength=n) for j in range(k)])
        estimate = done + level_sum
        scale = np.abs(estimate)
        if floor is not None:
            scale = scale + floor * scale[0]
        frac = (b - a) / safe_width[case]
        bound = (rtol * scale[:, case] + atol[:, case]) * frac
        if exponent != 1.0:
            s = scale[:, case]
            err = s * (err / np.where(s > 0, s, 1.0)) ** exponent
        ok = np.all(err <= bound, axis=0)
        last = level == max_levels - 1
        if last and not give_up:
            ok[:] = True
        if ok.all():
            return estimate, converged
        if last:
            converged[case[~ok]] = False
            ok[:] = True
        for j in range(k):
            done[j] += np.bincount(case[ok], kr[j, ok], minlength=n)
        if last:
            return done, converged
        bad = ~ok
        case, a, m, b = case[bad], a[bad], mid[bad], b[bad]
        case = np.concatenate([case, case])
        a, b = np.concatenate([a, m]), np.concatenate([m, b])
    return done, converged
