"""Independent references for eq. (12), computed without the project's own integrators."""

from __future__ import annotations

import numpy as np
from scipy import integrate, stats
from scipy.special import ndtr


def isotropic_probability(offset: float, sigma: float, radius: float, *, complement=False) -> float:
    """Exact: |δ|²/σ² is noncentral chi-square with 2 degrees of freedom."""
    x, nc = (radius / sigma) ** 2, (offset / sigma) ** 2
    dist = stats.ncx2(2, nc) if nc > 0 else stats.chi2(2)
    return float(dist.sf(x) if complement else dist.cdf(x))


def major_axis_probability(mu, cov, radius, *, complement=False) -> float:
    """p (or q) by adaptive ``scipy.integrate.quad`` along the *major* axis of Σ, with the
    probability across each chord (along the minor axis) in closed form.

    The project integrates along the minor axis (or over rays); this reference takes the
    other axis, so the two share no integrand.
    """
    mu = np.asarray(mu, float)
    evals, evecs = np.linalg.eigh(np.asarray(cov, float))
    sa, sb = np.sqrt(evals)  # minor, major
    da, db = abs(mu @ evecs[:, 0]), mu @ evecs[:, 1]

    def integrand(u):
        h = np.sqrt(max(radius * radius - u * u, 0.0))
        upper, lower = (h - da) / sa, (-h - da) / sa
        across = ndtr(-upper) + ndtr(lower) if complement else ndtr(upper) - ndtr(lower)
        return np.exp(-0.5 * ((u - db) / sb) ** 2) / (sb * np.sqrt(2 * np.pi)) * across

    # break points: where the chord half-length equals |d_a| (the sharp step of the
    # across-chord probability) and the peak of the major-axis density
    points = [db]
    if da < radius:
        edge = np.sqrt(radius * radius - da * da)
        points += [-edge, edge]
    points = sorted(p for p in set(points) if -radius < p < radius)
    value, _ = integrate.quad(
        integrand, -radius, radius, points=points or None, epsabs=0.0, epsrel=1e-13, limit=1000
    )
    if complement:
        value += ndtr((-radius - db) / sb) + ndtr((db - radius) / sb)
    return float(value)


def monte_carlo_probability(mu, cov, radius, rng: np.random.Generator, n: int) -> tuple[float, float]:
    """Fraction of n samples of N(mu, cov) inside the disk, and its standard error."""
    draws = rng.multivariate_normal(mu, cov, size=n)
    inside = np.einsum("ij,ij->i", draws, draws) <= radius * radius
    p = inside.mean()
    return float(p), float(np.sqrt(p * (1 - p) / n))


def rotated_covariances(sa, sb, angle):
    """(n, 2, 2) covariances with standard deviations sb along ``angle`` and sa across it."""
    c, s = np.cos(angle), np.sin(angle)
    cov = np.empty((np.shape(angle)[0], 2, 2))
    cov[:, 0, 0] = c * c * sb**2 + s * s * sa**2
    cov[:, 1, 1] = s * s * sb**2 + c * c * sa**2
    cov[:, 0, 1] = cov[:, 1, 0] = c * s * (sb**2 - sa**2)
    return cov


def random_cases(rng: np.random.Generator, n: int, *, max_condition=1e4, radius_range=(0.01, 100.0)):
    """Cases spread over the accuracy domain: condition numbers log-uniform up to
    ``max_condition``, radius log-uniform in ``radius_range`` times σ_minor or σ_major,
    offsets from zero to several radii."""
    cond = 10 ** rng.uniform(0, np.log10(max_condition), n)
    sb = 10 ** rng.uniform(-0.5, 0.5, n)
    sa = sb / np.sqrt(cond)
    cov = rotated_covariances(sa, sb, rng.uniform(0, np.pi, n))
    lo, hi = np.log10(radius_range[0]), np.log10(radius_range[1])
    radius = 10 ** rng.uniform(lo, hi, n) * np.where(rng.random(n) < 0.5, sa, sb)
    spread = rng.choice([0.0, 0.3, 1.0, 3.0], size=(n, 1))
    mu = rng.normal(size=(n, 2)) * spread * np.maximum(radius, sb)[:, None]
    return mu, cov, radius
