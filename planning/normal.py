"""The standard normal distribution in logarithms, compiled: what eq. (12) needs far in the tails.

``log_ndtr(z)`` is ln Φ(z) to full relative accuracy for every finite z (Φ(−40) is below
the smallest double; its logarithm is not), and ``log_chord(h, d, σ)`` is
ln P(|Y| ≤ h) for Y ~ N(d, σ²), the probability across one chord of the danger circle,
without the cancellation of Φ(u) − Φ(l) when the chord is short or far out in a tail.
"""

from __future__ import annotations

import math

import numba
import numpy as np

LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
_SQRT_HALF = math.sqrt(0.5)
# Gauss–Legendre rule for the short-chord case of ``log_chord``.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)


@numba.njit(cache=True, error_model="numpy")
def log_ndtr(z):
    """ln Φ(z): erfc where it is representable, the asymptotic series below z = −20.

    For z ≤ −20 the series Φ(z) = φ(z)/|z| Σ_k (−1)^k (2k−1)!!/z^{2k}, summed to k = 11,
    is accurate to 1e−17 relative.
    """
    if z > 0.0:
        return math.log1p(-0.5 * math.erfc(z * _SQRT_HALF))
    if z > -20.0:
        return math.log(0.5 * math.erfc(-z * _SQRT_HALF))
    inv = 1.0 / (z * z)
    term = 1.0
    total = 1.0
    for k in range(1, 12):
        term *= -(2.0 * k - 1.0) * inv
        total += term
    return -0.5 * z * z - LOG_SQRT_2PI - math.log(-z) + math.log(total)


@numba.njit(cache=True, error_model="numpy")
def log_chord(h, d, sigma, h_minus_d):
    """ln(Φ((h − |d|)/σ) − Φ((−h − |d|)/σ)) for h ≥ 0: the probability that a normal
    variable of mean d and standard deviation σ lies in [−h, h]; −inf at h = 0.
    ``h_minus_d`` is h − |d|, passed in because the caller can often form it without
    the cancellation of the plain difference.

    A short interval (2h/σ · max(1, |d|/σ) < 1/2) is integrated by a 10-point
    Gauss–Legendre rule around its midpoint density; otherwise both ends in the lower
    tail use ln Φ(u) + ln(1 − e^{ln Φ(l) − ln Φ(u)}), and an interval that holds the
    mean uses ln(1 − Φ(−u) − Φ(l)).
    """
    if h <= 0.0:
        return -math.inf
    ad = abs(d)
    w = 2.0 * h / sigma
    m = -ad / sigma  # standardised midpoint of [l, u]
    if w * max(1.0, -m) < 0.5:
        # ∫_{m−w/2}^{m+w/2} φ(z) dz = φ(m) (w/2) ∫_{−1}^{1} e^{−m x w/2 − x² w²/8} dx
        half = 0.5 * w
        total = 0.0
        for i in range(_GL_X.shape[0]):
            x = _GL_X[i] * half
            total += _GL_W[i] * math.exp(-m * x - 0.5 * x * x)
        return math.log(half * total) - 0.5 * m * m - LOG_SQRT_2PI
    u = h_minus_d / sigma
    lo = (-h - ad) / sigma
    if u <= 0.0:
        lu = log_ndtr(u)
        return lu + math.log(-math.expm1(log_ndtr(lo) - lu))
    tails = 0.5 * math.erfc(u * _SQRT_HALF) + 0.5 * math.erfc(-lo * _SQRT_HALF)
    return math.log1p(-tails)
