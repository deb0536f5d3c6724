"""The integrands of the general method for eq. (12), behind one switch.

The compiled quadrature (:mod:`papf.planning.quadrature`) calls ``integrand(kind, x, params)``
rather than a function passed in, so that numba can cache it. Each returns three
components (value, and for the gradient the two axes and the mass they are judged
against), scaled by the peak of the density so that they lie in [0, 1] whatever p is.
"""

from __future__ import annotations

import math

import numba

from papf.planning.normal import LOG_SQRT_2PI, log_chord

CHORD, COMPLEMENT, GRADIENT = 0, 1, 2


@numba.njit(cache=True, error_model="numpy")
def log_chord_integrand(t_minus_da, h, h_minus_db, sa, sb, db):
    """ln(φ_a(t) D(h)): minor-axis density at t times the probability across the chord
    of half-length h, from the differences t − d_a and h − |d_b| formed by the caller (the
    density of eq. (1), factored in Σ's eigenframe: φ_a φ_b)."""
    za = t_minus_da / sa
    return -0.5 * za * za - math.log(sa) - LOG_SQRT_2PI + log_chord(h, db, sb, h_minus_db)


@numba.njit(cache=True, error_model="numpy")
def chord_offsets(s, R, da, db):
    """(t − d_a, h, h − |d_b|) at t = R sin s, h = R cos s, without cancellation near the
    circle's edge, from one sine and one cosine: R − h = R sin² s/(1 + cos s), and R ∓ t
    = R cos² s/(1 ± sin s) on the side where 1 ∓ sin s would cancel (R(1 ∓ sin s) on the
    other). Each is within a few ulps of itself, as the half-angle forms
    2R sin²((π/2 ∓ s)/2) and 2R sin²(s/2) were, at half their cost (two trigonometric
    calls a node instead of four: 9 against 22 ns, 2026-12-24)."""
    c = math.cos(s)
    sn = math.sin(s)
    h = R * c
    if da >= 0.0:  # t − d_a = (R − d_a) − (R − t)
        t_minus_da = (R - da) - (R * c * c / (1.0 + sn) if sn >= 0.0 else R * (1.0 - sn))
    else:  # t − d_a = (R + t) − (R + d_a)
        t_minus_da = (R * c * c / (1.0 - sn) if sn <= 0.0 else R * (1.0 + sn)) - (R + da)
    h_minus_db = (R - abs(db)) - R * sn * sn / (1.0 + c)
    return t_minus_da, h, h_minus_db


@numba.njit(cache=True, error_model="numpy")
def integrand(kind, x, params):
    """The integrand ``kind`` at x; params = (R, σ_a, σ_b, d_a, d_b, peak)."""
    R, sa, sb, da, db, peak = params[0], params[1], params[2], params[3], params[4], params[5]
    if kind == CHORD:  # x = s, t = R sin s: f(t) R cos s / f(mode)
        t_minus_da, h, h_minus_db = chord_offsets(x, R, da, db)
        if h <= 0.0:
            return 0.0, 0.0, 0.0
        return math.exp(log_chord_integrand(t_minus_da, h, h_minus_db, sa, sb, db) - peak) * h, 0.0, 0.0
    c, s = math.cos(x), math.sin(x)
    za = (R * c - da) / sa
    zb = (R * s - db) / sb
    F = za * za + zb * zb
    e = math.exp(-0.5 * (F - peak))
    if kind == COMPLEMENT:  # x = θ on the circle
        return e * (R - da * c - db * s) / F, 0.0, 0.0
    return e * c, e * s, e
