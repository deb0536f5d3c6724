"""General method for eq. (12): chords along the minor axis, by adaptive quadrature.

In the eigenframe of Σ (minor axis a, major axis b) the probability is a one-dimensional
integral along the minor axis with the chord probability in closed form,

    p = ∫_{-R}^{R} φ_a(t) D(h(t)) dt,   h(t) = √(R² − t²),
    D(h) = Φ((h − |d_b|)/σ_b) − Φ((−h − |d_b|)/σ_b),

computed after t = R sin s (which removes the square-root end points) by vectorised
adaptive Gauss–Kronrod quadrature over a window that holds the integrand's mass. It is
accurate everywhere (R ≫ σ_minor, tiny p, p → 1 through the complement, condition
numbers to 1e4) but costs error functions at every node, so :mod:`planning.collision`
uses it only where the ray rules of :mod:`planning.rays` do not certify themselves.
See ``shared/paper/COLLISION-PROBABILITY.md`` for why each choice is needed.
"""

from __future__ import annotations

import numpy as np
from scipy.special import ndtr

from planning.quadrature import adaptive_gauss_kronrod

_RTOL = 1e-10
_ATOL = 1e-24  # below p = 1e-12 relative accuracy is not promised; absolute is still tiny
# Half-width of the integration window, in minor-axis standard deviations: the mass left
# outside is below Φ(-9.5) ≈ 1e-21.
_WINDOW_SIGMAS = 9.5
_INV_SQRT_2PI = 1.0 / np.sqrt(2.0 * np.pi)


def _eigenframe(mu, cov):
    """Minor/major standard deviations, unit axes and offsets of μ along them.

    λ_min is taken as det/λ_max, which keeps its digits at high condition numbers.
    """
    sxx, sxy, syy = cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1]
    half_diff = 0.5 * (sxx - syy)
    lam_max = 0.5 * (sxx + syy) + np.hypot(half_diff, sxy)
    lam_min = (sxx * syy - sxy * sxy) / lam_max
    angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)  # direction of the major axis
    ub = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    ua = np.stack([-ub[:, 1], ub[:, 0]], axis=-1)
    d_a = np.einsum("ij,ij->i", mu, ua)
    d_b = np.einsum("ij,ij->i", mu, ub)
    return np.sqrt(lam_min), np.sqrt(lam_max), ua, ub, d_a, d_b


class _Chord:
    """Per-case parameters of the minor-axis integral, indexed by case in the integrand."""

    def __init__(self, mu, cov, radius):
        self.sa, self.sb, self.ua, self.ub, self.da, self.db = _eigenframe(mu, cov)
        self.adb = np.abs(self.db)
        self.radius = radius

    def window(self, *, complement: bool):
        """The s-interval (t = R sin s) that holds the integrand's mass.

        For p the integrand φ_a·D is log-concave with its maximiser between
        clip(d_a, −R, R) and 0, and falls at least as fast as φ_a beyond that bracket.
        For q = 1 − p the factor 1 − D is at most 1, so the window of φ_a alone bounds what
        is left out.
        """
        R, k = self.radius, _WINDOW_SIGMAS * self.sa
        if complement:
            t_lo, t_hi = self.da - k, self.da + k
        else:
            t1 = np.clip(self.da, -R, R)
            t_lo, t_hi = np.minimum(t1, 0.0) - k, np.maximum(t1, 0.0) + k
        t_lo = np.clip(t_lo, -R, R)
        t_hi = np.clip(t_hi, t_lo, R)
        return np.arcsin(t_lo / R), np.arcsin(t_hi / R)

    def integrand(self, case, s, *, complement=False, gradient=False):
        """Integrand in s of p (or q), and with ``gradient`` of ∂p/∂d_a and ∂p/∂d_b."""
        R = self.radius[case][:, None]
        sa, sb = self.sa[case][:, None], self.sb[case][:, None]
        da, adb = self.da[case][:, None], self.adb[case][:, None]
        t = R * np.sin(s)
        h = R * np.cos(s)  # also dt/ds
        za = (t - da) / sa
        phi_a = np.exp(-0.5 * za * za) * (_INV_SQRT_2PI / sa)
        upper, lower = (h - adb) / sb, (-h - adb) / sb
        if complement:
            chord = ndtr(-upper) + ndtr(lower)
        else:
            chord = ndtr(upper) - ndtr(lower)
        value = phi_a * chord * h
        if not gradient:
            return value[None]
        db = self.db[case][:, None]
        near = np.exp(-0.5 * ((h - db) / sb) ** 2) * (_INV_SQRT_2PI / sb)
        far = np.exp(-0.5 * ((h + db) / sb) ** 2) * (_INV_SQRT_2PI / sb)
        # ∂p/∂d_a, integrated by parts (D(h(±R)) = 0): ∫ φ_a D'(h) h'(t) dt, h' dt = −t ds
        d_da = -phi_a * (near + far) * t
        # ∂p/∂d_b = ∫ φ_a ∂D/∂d_b dt
        d_db = phi_a * (far - near) * h
        return np.stack([value, d_da, d_db])


def chord_probability(mu, cov, radius, complement):
    """p (or q) for flat validated inputs (n, 2), (n, 2, 2), (n,)."""
    chord = _Chord(mu, cov, radius)
    lo, hi = chord.window(complement=complement)
    (value,), _ = adaptive_gauss_kronrod(
        lambda c, s: chord.integrand(c, s, complement=complement), lo, hi,
        rtol=_RTOL, atol=_ATOL, order=15,
    )
    if complement:
        # the parts of the minor axis beyond the chord strip |t| > R
        R = chord.radius
        value = value + ndtr((-R - chord.da) / chord.sa) + ndtr((chord.da - R) / chord.sa)
    return value


def chord_gradient(mu, cov, radius):
    """∇_p p = −∂p/∂μ_δ for flat validated inputs, (n, 2)."""
    chord = _Chord(mu, cov, radius)
    lo, hi = chord.window(complement=False)
    # gradient components are accepted relative to their own size, with a floor set by
    # p/σ_a so that a component that is exactly zero by symmetry does not force refinement
    floor = np.stack([np.zeros_like(radius), 1e-3 / chord.sa, 1e-3 / chord.sa])
    (_, d_da, d_db), _ = adaptive_gauss_kronrod(
        lambda c, s: chord.integrand(c, s, gradient=True),
        lo, hi, rtol=_RTOL, atol=_ATOL / chord.sa, floor=floor, order=15,
    )
    return -(d_da[:, None] * chord.ua + d_db[:, None] * chord.ub)
