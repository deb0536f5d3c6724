"""Independent references for eq. (12): the paper's own polar form, integrated by scipy."""

from __future__ import annotations

import numpy as np
from scipy import integrate, stats
from scipy.special import ndtr


def isotropic_probability(offset: float, sigma: float, radius: float, *, complement=False) -> float:
    """Exact: |δ|²/σ² is noncentral chi-square with 2 degrees of freedom."""
    x, nc = (radius / sigma) ** 2, (offset / sigma) ** 2
    dist = stats.ncx2(2, nc) if nc > 0 else stats.chi2(2)
    return float(dist.sf(x) if complement else dist.cdf(x))


def polar_probability(mu, cov, radius, *, complement=False) -> float:
    """Eq. (12) as printed, ∫∫ f r dr dθ: the radial integral in closed form along each ray,
    the angular one by adaptive ``scipy.integrate.quad``."""
    mu = np.asarray(mu, float)
    cov = np.asarray(cov, float)
    inv = np.linalg.inv(cov)
    det = np.linalg.det(cov)
    c = mu @ inv @ mu

    def ray(theta: float) -> float:
        u = np.array([np.cos(theta), np.sin(theta)])
        a = u @ inv @ u
        b = u @ inv @ mu
        m, s = b / a, 1.0 / np.sqrt(a)
        base = -0.5 * (c - b * b / a)
        if complement:  # ∫_R^∞ r exp(-(r-m)²/2s²) dr
            part = s * s * np.exp(base - 0.5 * ((radius - m) / s) ** 2) + m * s * np.sqrt(
                2 * np.pi
            ) * np.exp(base) * ndtr((m - radius) / s)
        else:
            part = s * s * (np.exp(base - 0.5 * (m / s) ** 2) - np.exp(base - 0.5 * ((radius - m) / s) ** 2))
            part += m * s * np.sqrt(2 * np.pi) * np.exp(base) * (ndtr((radius - m) / s) - ndtr(-m / s))
        return part

    # the integrand can be a narrow spike around the direction of μ: give quad that point
    peak = float(np.arctan2(mu[1], mu[0])) % (2 * np.pi)
    points = sorted({peak, (peak + np.pi) % (2 * np.pi)})
    total, _ = integrate.quad(ray, 0.0, 2 * np.pi, points=points, epsabs=0.0, epsrel=1e-13, limit=2000)
    return total / (2 * np.pi * np.sqrt(det))


def monte_carlo_probability(mu, cov, radius, rng: np.random.Generator, n: int) -> tuple[float, float]:
    """Fraction of n samples of N(mu, cov) inside the disk, and its standard error."""
    draws = rng.multivariate_normal(mu, cov, size=n)
    inside = np.einsum("ij,ij->i", draws, draws) <= radius * radius
    p = inside.mean()
    return float(p), float(np.sqrt(max(p * (1 - p), 1e-300) / n))
