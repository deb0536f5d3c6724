"""Independent references for eq. (12), computed without the project's own integrators."""

from __future__ import annotations

import functools
import math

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


_CHORD_S, _CHORD_W = np.polynomial.legendre.leggauss(64)
_CHORD_S, _CHORD_W = 0.5 * np.pi * _CHORD_S, 0.5 * np.pi * _CHORD_W  # on [−π/2, π/2]


def plain_chord_probability(mu, cov, radius):
    """p of eq. (12) by a plain 64-node Gauss–Legendre rule along the minor-axis chords,
    vectorised NumPy: the peer the speed benchmark measures the project beside.

    The formulation of CARA's ``PcCircle``: in the eigenframe of Σ (np.linalg.eigh), t = R
    sin s along the minor axis, p = ∫ φ_a(R sin s − d_a) D(R cos s) R cos s ds over the
    whole chord, D from ``scipy.special.ndtr``. No window, no error estimate: accurate
    where the integrand is wide against the chord (R within a few σ_minor), wrong by up
    to about 1e-4 where it is a spike (R ≫ σ_minor). ``mu`` (n, 2), ``cov`` (n, 2, 2),
    ``radius`` scalar or (n,).
    """
    mu, cov = np.asarray(mu, float), np.asarray(cov, float)
    radius = np.broadcast_to(np.asarray(radius, float), mu.shape[:1])
    evals, evecs = np.linalg.eigh(cov)
    sa, sb = np.sqrt(evals[:, 0]), np.sqrt(evals[:, 1])
    da = np.einsum("ni,ni->n", mu, evecs[:, :, 0])
    db = np.abs(np.einsum("ni,ni->n", mu, evecs[:, :, 1]))
    t = radius[:, None] * np.sin(_CHORD_S)
    h = radius[:, None] * np.cos(_CHORD_S)
    across = ndtr((h - db[:, None]) / sb[:, None]) - ndtr((-h - db[:, None]) / sb[:, None])
    density = np.exp(-0.5 * ((t - da[:, None]) / sa[:, None]) ** 2) / (sa[:, None] * np.sqrt(2 * np.pi))
    return (density * across * h) @ _CHORD_W


def elongated_cases(rng: np.random.Generator, n: int, *, max_condition=1e3, radius_range=(0.3, 100.0)):
    """Cases of the speed issue's elongated domain: condition numbers log-uniform up to
    ``max_condition``, R log-uniform in ``radius_range`` times σ_minor, offsets as in
    :func:`random_cases` (zero to several radii)."""
    cond = 10 ** rng.uniform(0, np.log10(max_condition), n)
    sa = 10 ** rng.uniform(-0.5, 0.5, n)
    sb = sa * np.sqrt(cond)
    cov = rotated_covariances(sa, sb, rng.uniform(0, np.pi, n))
    radius = sa * 10 ** rng.uniform(np.log10(radius_range[0]), np.log10(radius_range[1]), n)
    spread = rng.choice([0.0, 0.3, 1.0, 3.0], size=(n, 1))
    mu = rng.normal(size=(n, 2)) * spread * np.maximum(radius, sb)[:, None]
    return mu, cov, radius


def tracked_cases(rng: np.random.Generator, n: int):
    """Where a converged tracker puts the planner: R/σ_minor from 1e3 to 1e4, condition
    numbers 1 to 1e6, the vehicle within 8 σ_major of the danger circle's edge (the
    regime in which the earlier code returned wrong values)."""
    radius = rng.uniform(2.0, 10.0, n)
    sa = radius / 10 ** rng.uniform(3, 4, n)
    sb = sa * np.sqrt(10 ** rng.uniform(0, 6, n))
    cov = rotated_covariances(sa, sb, rng.uniform(0, np.pi, n))
    distance = np.abs(radius + rng.uniform(-8, 8, n) * np.minimum(sb, 0.1 * radius))
    bearing = rng.uniform(0, 2 * np.pi, n)
    mu = np.stack([distance * np.cos(bearing), distance * np.sin(bearing)], axis=-1)
    return mu, cov, radius


def rotated_covariances(sa, sb, angle):
    """(n, 2, 2) covariances with standard deviations sb along ``angle`` and sa across it."""
    c, s = np.cos(angle), np.sin(angle)
    cov = np.empty((np.shape(angle)[0], 2, 2))
    cov[:, 0, 0] = c * c * sb**2 + s * s * sa**2
    cov[:, 1, 1] = s * s * sb**2 + c * c * sa**2
    cov[:, 0, 1] = cov[:, 1, 0] = c * s * (sb**2 - sa**2)
    return cov


def cone_cases(rng: np.random.Generator, n: int, *, max_condition=1e3, min_ratio=0.01, max_ratio=20.0):
    """Means outside the disk, condition numbers from 50 to ``max_condition``, R from
    ``min_ratio`` to ``max_ratio`` σ_minor, the mean from 10⁻⁶ σ_minor to 30 σ_major outside
    the circle, and 40 % of the beliefs with their major axis pointing at the disk (up to a spread of
    10⁻³ to 1 of the angle the disk subtends): where a needle in angle would be."""
    cond = 10 ** rng.uniform(np.log10(50.0), np.log10(max_condition), n)
    sb = 10 ** rng.uniform(-0.5, 0.5, n)
    sa = sb / np.sqrt(cond)
    radius = 10 ** rng.uniform(np.log10(min_ratio), np.log10(max_ratio), n) * sa
    scale = 10 ** rng.uniform(-6, 1.5, n)
    gap = np.where(rng.random(n) < 0.5, scale * sa, scale * sb)
    distance, theta = radius + gap, rng.uniform(0, 2 * np.pi, n)
    mu = np.stack([distance * np.cos(theta), distance * np.sin(theta)], 1)
    spread = np.minimum(1.0, 3 * radius / distance) * rng.choice([1e-3, 1e-2, 0.1, 1.0], n)
    angle = np.where(rng.random(n) < 0.4, theta + rng.normal(0, 1, n) * spread, rng.uniform(0, np.pi, n))
    keep = gap**2 <= 2 * sb**2 * 750  # not in the far field, where p is 0 at once
    return mu[keep], rotated_covariances(sa, sb, angle)[keep], radius[keep]


def chord_cases(mu, cov, radius):
    """The eigenframe (R, σ_a, σ_b, d_a, d_b), each an array, of the cases of a batch that
    the general method integrates along chords: not certified by the ray rule, not in the
    far field."""
    from papf.planning import general, rays
    from papf.planning.collision import _prepare

    _, m, c, r = _prepare(mu, cov, radius)
    out, certified = np.empty(len(r)), np.empty(len(r), bool)
    rays.probability(m, c, r, False, out, certified)
    frames = np.array([general._scaled_frame(m[i, 0], m[i, 1], c[i, 0, 0], c[i, 0, 1], c[i, 1, 1], r[i])
                       for i in np.flatnonzero(~certified)]).reshape(-1, 10)
    R, sa, sb, da, db, edge = (frames[:, k] for k in (1, 2, 3, 6, 7, 9))
    keep = edge * edge <= 2.0 * sb * sb * general.FAR_EXPONENT
    return tuple(np.ascontiguousarray(a[keep]) for a in (R, sa, sb, da, db))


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


def _mp_integral(f, points, rel=1e-13):
    """∫ f over the sorted ``points``, each piece by mpmath's tanh-sinh rule and halved
    until the halves agree with the whole: a feature inside a piece that the rule's nodes
    step over shows up as a disagreement."""
    import mpmath

    pieces = [(points[i], points[i + 1]) for i in range(len(points) - 1)]
    values = [mpmath.quad(f, [a, b]) for a, b in pieces]
    scale = abs(sum(values)) or mpmath.mpf(1)
    total = mpmath.mpf(0)
    stack = list(zip(pieces, values, [0] * len(pieces)))
    while stack:
        (a, b), whole, depth = stack.pop()
        m = (a + b) / 2
        left, right = mpmath.quad(f, [a, m]), mpmath.quad(f, [m, b])
        if abs(left + right - whole) <= rel * scale or depth >= 40:
            total += left + right
        else:
            stack += [((a, m), left, depth + 1), ((m, b), right, depth + 1)]
    return total


def mp_isotropic_probability(mu, sigma: float, radius: float, *, complement=False, dps=20) -> float:
    """p (or q) for Σ = σ² I at ``dps`` digits from the exact float inputs: the radial
    form of the noncentral χ² with 2 degrees of freedom, ∫ x e^{−(x−a)²/2} e^{−ax} I₀(ax) dx
    (a = |μ|/σ), split around the density's peak and the radius."""
    import mpmath

    with mpmath.workdps(dps):
        mx, my = (mpmath.mpf(float(v)) for v in mu)
        s, R = mpmath.mpf(float(sigma)), mpmath.mpf(float(radius))
        a, b = mpmath.sqrt(mx * mx + my * my) / s, R / s

        def scaled_i0(z):
            """e^{−z} I₀(z); for z > 1e4 its asymptotic series (terms below 1e−25)."""
            if z <= 10_000:
                return mpmath.exp(-z) * mpmath.besseli(0, z)
            total, term = mpmath.mpf(1), mpmath.mpf(1)
            for k in range(1, 7):
                term *= (2 * k - 1) ** 2 / (8 * k * z)
                total += term
            return total / mpmath.sqrt(2 * mpmath.pi * z)

        def f(x):
            if a == 0:
                return x * mpmath.exp(-x * x / 2)
            return x * mpmath.exp(-(x - a) ** 2 / 2) * scaled_i0(a * x)

        lo, hi = (mpmath.mpf(0), b) if not complement else (b, max(a, b) + 60)
        points = {lo, hi}
        for centre in (a, b):
            for k in (0, 2, 8, 32):
                for v in (centre - k, centre + k):
                    if lo < v < hi:
                        points.add(v)
        return float(_mp_integral(f, sorted(points)))


def mp_major_axis_probability(mu, cov, radius, *, complement=False, dps=30) -> float:
    """p (or q) at ``dps`` digits from the exact float inputs, integrating along the
    *major* axis with the probability across each chord (along the minor axis) in closed
    form, split at geometrically graded points around where that probability steps (the
    chord's half-length equals |d_a|), around the ends ±R and around the major-axis mean.

    The project integrates along the minor axis and around the circle; this reference
    shares neither, and it works on the eigen-decomposition of the exact entries.
    """
    import mpmath

    with mpmath.workdps(dps):
        sxx, sxy, syy = (mpmath.mpf(float(v)) for v in (cov[0][0], cov[0][1], cov[1][1]))
        mx, my = (mpmath.mpf(float(v)) for v in mu)
        R = mpmath.mpf(float(radius))
        half = mpmath.sqrt(((sxx - syy) / 2) ** 2 + sxy * sxy)
        lam_max, lam_min = (sxx + syy) / 2 + half, (sxx * syy - sxy * sxy) / ((sxx + syy) / 2 + half)
        angle = mpmath.atan2(2 * sxy, sxx - syy) / 2
        ub = (mpmath.cos(angle), mpmath.sin(angle))
        ua = (-ub[1], ub[0])
        sa, sb = mpmath.sqrt(lam_min), mpmath.sqrt(lam_max)
        da, db = abs(mx * ua[0] + my * ua[1]), mx * ub[0] + my * ub[1]

        def f(u):
            h = mpmath.sqrt(max(R * R - u * u, 0))
            upper, lower = (h - da) / sa, (-h - da) / sa
            across = (mpmath.ncdf(-upper) + mpmath.ncdf(lower)) if complement else (mpmath.ncdf(upper) - mpmath.ncdf(lower))
            return mpmath.npdf(u, db, sb) * across

        # (centre, scale): the major-axis mean, where the chord probability steps, the ends
        centres = [(db, sb), (-R, sa), (R, sa)]
        if da < R:
            edge = mpmath.sqrt(R * R - da * da)
            step = sa * max(da, sa) / max(edge, sa)  # the step's width along the major axis
            centres += [(-edge, step), (edge, step)]
        points = {-R, R}
        for c, scale in centres:  # graded coarsely: _mp_integral halves where a piece needs it
            for k in range(-6, 3):
                for v in (c - scale * mpmath.mpf(16) ** k, c + scale * mpmath.mpf(16) ** k):
                    if -R < v < R:
                        points.add(v)
        value = _mp_integral(f, sorted(points))
        if complement:
            value += mpmath.ncdf((-R - db) / sb) + mpmath.ncdf((db - R) / sb)
        return float(value)


# --- the NumPy forms of the association geometry that papf.tracking.gating compiles ---------

def numpy_innovation_distances(means, covs, z, R, pose):
    """((n, m) yᵀS⁻¹y, (n,) ln det S) with NumPy's stacked inverse and slogdet (the
    associator's code path before it was compiled)."""
    from papf.core.angles import wrap_angle
    from papf.tracking.measurements import range_bearing, range_bearing_jacobian

    predicted = range_bearing(means, pose)
    H = range_bearing_jacobian(means, pose)
    S = H @ covs @ np.swapaxes(H, -1, -2) + R
    y = z[None, :, :] - predicted[:, None, :]
    y[..., 1] = wrap_angle(y[..., 1])
    d2 = np.einsum("tdi,tij,tdj->td", y, np.linalg.inv(S), y)
    return d2, np.linalg.slogdet(S)[1]


def numpy_view_probability(means, covs, pose, max_range, field_of_view):
    """The chance each N(μ, P) lies in the coverage, with NumPy and scipy's ndtr (the
    scan's code path before it was compiled)."""
    from papf.core.angles import wrap_angle

    means = np.asarray(means, float).reshape(-1, 2)
    d = means - pose[:2]
    r = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
    u = d / r[:, None]
    radial = np.sqrt(np.maximum(np.einsum("ni,nij,nj->n", u, covs, u), 1e-18))
    inside = ndtr((max_range - r) / radial)
    if field_of_view < 2 * np.pi:
        v = np.stack([-u[:, 1], u[:, 0]], axis=-1)
        across = np.sqrt(np.maximum(np.einsum("ni,nij,nj->n", v, covs, v), 1e-18)) / r
        off = np.abs(wrap_angle(np.arctan2(d[:, 1], d[:, 0]) - pose[2]))
        inside = inside * ndtr((0.5 * field_of_view - off) / across)
    return inside


def numpy_associate_gated(gate, means, covs, z, R, pose, eligible=None, first=None, detection=None, clutter=None):
    """:meth:`papf.tracking.association.GNNAssociator.associate_gated` in NumPy, as it was
    before its geometry and admission were compiled (the reference for equality tests and
    the code path the tracker benchmark measures beside today's)."""
    from scipy.optimize import linear_sum_assignment

    NO = 1e12

    def assign(cost):
        ok = cost < NO
        if not ok.any():
            return []
        if (ok.sum(axis=0) <= 1).all() and (ok.sum(axis=1) <= 1).all():
            rows, cols = np.nonzero(ok)
            return [(int(r), int(c)) for r, c in zip(rows, cols)]
        rows, cols = linear_sum_assignment(cost)
        return [(int(r), int(c)) for r, c in zip(rows, cols) if cost[r, c] < NO]

    n, m = len(means), len(z)
    eligible = np.ones(n, bool) if eligible is None else np.asarray(eligible, bool)
    if n == 0 or m == 0:
        return [], [int(i) for i in np.flatnonzero(eligible)], list(range(m)), np.zeros(n, bool)
    d2, log_det = numpy_innovation_distances(means, covs, z, R, pose)
    inside = d2 <= gate
    admissible = inside
    if detection is not None and clutter is not None:
        with np.errstate(divide="ignore"):
            log_track = np.log(np.asarray(detection, float))[:, None] - 0.5 * d2 - np.log(2 * np.pi) - 0.5 * log_det[:, None]
            log_clutter = np.log(np.asarray(clutter, float))[None, :]
        admissible = inside & (log_track >= log_clutter)
    admissible = admissible & eligible[:, None]
    if first is None:
        pairs = assign(np.where(admissible, d2, NO))
    else:
        first = np.asarray(first, bool)
        pairs = assign(np.where(admissible & first[:, None], d2, NO))
        left = np.ones(m, bool)
        left[[c for _, c in pairs]] = False
        pairs += assign(np.where(admissible & ~first[:, None] & left[None, :], d2, NO))
    used_t = {r for r, _ in pairs}
    used_d = {c for _, c in pairs}
    missed = [i for i in range(n) if eligible[i] and i not in used_t]
    free = [j for j in range(m) if j not in used_d and not inside[:, j].any()]
    return pairs, missed, free, inside.any(axis=1)


def numpy_code_path():
    """(associator, scan converter) of the association in NumPy: a GNNAssociator whose
    ``associate_gated`` is :func:`numpy_associate_gated`, and a function turning a scan into
    one whose ``view_probability`` is :func:`numpy_view_probability`; with both a
    KalmanTracker takes the code path before the compiled gating."""
    from dataclasses import dataclass

    from papf.tracking.association import GNNAssociator
    from papf.tracking.sensors import Scan

    @dataclass(frozen=True)
    class NumpyGNNAssociator(GNNAssociator):
        def associate_gated(self, *args, **kwargs):
            return numpy_associate_gated(self.gate, *args, **kwargs)

    @dataclass(frozen=True, eq=False)
    class NumpyScan(Scan):
        def view_probability(self, means, covs):
            return numpy_view_probability(means, covs, self.pose, self.max_range, self.field_of_view)

    def convert(scan):
        return None if scan is None else NumpyScan(**{f: getattr(scan, f) for f in Scan.__dataclass_fields__})

    return NumpyGNNAssociator(), convert


def numpy_papf_command(planner, position, heading, goal, means, covs):
    """The paper's PAPF step as it was before the compiled one (today's code path in the
    benchmark): eq. (12) and its complement by two calls of ``collision_probability``, eq.
    (16) by the NumPy ``paper_repulsion``, eq. (17), and eq. (18) as a NumPy sum."""
    from papf.planning import potentials
    from papf.planning.collision import collision_probability, direct_complement
    from papf.planning.planners import Command

    force = potentials.attraction_force(position, goal, planner.epsilon)
    rel = means - np.asarray(position, float)
    p = collision_probability(rel, covs, planner.safety_radius)
    q = direct_complement(rel, covs, planner.safety_radius, p)
    force = force + potentials.paper_repulsion(position, means, covs, p, q, planner.eta_p).sum(axis=0)
    return Command(potentials.heading_from_force(force, heading), force, p)


def numpy_papf():
    """A ProbabilisticAPF whose step is :func:`numpy_papf_command`."""
    from dataclasses import dataclass

    from papf.planning.planners import ProbabilisticAPF

    @dataclass(frozen=True)
    class NumpyPAPF(ProbabilisticAPF):
        def command(self, position, heading, goal, means, covs, rng):
            return numpy_papf_command(self, position, heading, goal, means, covs)

    return NumpyPAPF()


def two_call_papf():
    """A ProbabilisticAPF on the step before the fused one (today's code path beside
    ``potentials.paper_step`` in the benchmark): eq. (12) and its complement by
    ``relative_risk``, then the compiled ``paper_field``: two compiled calls and the Python
    between them."""
    from dataclasses import dataclass

    from papf.planning import potentials
    from papf.planning.planners import Command, ProbabilisticAPF

    @dataclass(frozen=True)
    class TwoCallPAPF(ProbabilisticAPF):
        def command(self, position, heading, goal, means, covs, rng):
            means, covs = np.asarray(means, float), np.asarray(covs, float)
            p, q = potentials.relative_risk(position, means, covs, self.safety_radius)
            force = np.array(potentials.paper_field(float(position[0]), float(position[1]), float(goal[0]),
                                                    float(goal[1]), self.epsilon, means, covs, p, q, self.eta_p))
            return Command(potentials.heading_from_force(force, heading), force, p)

    return TwoCallPAPF()


def every_heading_risk_sampling(**params):
    """A RiskSampling planner whose step computes eq. (12) for every heading of its fan, as
    it did before the bound settled the first admissible one (today's code path beside it
    in the benchmark and the test)."""
    from dataclasses import dataclass

    from papf.planning import potentials
    from papf.planning.collision import collision_probability
    from papf.planning.planners import Command, RiskSampling, _own_speed
    from papf.planning.prediction import predict_beliefs, velocity_arrays
    from papf.planning.validation import check_estimates

    @dataclass(frozen=True)
    class EveryHeading(RiskSampling):
        def command(self, position, heading, goal, means, covs, rng, velocities=None, velocity_covs=None,
                    cross_covs=None, own_speed=None):
            check_estimates(position, goal, means, covs)
            to_goal = np.asarray(goal, float) - np.asarray(position, float)
            goal_heading = float(np.arctan2(to_goal[1], to_goal[0]))
            offsets = np.linspace(-np.pi, np.pi, int(self.candidates), endpoint=False)
            offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]
            headings = goal_heading + offsets
            if not len(means):
                return Command(goal_heading, to_goal, np.zeros(0))
            p_now, _ = potentials.relative_risk(position, means, covs, self.safety_radius)
            times = self.horizon * np.arange(1, int(self.horizon_points) + 1) / int(self.horizon_points)
            direction = np.stack([np.cos(headings), np.sin(headings)], axis=-1)
            future = position + _own_speed(self.speed, own_speed) * times[None, :, None] * direction[:, None, :]
            motion = velocity_arrays(len(means), velocities, velocity_covs, cross_covs)
            if not any(a.any() for a in motion):
                ahead, spread = means[None, :, :], covs[None, :]
            else:
                ahead, spread = predict_beliefs(means, covs, *motion, times)
                ahead, spread = np.swapaxes(ahead, 0, 1), np.swapaxes(spread, 0, 1)
            rel = ahead[None] - future[:, :, None, :]
            flat_cov = np.broadcast_to(spread[None], rel.shape[:-1] + (2, 2)).reshape(-1, 2, 2)
            p = collision_probability(rel.reshape(-1, 2), flat_cov, self.safety_radius).reshape(rel.shape[:-1])
            risk = 1.0 - np.prod(1.0 - p, axis=-1).min(axis=-1)
            admissible = np.flatnonzero(risk <= self.risk_bound)
            best = int(admissible[0]) if admissible.size else int(np.argmin(risk))
            chosen = float(headings[best])
            return Command(chosen, np.array([np.cos(chosen), np.sin(chosen)]), p_now)

    return EveryHeading(**params)


def step_arrays_per_step(rec, spans=None):
    """``papf.pipeline.evaluation.step_arrays`` as it was before the p_i of a span were
    stacked: each step's p_i copied and its union risk taken one step at a time."""
    from papf.pipeline.evaluation import StepArrays, paired_spans

    rows, n = rec.rows, rec.n
    est = np.full((rows, n, 2), np.nan)
    est_cov = np.full((rows, n, 2, 2), np.nan)
    p = np.full((rows, n), np.nan)
    tracks = np.zeros(rows, int)
    for start, end, estimates, pairs in paired_spans(rec) if spans is None else spans:
        tracks[start:end] = int(np.count_nonzero(estimates.confirmed))
        for i, j, c in pairs:
            est[start:end, i] = estimates.means[j]
            est_cov[start:end, i] = estimates.covs[j]
            p[start:end, i] = [rec.p[k][c] for k in range(start, end)]
    p_any = np.array([union_risk(rec.p[k]) for k in range(rows)], float)
    return StepArrays(est, est_cov, p, tracks, p_any)


def pair_estimates(estimates, truth):
    """(obstacle, estimate index, index among the confirmed) for each paired obstacle, as
    ``papf.pipeline.evaluation`` paired one span before its loops were compiled: SciPy's
    assignment of the confirmed tracks by least total distance, or the oracle's estimates
    as given."""
    from scipy.optimize import linear_sum_assignment

    n = len(truth)
    confirmed = np.flatnonzero(estimates.confirmed)
    if len(estimates) == n == confirmed.size and np.array_equal(estimates.labels, np.arange(n)):
        return [(i, i, i) for i in range(n)]
    if confirmed.size and n:
        gap = np.hypot(*(truth[:, None, :] - estimates.means[confirmed][None, :, :]).transpose(2, 0, 1))
        rows, cols = linear_sum_assignment(gap)
        return [(int(i), int(confirmed[c]), int(c)) for i, c in zip(rows, cols)]
    return []


def union_risk(p) -> float:
    """p_any = 1 − Π(1 − p_i) of one step's probabilities, one step at a time."""
    import math

    return 1.0 - math.prod(1.0 - float(v) for v in p)


def python_paired_spans(rec):
    """``papf.pipeline.evaluation.paired_spans`` before its loops were compiled: a list of
    (first step, end, estimates, :func:`pair_estimates`) made one span at a time."""
    ends = [start for start, _ in rec.spans[1:]] + [rec.rows]
    return [(start, end, estimates, pair_estimates(estimates, rec.truth[start]))
            for (start, estimates), end in zip(rec.spans, ends)]


def python_step_arrays(rec, spans):
    """``papf.pipeline.evaluation.step_arrays`` before its loop was compiled (a span's p_i
    stacked, the union risk a column at a time), over :func:`python_paired_spans`."""
    from papf.pipeline.evaluation import StepArrays

    rows, n = rec.rows, rec.n
    est = np.full((rows, n, 2), np.nan)
    est_cov = np.full((rows, n, 2, 2), np.nan)
    p = np.full((rows, n), np.nan)
    tracks = np.zeros(rows, int)
    p_any = np.zeros(rows)
    for start, end, estimates, pairs in spans:
        tracks[start:end] = int(np.count_nonzero(estimates.confirmed))
        block = np.array(rec.p[start:end], float).reshape(end - start, -1)
        for i, j, c in pairs:
            est[start:end, i] = estimates.means[j]
            est_cov[start:end, i] = estimates.covs[j]
            p[start:end, i] = block[:, c]
        keep = np.ones(end - start)
        for c in range(block.shape[1]):
            keep *= 1.0 - block[:, c]
        p_any[start:end] = 1.0 - keep
    return StepArrays(est, est_cov, p, tracks, p_any)


def python_tracking_metrics(rec, spans):
    """``papf.pipeline.evaluation.tracking_metrics`` before its loop was compiled, over
    :func:`python_paired_spans`: SciPy's assignment and ``metrics.ospa_and_gospa`` a span
    (or a step) at a time."""
    from papf.pipeline import metrics

    start = 0 if rec.first_scan is None else rec.first_scan
    ospa_sum = gospa_sum = 0.0
    paired_ids = np.full((rec.rows, rec.n), -1)
    false = set()
    for first, end, estimates, pairs in spans:
        confirmed = np.flatnonzero(estimates.confirmed)
        means = estimates.means[confirmed]
        ids = estimates.track_ids
        for i, j, _ in pairs:
            paired_ids[first:end, i] = ids[j]
        taken = {j for _, j, _ in pairs}
        false.update(int(ids[j]) for j in confirmed if j not in taken and estimates.labels[j] < 0)
        truth = rec.truth[first:end]
        lo = max(first, start)
        if lo >= end:
            continue
        if np.all(truth == truth[0]):
            ospa, gospa = metrics.ospa_and_gospa(truth[0], means)
            ospa_sum += (end - lo) * ospa
            gospa_sum += (end - lo) * gospa
        else:
            for k in range(lo, end):
                ospa, gospa = metrics.ospa_and_gospa(rec.truth[k], means)
                ospa_sum += ospa
                gospa_sum += gospa
    count = rec.rows - start
    return {"ospa_m": ospa_sum / count if count > 0 else float("nan"),
            "gospa_m": gospa_sum / count if count > 0 else float("nan"),
            "track_breaks": metrics.track_breaks(paired_ids), "false_tracks": len(false)}


def whole_fan_first_bounded(position, steps, direction, ahead, spread, radius, risk_bound):
    """``papf.planning.point_risk.first_bounded_heading`` as risk-sampling found it before:
    the bound of every heading of the fan in NumPy (``probability_bound`` over the whole
    (C, H, N) fan, its product over the obstacles and least over the times), then the
    first heading within δ."""
    from papf.planning.point_risk import probability_bound

    future = position + steps[None, :, None] * direction[:, None, :]
    rel = ahead[None] - future[:, :, None, :]
    bound = 1.0 - np.prod(1.0 - probability_bound(rel, spread[None], radius), axis=-1).min(axis=-1)
    settled = np.flatnonzero(bound <= risk_bound)
    return int(settled[0]) if settled.size else len(direction)


def bisection_level(values, start, goal):
    """The least bound under which the lattice has a path from ``start`` to ``goal`` over
    nodes with ``values`` at most it (the start always passable), as ``planning/route.py``
    found it before the bottleneck search: a bisection over the lattice's values, one A*
    search (``lattice_path``) per step."""
    from papf.planning.lattice import lattice_path

    def path_under(level):
        free = values <= level
        free[start] = True
        return len(lattice_path(free, 1.0, start, goal)) > 0

    levels = np.unique(values[np.isfinite(values)])
    low, high = 0, len(levels) - 1
    while low < high:
        mid = (low + high) // 2
        low, high = (low, mid) if path_under(levels[mid]) else (mid + 1, high)
    return float(levels[low])


def union_line_masses(px, py, radius, ys, cx, sx):
    """The line masses of ``papf.pipeline.path_risk._line_masses`` the plain way: on each line
    y = ys[k], every disk's chord, sorted and merged into a union, and N(cx[k], sx²)'s mass
    over it (the compiled form skips the blocks of path points that miss a line)."""
    from scipy.special import ndtr

    out = np.zeros(len(ys))
    for k, y in enumerate(ys):
        h2 = radius**2 - (y - py) ** 2
        hit = h2 >= 0
        if not hit.any():
            continue
        h = np.sqrt(h2[hit])
        chords = sorted(zip(px[hit] - h, px[hit] + h))
        total, reach = 0.0, -np.inf
        for a, b in chords:
            start = max(a, reach)
            if b > start:
                total += ndtr((b - cx[k]) / sx) - ndtr((start - cx[k]) / sx)
                reach = b
        out[k] = total
    return out


def numpy_residual(a, b):
    """The UKF's bearing-wrapped residual in NumPy for every shape: the code path before
    ``papf.tracking.measurements.measurement_residual`` took scalar arithmetic for the
    (2,) rows that filterpy passes one sigma point at a time."""
    from papf.core.angles import wrap_angle

    d = np.array(a, float) - np.asarray(b, float)
    d[..., 1] = wrap_angle(d[..., 1])
    return d


def scalar_cholesky(P):
    """The 2 x 2 upper Cholesky factor in scalar arithmetic, LAPACK's order (SciPy's bits),
    SciPy for anything else: the UKF's square root before ``papf.tracking.unscented``."""
    import math

    from scipy.linalg import cholesky

    if type(P) is np.ndarray and P.shape == (2, 2) and P.dtype == np.float64:
        (a, b), (_, d) = P.tolist()
        if a > 0.0 and math.isfinite(a):
            u00 = math.sqrt(a)
            u01 = b * (1.0 / u00)
            rest = d - u01 * u01
            if rest > 0.0 and math.isfinite(rest):
                return np.array([[u00, u01], [0.0, math.sqrt(rest)]])
    return cholesky(P)


def filterpy_ukf():
    """A context manager under which every new UKF track is filterpy's own
    UnscentedKalmanFilter with its sums in Python: the code path before
    ``papf.tracking.unscented`` (commit 3496534): filterpy's Merwe sigma points with
    :func:`scalar_cholesky`, its ``unscented_transform``, cross variance and
    ``numpy.linalg.inv``, and f applied one sigma point at a time with F(dt) kept."""
    from contextlib import contextmanager

    from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

    from papf.tracking import filters
    from papf.tracking.measurements import circular_mean, measurement_residual

    def init(self, model, x0, P0, *, alpha=1.0, beta=2.0):
        self.model = model
        n = model.dim
        points = MerweScaledSigmaPoints(n, alpha=alpha, beta=beta, kappa=max(3.0 - n, 0.0), sqrt_method=scalar_cholesky)
        self.kf = UnscentedKalmanFilter(dim_x=n, dim_z=2, dt=1.0, hx=self._hx, fx=lambda x, dt: self._F @ x,
                                        points=points, z_mean_fn=circular_mean, residual_z=measurement_residual)
        self.kf.x = np.asarray(x0, float).reshape(n).copy()
        self.kf.P = np.array(P0, float)

    def predict(self, dt):
        self._F, self.kf.Q = filters.motion_matrices(self.model, dt)
        self.kf.predict(dt=dt)
        self.kf.P, _ = filters.repair_covariance(self.kf.P)

    @contextmanager
    def plain():
        now = filters.UKFFilter.__init__, filters.UKFFilter.predict
        filters.UKFFilter.__init__, filters.UKFFilter.predict = init, predict
        try:
            yield
        finally:
            filters.UKFFilter.__init__, filters.UKFFilter.predict = now

    return plain()


def numpy_measure(sensor, time, pose, truth, rng):
    """``RangeBearingSensor.measure`` in NumPy, the code path before its geometry was
    compiled: the same draws in the same order, the scan from array operations."""
    from papf.core.angles import wrap_angle
    from papf.tracking.measurements import range_bearing
    from papf.tracking.sensors import Scan

    pose = np.asarray(pose, float)
    truth = np.asarray(truth, float).reshape(-1, 2)
    r, b = range_bearing(truth, pose).T
    half_fov = 0.5 * sensor.field_of_view
    visible = (r <= sensor.max_range) & (np.abs(b) <= half_fov)
    detected = visible & (rng.random(truth.shape[0]) < sensor.detection_probability)
    idx = np.flatnonzero(detected)
    noise = rng.standard_normal((idx.size, 2)) * [sensor.sigma_range, sensor.sigma_bearing]
    z = np.stack([np.abs(r[idx] + noise[:, 0]), wrap_angle(b[idx] + noise[:, 1])], axis=-1)
    n_clutter = rng.poisson(sensor.clutter_rate)
    clutter = np.stack([sensor.max_range * np.sqrt(rng.random(n_clutter)),
                        rng.uniform(-half_fov, half_fov, n_clutter)], axis=-1)
    return Scan(time, np.concatenate([z, clutter]).reshape(-1, 2), sensor.noise, pose,
                np.concatenate([idx, np.full(n_clutter, -1)]).astype(int),
                sensor.max_range, sensor.field_of_view, sensor.detection_probability, sensor.clutter_rate)



@functools.lru_cache(maxsize=None)
def _previous_general_kernel():
    import numba

    from papf.planning import chords, contour, general

    @numba.njit
    def kernel(mu, cov, radius, out):
        for i in range(radius.shape[0]):
            k, R, sa, sb, uax, uay, da, db, gap, edge = general._scaled_frame(
                mu[i, 0], mu[i, 1], cov[i, 0, 0], cov[i, 0, 1], cov[i, 1, 1], radius[i])
            if edge * edge > 2.0 * sb * sb * general.FAR_EXPONENT:
                out[i] = 0.0 if edge > 0.0 else 1.0
                continue
            if (math.hypot(da, db) + R) > general.MAX_SPAN * sa:
                out[i] = math.nan
                continue
            small, RR, ga, gb, g2, trace = general._small_disk(R, sa, sb, da, db)
            if small:
                out[i] = math.exp(general._log_base(R, sa, sb, da, db)) * (1.0 + RR * (g2 - trace) / 8.0)
                continue
            p, ok = chords.probability(R, sa, sb, da, db)
            if p > general.COMPLEMENT_FROM and not general.complement_from_chords(R, sa, sb, da, db)[1]:
                q, ok = contour.complement(R, sa, sb, da, db, gap)
                p = 1.0 - q
            out[i] = min(max(p, 0.0), 1.0) if ok else math.nan
        return out

    return kernel


def previous_general_probability(mu, cov, radius):
    """p of eq. (12) for a flat batch (n, 2), (n, 2, 2), (n,) by the general method as it
    was before it went straight to q where a bound puts p above 0.995: the chord integral
    for p first, always, then q around the circle when p > 0.99 but where q = 1 − p from the
    chords' Gauss–Hermite value is certified (``general.complement_from_chords``, since
    2026-12-24) (the peer of
    ``papf.planning.general.probability_case``'s shortcut: the same values, bit for bit)."""
    return _previous_general_kernel()(np.ascontiguousarray(mu, float), np.ascontiguousarray(cov, float),
                                      np.ascontiguousarray(radius, float), np.empty(len(radius)))


def half_angle_chord_offsets():
    """papf.planning.integrands.chord_offsets as it was before 2026-12-24, compiled: R − t
    and R − h from the half-angle sines 2R sin²((π/2 ∓ s)/2) and 2R sin²(s/2) (three sines
    and a cosine a node). The peer of today's one-sine-one-cosine form in the test of its
    digits and in the benchmark's row of its cost."""
    import math

    import numba

    @numba.njit(error_model="numpy")
    def offsets(s, R, da, db):
        h = R * math.cos(s)
        if da >= 0.0:
            r = math.sin(0.5 * (0.5 * math.pi - s))
            t_minus_da = (R - da) - 2.0 * R * r * r
        else:
            r = math.sin(0.5 * (0.5 * math.pi + s))
            t_minus_da = 2.0 * R * r * r - (R + da)
        r = math.sin(0.5 * s)
        h_minus_db = (R - abs(db)) - 2.0 * R * r * r
        return t_minus_da, h, h_minus_db

    return offsets


def chord_rule_of_cases():
    """A compiled ``f(mu, cov, radius, out)``: p of each case of a flat batch by the chord
    rule alone (papf.planning.chords in the eigenframe of papf.planning.general), the
    reference the ray rule's wider domain is measured against in the tests and the
    benchmark."""
    import numba

    from papf.planning import chords, general

    @numba.njit
    def by_chords(m, c, r, out):
        for i in range(r.shape[0]):
            _, R, sa, sb, _, _, da, db, _, _ = general._scaled_frame(m[i, 0], m[i, 1], c[i, 0, 0], c[i, 0, 1],
                                                                     c[i, 1, 1], r[i])
            out[i] = chords.probability(R, sa, sb, da, db)[0]

    return by_chords
