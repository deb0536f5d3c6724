"""The eigenframe of one 2×2 covariance, to full relative accuracy at any condition number.

Three things lose digits in the obvious formulas and each is avoided here:

* scale: Σ, μ and R are divided by a power of two near σ_major (exact), so that no
  product over- or underflows, whatever the units;
* the determinant: sxx·syy − sxy² cancels when the correlation is near ±1; it is formed
  from error-free products (Dekker), so λ_min = det/λ_max keeps its digits up to
  condition numbers of 10¹⁶;
* λ_max − λ_min is 2·hypot((sxx − syy)/2, sxy), never a difference of eigenvalues.
"""

from __future__ import annotations

import math

import numba

_SPLIT = 134217729.0  # 2^27 + 1, Veltkamp's splitting constant for doubles


@numba.njit(cache=True, error_model="numpy")
def _split(a):
    c = _SPLIT * a
    high = c - (c - a)
    return high, a - high


@numba.njit(cache=True, error_model="numpy")
def two_product(a, b):
    """(p, e) with p = fl(a·b) and a·b = p + e exactly (Dekker)."""
    p = a * b
    ah, al = _split(a)
    bh, bl = _split(b)
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


@numba.njit(cache=True, error_model="numpy")
def determinant(sxx, sxy, syy):
    """sxx·syy − sxy², accurate to a few ulps even when it cancels (entries of order 1)."""
    p, e = two_product(sxx, syy)
    q, f = two_product(sxy, sxy)
    return (p - q) + (e - f)


@numba.njit(cache=True, error_model="numpy")
def power_of_two_scale(sxx, syy):
    """An exponent k with 2^{2k} near max(sxx, syy): dividing lengths by 2^k is exact."""
    _, exponent = math.frexp(max(sxx, syy))
    return exponent // 2


@numba.njit(cache=True, error_model="numpy")
def frame(mx, my, sxx, sxy, syy):
    """(σ_a, σ_b, ua_x, ua_y, d_a, d_b, 1 − ρ, det) for entries already scaled to order 1.

    σ_a ≤ σ_b are the minor and major standard deviations, (ua_x, ua_y) the unit minor
    axis (the major axis is (ua_y, −ua_x)), d_a and d_b the offsets of μ along them, and
    1 − ρ = 1 − λ_min/λ_max, formed without cancellation."""
    half_diff = 0.5 * (sxx - syy)
    spread = math.hypot(half_diff, sxy)  # (λ_max − λ_min)/2
    lam_max = 0.5 * (sxx + syy) + spread
    det = determinant(sxx, sxy, syy)
    lam_min = det / lam_max
    angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)  # direction of the major axis
    ubx, uby = math.cos(angle), math.sin(angle)
    uax, uay = -uby, ubx
    d_a = mx * uax + my * uay
    d_b = mx * ubx + my * uby
    gap = 2.0 * spread / lam_max  # 1 − ρ, ρ = λ_min/λ_max
    return math.sqrt(lam_min), math.sqrt(lam_max), uax, uay, d_a, d_b, gap, det
