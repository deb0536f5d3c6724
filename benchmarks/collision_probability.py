"""Benchmark of eq. (12): evaluations per second, per-call latency, and one paper episode.

Run: ``make bench`` (or ``.venv/bin/python benchmarks/collision_probability.py [--seed N]``;
the batches are drawn from the root seed N, 2026 by default). One core
(numba kernels run single-threaded). Prints the figures the README quotes.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from scipy import integrate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from papf.pipeline import get_scenario, run_episode  # noqa: E402
from papf.planning import collision_probability  # noqa: E402
from papf.planning.collision import _prepare, _probability  # noqa: E402
from papf.planning.general import probability_of_all  # noqa: E402
from papf.planning.planners import ProbabilisticAPF  # noqa: E402
from papf.planning.registry import make_planner  # noqa: E402
from previous_chords import previous_collision_probability  # noqa: E402
from references import (  # noqa: E402
    chord_cases,
    elongated_cases,
    numpy_papf,
    plain_chord_probability,
    random_cases,
    rotated_covariances,
    tracked_cases,
)

N = 100_000


def best_of(fn, repeat=5):
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def planner_cases(rng, n):
    """What planners ask for: obstacle covariances like the paper's and like a tracker's
    (σ from 0.3 to 3 m, condition numbers up to 25), danger radii 2–10 m, the vehicle
    anywhere within 40 m of the obstacle mean."""
    sa = rng.uniform(0.3, 2.0, n)
    sb = sa * np.sqrt(rng.uniform(1.0, 25.0, n))
    sb = np.minimum(sb, 3.0 * np.maximum(sa, 1.0))
    cov = rotated_covariances(sa, sb, rng.uniform(0, np.pi, n))
    radius = rng.uniform(2.0, 10.0, n)
    distance = 40.0 * np.sqrt(rng.random(n))
    bearing = rng.uniform(0, 2 * np.pi, n)
    mu = np.stack([distance * np.cos(bearing), distance * np.sin(bearing)], axis=-1)
    return mu, cov, radius


def slowest_case(mu, cov, radius, sample=2000):
    """The slowest single-case call over ``sample`` cases [s] (each the best of 3)."""
    worst = 0.0
    for i in range(min(sample, len(radius))):
        m, c, r = mu[i:i + 1], cov[i:i + 1], radius[i:i + 1]
        collision_probability(m, c, r)
        worst = max(worst, best_of(lambda: collision_probability(m, c, r), repeat=3))
    return worst


def peak_memory_mib(fn):
    """Peak resident memory [MiB] of this process after ``fn``."""
    import resource

    fn()
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def dblquad_probability(mu, cov, radius):
    """eq. (12) as printed, by scipy.integrate.dblquad in polar coordinates."""
    inv = np.linalg.inv(cov)
    norm = 1.0 / (2 * np.pi * np.sqrt(np.linalg.det(cov)))

    def f(r, theta):
        d = np.array([r * np.cos(theta), r * np.sin(theta)]) - mu
        return norm * np.exp(-0.5 * d @ inv @ d) * r

    return integrate.dblquad(f, 0.0, 2 * np.pi, 0.0, radius, epsabs=1e-14, epsrel=1e-10)[0]


def throughput(label, mu, cov, radius):
    collision_probability(mu[:10], cov[:10], radius[:10])  # compile / warm up
    seconds = best_of(lambda: collision_probability(mu, cov, radius))
    p = collision_probability(mu, cov, radius)
    ref = probability_of_all(mu, cov, radius, False)
    keep = (ref >= 1e-12) & (ref <= 1 - 1e-9)
    err = np.max(np.abs(p[keep] / ref[keep] - 1))
    print(f"{label:<34s} {len(radius) / seconds:12.3g} evaluations/s   max rel. difference "
          f"to the chord method {err:.1e} ({keep.sum()} cases with 1e-12 <= p <= 1-1e-9)")
    return len(radius) / seconds


def beside_peers(label, mu, cov, radius):
    """papf's rate beside the plain 64-node chord quadrature's and the previous code path's
    on the same batch, in turn; the plain rule's errors against papf's values."""
    p = collision_probability(mu, cov, radius)
    plain = plain_chord_probability(mu, cov, radius)
    previous_collision_probability(mu[:10], cov[:10], radius[:10])
    times = {"papf": [], "plain": [], "previous": []}
    for _ in range(3):  # interleaved, so that a change in the machine's speed hits all three
        times["papf"].append(best_of(lambda: collision_probability(mu, cov, radius), repeat=1))
        times["plain"].append(best_of(lambda: plain_chord_probability(mu, cov, radius), repeat=1))
        times["previous"].append(best_of(lambda: previous_collision_probability(mu, cov, radius), repeat=1))
    rate = {k: len(radius) / min(v) for k, v in times.items()}
    keep = p >= 1e-12
    wrong = np.abs(plain[keep] / p[keep] - 1) > 1e-9
    print(f"{label:<34s} {rate['papf']:12.3g} evaluations/s   plain 64-node chord rule {rate['plain']:.3g}/s "
          f"(papf {rate['papf'] / rate['plain']:.2f}x; the plain rule off by more than 1e-9 on "
          f"{wrong.mean():.0%} of the cases with p >= 1e-12); previous code path {rate['previous']:.3g}/s "
          f"(papf {rate['papf'] / rate['previous']:.2f}x)")


def split_by_method(label, mu, cov, radius):
    """The share of a batch that the ray rule certifies, and papf's time per case on that
    part and on the rest (the general method), each timed as a batch of its own."""
    from papf.planning import rays
    from papf.planning.collision import _prepare

    _, m, c, r = _prepare(mu, cov, radius)
    out, certified = np.empty(len(r)), np.empty(len(r), bool)
    rays.probability(m, c, r, False, out, certified)
    per_case = {}
    for part, rows in (("ray rule", np.flatnonzero(certified)), ("general method", np.flatnonzero(~certified))):
        args = (m[rows], c[rows], r[rows])
        per_case[part] = best_of(lambda: collision_probability(*args), repeat=3) / max(len(rows), 1)
    print(f"{label:<34s} {certified.mean():12.0%} certified by the ray rule at {per_case['ray rule'] * 1e6:.2f} us a case; "
          f"the rest by the general method at {per_case['general method'] * 1e6:.2f} us a case")


def _ray_batch(mu, cov, radius):
    """A batch flattened, the ray rule's verdict on each case, and each case's λ_max,
    determinant and gap (the boundary's distance from the mean, > 0 outside)."""
    from papf.planning import rays

    _, m, c, r = _prepare(mu, cov, radius)
    out, certified = np.empty(len(r)), np.empty(len(r), bool)
    rays.probability(m, c, r, False, out, certified)
    lam_max = 0.5 * (c[:, 0, 0] + c[:, 1, 1]) + np.hypot(0.5 * (c[:, 0, 0] - c[:, 1, 1]), c[:, 0, 1])
    det = c[:, 0, 0] * c[:, 1, 1] - c[:, 0, 1] ** 2
    gap = np.hypot(m[:, 0], m[:, 1]) - r
    return m, c, r, certified, lam_max, det, gap


def ray_rule_accuracy(seed):
    """What the ray rule's limits and acceptance rest on, against the chord rule (the
    general method's, independent of it): the needle cases of the cone past condition 50
    (references.cone_cases, 10⁶ of them), the same generator beyond MAX_CONE_RATIO (the
    cone alone, as if the limit were lifted), every certified case of 300,000 of the
    elongated and stress sets, and one batch in four sets of units."""
    import math

    import numba
    from references import chord_rule_of_cases, cone_cases

    from papf.planning import rays

    by_chords = chord_rule_of_cases()

    @numba.njit
    def cone_alone(m, c, r, out, ok):
        for i in range(r.shape[0]):
            sxx, sxy, syy = c[i, 0, 0], c[i, 0, 1], c[i, 1, 1]
            mm, k00, k01, k11 = rays._frame(m[i, 0], m[i, 1], sxx, sxy, syy, False)
            norm = 1.0 / (2.0 * math.pi * math.sqrt(sxx * syy - sxy * sxy))
            value, ok[i] = rays._cone(r[i], mm, k00, k01, k11, rays.P_FLOOR / norm)
            out[i] = value * norm

    def worst(got, want, rows):
        keep = rows & (want >= 1e-12)
        return np.max(np.abs(got[keep] / want[keep] - 1)) if keep.any() else 0.0

    rng = np.random.default_rng(seed + 3)
    for label, (lo, hi), cone in (("needles, R <= 20 s_minor", (0.01, 20.0), False),
                                  ("needles, R 20-200 s_minor", (20.0, 200.0), True)):
        mu, cov, radius = cone_cases(rng, 1_000_000 if not cone else 100_000, min_ratio=lo, max_ratio=hi)
        got, ok = np.empty(len(radius)), np.empty(len(radius), bool)
        if cone:
            cone_alone(mu, cov, radius, got, ok)
        else:
            rays.probability(mu, cov, radius, False, got, ok)
        want = np.empty(len(radius))
        by_chords(mu, cov, radius, want)
        print(f"{'ray rule, ' + label:<34s} {len(radius):12,d} cases (condition 50-1e3, the mean outside"
              f"{', the cone alone' if cone else ''}): {ok.mean():.1%} certified, within {worst(got, want, ok):.1e} of "
              f"the chord rule where p >= 1e-12")
    for label, batch in (("elongated", elongated_cases(rng, 300_000)), ("accuracy domain", random_cases(rng, 300_000))):
        _, m, c, r = _prepare(*batch)
        got, ok = np.empty(len(r)), np.empty(len(r), bool)
        rays.probability(m, c, r, False, got, ok)
        want = probability_of_all(m, c, r, False)
        below = ok & (want < 1e-15)
        print(f"{'ray rule, ' + label:<34s} {ok.mean():12.1%} of 300,000 certified, within {worst(got, want, ok):.1e} "
              f"of the chord rule where p >= 1e-12 and {np.max(np.abs(got[below] - want[below])):.0e} absolute "
              f"below 1e-15")
    mu, cov, radius = elongated_cases(rng, 100_000)
    p = collision_probability(mu, cov, radius)
    keep = p >= 1e-12
    apart = max(np.max(np.abs(collision_probability(mu * s, cov * s * s, radius * s)[keep] / p[keep] - 1))
                for s in (1e-30, 1e-6, 1e6, 1e30))
    print(f"{'units, elongated':<34s} {keep.sum():12,d} cases with p >= 1e-12, lengths scaled by 1e-30 to 1e30: "
          f"within {apart:.1e} of themselves")


def cone_beside_general(label, mu, cov, radius):
    """The cases the ray rule takes since 2026-12-24, means outside the disk with condition
    number above rays.MAX_CONDITION (up to MAX_CONE_CONDITION, R ≤ MAX_CONE_RATIO σ_minor),
    by the ray rule beside the general method on the same cases (the code path before),
    in turn, best of 3, with the largest difference of their values."""
    from papf.planning import general, rays

    m, c, r, certified, lam_max, det, gap = _ray_batch(mu, cov, radius)
    rows = np.flatnonzero(certified & (lam_max**2 > rays.MAX_CONDITION * det) & (gap * gap <= 2.0 * lam_max * rays.FAR_EXPONENT))
    args = tuple(np.ascontiguousarray(a[rows]) for a in (m, c, r))
    every = np.arange(len(rows))
    now, before = np.empty(len(rows)), np.empty(len(rows))
    status, ok = np.zeros(len(rows), dtype=np.int8), np.empty(len(rows), bool)
    seconds = {0: [], 1: []}
    rays.probability(*(a[:5] for a in args), False, now[:5], ok[:5])
    general.probability(*(a[:5] for a in args), False, every[:5], before[:5], status[:5])
    for _ in range(3):
        start = time.perf_counter()
        rays.probability(*args, False, now, ok)
        seconds[0].append(time.perf_counter() - start)
        start = time.perf_counter()
        general.probability(*args, False, every, before, status)
        seconds[1].append(time.perf_counter() - start)
    t_now, t_before = (min(seconds[k]) / max(len(rows), 1) * 1e6 for k in (0, 1))
    keep = before >= 1e-12  # the promised domain; below it the ray rule, here as everywhere, holds an absolute error
    print(f"{label + ', the cone past condition 50':<34s} {len(rows) / len(r):12.1%} of the batch by the ray rule: "
          f"{t_now:.2f} us a case, the general method on them {t_before:.2f} us: {t_before / t_now:.2f}x (best of 3 in "
          f"turn); values within {np.max(np.abs(now[keep] / before[keep] - 1)):.1e} where p >= 1e-12 (below it within "
          f"{np.max(np.abs(now[~keep] - before[~keep])):.0e} absolute); all certified: {bool(ok.all())}")


def inside_by_hermite_beside_disk(label, mu, cov, radius):
    """The ray rule's cases with the mean inside the disk and condition number at least
    rays.HERMITE_CONDITION whose p the chord rule's Gauss–Hermite rules take
    (general.interior_probability), timed beside the ray rule's own angular sum on the same
    cases (the code path before 2026-12-24), in turn, best of 3, with the largest
    difference of their values; one compiled loop each."""
    import math

    import numba

    from papf.planning import general, rays

    @numba.njit
    def by_hermite(m, c, r, out):
        for i in range(r.shape[0]):
            out[i] = general.interior_probability(m[i, 0], m[i, 1], c[i, 0, 0], c[i, 0, 1], c[i, 1, 1], r[i])[0]

    @numba.njit
    def by_disk(m, c, r, out):
        for i in range(r.shape[0]):
            sxx, sxy, syy = c[i, 0, 0], c[i, 0, 1], c[i, 1, 1]
            mm, k00, k01, k11 = rays._frame(m[i, 0], m[i, 1], sxx, sxy, syy, True)
            norm = 1.0 / (2.0 * math.pi * math.sqrt(sxx * syy - sxy * sxy))
            value, ok = rays._disk(r[i], mm, k00, k01, k11, False, rays.P_FLOOR / norm)
            out[i] = value * norm if ok else math.nan

    m, c, r, certified, lam_max, det, gap = _ray_batch(mu, cov, radius)
    candidates = np.flatnonzero(certified & (gap < 0) & (gap * gap <= 2.0 * lam_max * rays.FAR_EXPONENT)
                                & (lam_max**2 >= rays.HERMITE_CONDITION * det))
    taken = np.array([i for i in candidates
                      if general.interior_probability(*m[i], c[i, 0, 0], c[i, 0, 1], c[i, 1, 1], r[i])[1]], dtype=int)
    args = tuple(np.ascontiguousarray(a[taken]) for a in (m, c, r))
    now, before = np.empty(len(taken)), np.empty(len(taken))
    seconds = {True: [], False: []}
    for flag, fn, res in ((True, by_hermite, now), (False, by_disk, before)):
        fn(*(a[:5] for a in args), res[:5])
    for _ in range(3):
        for flag, fn, res in ((True, by_hermite, now), (False, by_disk, before)):
            start = time.perf_counter()
            fn(*args, res)
            seconds[flag].append(time.perf_counter() - start)
    t_now, t_before = (min(seconds[f]) / max(len(taken), 1) * 1e6 for f in (True, False))
    disk = np.isfinite(before)  # the rest the ray rule did not certify: the general method's, by the same rules
    print(f"{label + ', mean inside':<34s} {len(taken) / len(r):12.1%} of the batch (the ray rule's, condition >= "
          f"{rays.HERMITE_CONDITION:g}) by the Gauss-Hermite rules: {t_now:.2f} us a case, the ray rule's sum on them "
          f"{t_before:.2f} us: {t_before / t_now:.2f}x (best of 3 in turn); values within "
          f"{np.max(np.abs(now[disk] / before[disk] - 1)):.1e} where that sum certifies itself "
          f"({np.sum(~disk)} where it does not, before the general method's)")


def chord_offsets_beside_half_angles(label, mu, cov, radius):
    """The chord offsets (t − d_a, h, h − |d_b|) at the nodes of the window's 40-interval
    rule of each chord case, from one sine and one cosine (integrands.chord_offsets, today)
    beside the half-angle form before 2026-12-24 (tests/references.py), a compiled loop
    each, in turn, best of 3; and the nested trapezoid rule's part of a case beside it (the
    stages row above) is where they are spent."""
    import math

    import numba
    from references import half_angle_chord_offsets

    from papf.planning import chords
    from papf.planning.integrands import chord_offsets

    before_offsets = half_angle_chord_offsets()

    def make(offsets):
        @numba.njit(error_model="numpy")
        def loop(R, sa, sb, da, db, nodes):
            total = 0.0
            for i in range(R.shape[0]):
                lo, hi = chords.bracket(R[i], da[i])
                a, b = math.asin(lo / R[i]) - 0.5, math.asin(hi / R[i]) + 0.5
                for k in range(nodes + 1):
                    x, y, z = offsets(a + (b - a) * k / nodes, R[i], da[i], db[i])
                    total += x + y + z
            return total
        return loop

    now, before = make(chord_offsets), make(before_offsets)
    args = chord_cases(mu, cov, radius)
    seconds = {0: [], 1: []}
    for loop in (now, before):
        loop(*(a[:5] for a in args), 40)
    for _ in range(3):
        for key, loop in ((0, now), (1, before)):
            start = time.perf_counter()
            loop(*args, 40)
            seconds[key].append(time.perf_counter() - start)
    per_node = [min(seconds[k]) / (len(args[0]) * 41) * 1e9 for k in (0, 1)]
    print(f"{label + ', chord offsets':<34s} {per_node[0]:12.1f} ns a node from one sine and one cosine, "
          f"{per_node[1]:.1f} ns from the half-angle sines before: {per_node[1] / per_node[0]:.2f}x (best of 3 in turn)")


def chord_rule_stages(label, mu, cov, radius):
    """On the cases of a batch that take the chord rule (not certified by the ray rule, not
    in the far field): the interior cases its Gauss–Hermite rules take, beside the
    window's rules on the same cases (today's code path before 2026-12-24, in turn); then,
    on the cases the window's rules take, the time per case up to the mode, up to the
    window's ends, and whole (the rest is the nested trapezoid rule; the adaptive rule
    where that does not certify), each a compiled loop over those cases, best of 3."""
    import numba
    import previous_chord_rule

    from papf.planning import chords

    args = chord_cases(mu, cov, radius)

    @numba.njit
    def by_hermite(R, sa, sb, da, db):
        """Which cases the Gauss–Hermite rules take (interior, and the rules agree)."""
        out = np.zeros(R.shape[0], dtype=np.bool_)
        for i in range(R.shape[0]):
            out[i] = chords.interior(R[i], sa[i], sb[i], da[i], db[i]) and chords.by_hermite(
                R[i], sa[i], sb[i], da[i], db[i])[1]
        return out

    @numba.njit
    def stages(R, sa, sb, da, db, upto):
        total = 0.0
        for i in range(R.shape[0]):
            if upto == 3:
                total += chords.probability(R[i], sa[i], sb[i], da[i], db[i])[0]
                continue
            if upto == 4:  # the window's rules alone, as before 2026-12-24
                p, ok, t_mode, t_lo, t_hi, peak = chords.by_trapezoid(R[i], sa[i], sb[i], da[i], db[i])
                if not ok:
                    p = chords.adaptive_on_window(t_mode, t_lo, t_hi, peak, R[i], sa[i], sb[i], da[i], db[i])[0]
                total += p
                continue
            lo, hi = chords.bracket(R[i], da[i])
            t_mode, peak = chords._mode(lo, hi, R[i], sa[i], sb[i], da[i], db[i])
            total += t_mode
            if upto == 2:
                t_lo, t_hi = chords.window(t_mode, peak, lo, hi, R[i], sa[i], sb[i], da[i], db[i])
                total += t_lo + t_hi
        return total

    @numba.njit
    def window_rules(R, sa, sb, da, db, out):
        for i in range(R.shape[0]):
            out[i] = stages(R[i:i + 1], sa[i:i + 1], sb[i:i + 1], da[i:i + 1], db[i:i + 1], 4)

    @numba.njit
    def uncertified(R, sa, sb, da, db):
        """How many cases the nested trapezoid rule does not certify (the adaptive rule then)."""
        count = 0
        for i in range(R.shape[0]):
            count += not chords.by_trapezoid(R[i], sa[i], sb[i], da[i], db[i])[1]
        return count

    @numba.njit
    def values(R, sa, sb, da, db, out, before):
        for i in range(R.shape[0]):
            if before:
                out[i] = previous_chord_rule.chord_probability(R[i], sa[i], sb[i], da[i], db[i])[0]
            else:
                out[i] = chords.probability(R[i], sa[i], sb[i], da[i], db[i])[0]

    hermite = by_hermite(*args)
    interior = tuple(np.ascontiguousarray(a[hermite]) for a in args)
    window = tuple(np.ascontiguousarray(a[~hermite]) for a in args)
    seconds = {3: [], 4: []}
    for upto in (3, 4):
        stages(*(a[:10] for a in interior), upto)
    for _ in range(3):  # in turn
        for upto in (3, 4):
            start = time.perf_counter()
            stages(*interior, upto)
            seconds[upto].append(time.perf_counter() - start)
    t_now, t_before = (min(seconds[u]) / max(len(interior[0]), 1) * 1e6 for u in (3, 4))
    now_p, before_p = np.empty(len(interior[0])), np.empty(len(interior[0]))
    values(*interior, now_p, False)
    window_rules(*interior, before_p)
    keep = before_p >= 1e-300
    worst = np.max(np.abs(now_p[keep] / before_p[keep] - 1)) if keep.any() else 0.0
    print(f"{label + ', interior':<34s} {hermite.mean():12.0%} of {len(args[0]):,d} by the Gauss-Hermite rules: "
          f"{t_now:.2f} us a case, the window's rules on them {t_before:.2f} us: {t_before / t_now:.2f}x "
          f"(best of 3 in turn); values within {worst:.1e}")
    per_case = {}
    for upto in (1, 2, 3):
        stages(*(a[:10] for a in window), upto)
        per_case[upto] = best_of(lambda: stages(*window, upto), repeat=3) / len(window[0]) * 1e6
    print(f"{label:<34s} {len(window[0]):12,d} cases take the window's rules: {per_case[3]:.2f} us a case, of which "
          f"the mode {per_case[1]:.2f}, the window's ends {per_case[2] - per_case[1]:.2f} and the integral "
          f"{per_case[3] - per_case[2]:.2f}; {uncertified(*window):,d} of them by the adaptive rule")
    # beside the rule before its curvature bounds (tests/previous_chord_rule.py), in turn
    now, before = np.empty(len(args[0])), np.empty(len(args[0]))
    seconds = {True: [], False: []}
    for flag, out in ((False, now), (True, before)):
        values(*(a[:10] for a in args), out[:10], flag)  # compiled before the clock starts
    for _ in range(3):
        for flag, out in ((False, now), (True, before)):
            start = time.perf_counter()
            values(*args, out, flag)
            seconds[flag].append(time.perf_counter() - start)
    keep = before >= 1e-300
    worst = np.max(np.abs(now[keep] / before[keep] - 1))
    print(f"{label + ', beside the rule before':<34s} {min(seconds[True]) / len(now) * 1e6:12.2f} us a case before, "
          f"{min(seconds[False]) / len(now) * 1e6:.2f} now: {min(seconds[True]) / min(seconds[False]):.2f}x "
          f"(best of 3 in turn); values within {worst:.1e}")


def risk_sampling_rollout_cases(seed=3, max_steps=900):
    """The eq. (12) cases a case-2 risk-sampling episode with the EKF in the loop asks for
    (its rollouts' points against the tracks' beliefs), recorded from the planner's calls."""
    import papf.planning.planners as planners
    from papf.tracking import make_tracker

    calls, original = [], planners.collision_probability

    def recording(mu, cov, radius):
        calls.append((np.array(mu), np.array(cov), np.full(len(mu), float(radius))))
        return original(mu, cov, radius)

    planners.collision_probability = recording
    try:
        run_episode(get_scenario("paper-case2"), make_planner("risk-sampling"), seed=seed,
                    tracker=make_tracker("ekf"), max_steps=max_steps)
    finally:
        planners.collision_probability = original
    return tuple(np.concatenate([call[k] for call in calls]) for k in range(3))


def general_beside_previous(label, mu, cov, radius):
    """On the cases of a batch the ray rule does not certify: the general method now beside
    the code path before it went straight to q where a bound puts p above 0.99 (the far-field
    bound since 2026-12-18, the rectangle inscribed in the disk since 2026-12-20:
    papf.planning.general.complement_bound; tests/references.py previous_general_probability
    integrates p first always), in turn, best of 3 each; the values asserted equal, bit for
    bit."""
    from papf.planning import rays
    from references import previous_general_probability

    _, m, c, r = _prepare(mu, cov, radius)
    out, certified = np.empty(len(r)), np.empty(len(r), bool)
    rays.probability(m, c, r, False, out, certified)
    rows = np.flatnonzero(~certified)
    m, c, r = m[rows], c[rows], r[rows]
    assert np.array_equal(probability_of_all(m, c, r, False), previous_general_probability(m, c, r), equal_nan=True)
    times = {"now": [], "before": []}
    for _ in range(3):
        times["now"].append(best_of(lambda: probability_of_all(m, c, r, False), repeat=1))
        times["before"].append(best_of(lambda: previous_general_probability(m, c, r), repeat=1))
    shortcut = _q_only(m, c, r)
    now, before = (min(t) / len(r) * 1e6 for t in (times["now"], times["before"]))
    print(f"{label:<34s} {len(r):12,d} cases take the general method ({shortcut.mean():.0%} of them q only): "
          f"{now:.2f} us a case, the code path before {before:.2f} us ({before / now:.2f}x; the same bits)")


def _each_case(m, c, r, test):
    """``test(R, σ_a, σ_b, d_a, d_b, edge)`` of each case of a flat batch, in its scaled
    eigenframe (papf.planning.general._scaled_frame), as a boolean array."""
    from papf.planning import general

    out = np.zeros(len(r), bool)
    for i in range(len(r)):
        _, R, sa, sb, _, _, da, db, _, edge = general._scaled_frame(m[i, 0], m[i, 1], c[i, 0, 0], c[i, 0, 1],
                                                                    c[i, 1, 1], r[i])
        out[i] = test(R, sa, sb, da, db, edge)
    return out


def _q_only(m, c, r):
    """Which cases the general method takes to q at once (papf.planning.general.q_only)."""
    from papf.planning import general

    return _each_case(m, c, r, general.q_only)


def _q_from_chords(m, c, r):
    """Which cases of a flat batch have p > 0.99 with q = 1 − p certified from the chords'
    Gauss–Hermite value (papf.planning.general.complement_from_chords)."""
    from papf.planning import general

    return _each_case(m, c, r, lambda R, sa, sb, da, db, edge: edge < 0.0 and
                      general.complement_from_chords(R, sa, sb, da, db)[1])


def q_from_chords_beside_circle(label, mu, cov, radius):
    """On the cases of a batch whose q the general method takes (the ray rule does not
    certify p, p > 0.99): those whose q = 1 − p comes from the chords' Gauss–Hermite value
    since 2026-12-24, timed beside the circle on the same cases (today's code path before),
    each a compiled loop, in turn, best of 3; the largest difference of their values."""
    import numba

    from papf.planning import contour, general, rays

    _, m, c, r = _prepare(mu, cov, radius)
    out, certified = np.empty(len(r)), np.empty(len(r), bool)
    rays.probability(m, c, r, False, out, certified)
    p = probability_of_all(m, c, r, False)
    needs_q = ~certified & (p > general.COMPLEMENT_FROM) & (np.hypot(m[:, 0], m[:, 1]) < r)
    band = needs_q & _q_from_chords(m, c, r)
    frames = np.array([general._scaled_frame(m[i, 0], m[i, 1], c[i, 0, 0], c[i, 0, 1], c[i, 1, 1], r[i])
                       for i in np.flatnonzero(band)]).reshape(-1, 10)
    args = tuple(np.ascontiguousarray(frames[:, k]) for k in (1, 2, 3, 6, 7, 8))  # R, σ_a, σ_b, d_a, d_b, gap

    @numba.njit
    def q_of(R, sa, sb, da, db, gap, circle, out):
        for i in range(R.shape[0]):
            if circle:
                out[i] = contour.complement(R[i], sa[i], sb[i], da[i], db[i], gap[i])[0]
            else:
                out[i] = 1.0 - general.complement_from_chords(R[i], sa[i], sb[i], da[i], db[i])[0]

    values = {flag: np.empty(len(args[0])) for flag in (False, True)}
    seconds = {False: [], True: []}
    for flag in (False, True):
        q_of(*(a[:10] for a in args), flag, values[flag][:10])
    for _ in range(3):
        for flag in (False, True):
            start = time.perf_counter()
            q_of(*args, flag, values[flag])
            seconds[flag].append(time.perf_counter() - start)
    n = max(len(args[0]), 1)
    now, circle = min(seconds[False]) / n * 1e6, min(seconds[True]) / n * 1e6
    worst = np.max(np.abs(values[False] / values[True] - 1)) if len(args[0]) else 0.0
    print(f"{label + ', q from the chords':<34s} {band.sum():12,d} of {needs_q.sum():,d} cases that need q: "
          f"{now:.2f} us a case, around the circle {circle:.2f} us ({circle / now:.2f}x, in turn); values within "
          f"{worst:.1e}")


def _circle_rows(mu, cov, radius):
    """(m, c, r, q_rows, g_rows): a batch flattened, and the cases of it that reach the
    circle: for q where the general method takes it (the ray rule does not certify p, the
    mean is inside the disk, p > 0.99, q not from the chords), for ∇p where the ray rule does not certify the
    gradient (less the far field, the small disk and a mean at the centre)."""
    from papf.planning import general, rays

    _, m, c, r = _prepare(mu, cov, radius)
    out, certified = np.empty(len(r)), np.empty(len(r), bool)
    rays.probability(m, c, r, False, out, certified)
    p = probability_of_all(m, c, r, False)
    inside = np.hypot(m[:, 0], m[:, 1]) < r
    q_rows = np.flatnonzero(~certified & inside & (p > general.COMPLEMENT_FROM) & ~_q_from_chords(m, c, r))
    grad, grad_certified = np.empty((len(r), 2)), np.empty(len(r), bool)
    rays.gradient(m, c, r, grad, grad_certified)
    # less the far field, the small disk and the centre, which the general method takes without the circle
    lam = np.linalg.eigvalsh(c)
    det = lam[:, 0] * lam[:, 1]
    edge = np.hypot(m[:, 0], m[:, 1]) - r
    far = edge**2 > 2.0 * lam[:, 1] * (general.FAR_EXPONENT + np.maximum(0.0, np.log(r / np.sqrt(det))))
    inverse_mu = np.linalg.solve(c, m[..., None])[..., 0]
    small = r**2 * ((inverse_mu**2).sum(axis=1) + 1.0 / lam[:, 0] + 1.0 / lam[:, 1]) <= general.SMALL_DISK
    centred = (m == 0.0).all(axis=1)  # ∇p = 0 at once (papf.planning.general.gradient_case)
    g_rows = np.flatnonzero(~grad_certified & ~far & ~small & ~centred)
    return m, c, r, q_rows, g_rows


def contour_beside_previous(label, mu, cov, radius):
    """Around the circle, on the cases of a batch that reach it: q where the general method
    takes it (the ray rule does not certify p, the mean is inside the disk, p > 0.99) and ∇p
    where the ray rule does not certify the gradient (less the far field, the small disk and a mean at the centre);
    today's code beside the code before 2026-12-20 (tests/previous_contour.py BEFORE: every
    window integrated, no check that the result rounds to 0, the Gauss–Hermite rules held
    to 10⁻¹³), in turn, best of 3 each; the mean and the slowest case (each timed alone) of
    both. The values are asserted to agree within 10⁻¹⁰ relative (∇p: where the mean is not
    at the centre, where it is 0 by symmetry and both are rounding noise), and where the code
    before did not converge, to be 0 (they round to 0)."""
    from previous_contour import BEFORE, TODAY, complement_of_all, gradient_of_all

    m, c, r, q_rows, g_rows = _circle_rows(mu, cov, radius)
    for what, rows, kernel in (("q", q_rows, complement_of_all), ("gradient", g_rows, gradient_of_all)):
        args = (m[rows], c[rows], r[rows])
        now, before = kernel(*args, TODAY), kernel(*args, BEFORE)
        now, before = now.reshape(len(rows), -1), before.reshape(len(rows), -1)
        converged = np.isfinite(before).all(axis=1)
        size = np.abs(before).sum(axis=1)
        compared = converged & (np.abs(m[rows]).sum(axis=1) > 0) & (size > 0)
        worst = np.max(np.abs(now - before)[compared].max(axis=1) / size[compared], initial=0.0)
        assert worst <= 1e-10 and np.all(now[~converged] == 0.0) and np.all(now[converged & (size == 0)] == 0.0)
        times = {TODAY: [], BEFORE: []}
        for _ in range(3):
            for version in (TODAY, BEFORE):
                times[version].append(best_of(lambda: kernel(*args, version), repeat=1))
        t_now, t_before = (min(times[k]) / max(len(rows), 1) * 1e6 for k in (TODAY, BEFORE))
        slowest = {}
        for version in (TODAY, BEFORE):  # each case once, then the 20 slowest again, best of 5
            once = np.array([best_of(lambda: kernel(m[i:i + 1], c[i:i + 1], r[i:i + 1], version), repeat=1)
                             for i in rows])
            slowest[version] = max(best_of(lambda: kernel(m[i:i + 1], c[i:i + 1], r[i:i + 1], version))
                                   for i in rows[np.argsort(once)[-20:]]) * 1e6
        print(f"{label + ', ' + what:<34s} {len(rows):12,d} cases around the circle: {t_now:.2f} us a case, the code "
              f"before {t_before:.2f} us ({t_before / t_now:.2f}x; values within {worst:.1e}, and "
              f"{(~converged).sum()} that did not converge before now 0); slowest case {slowest[TODAY]:.1f} us, "
              f"before {slowest[BEFORE]:.1f} us")


def circle_setup_beside_previous(label, mu, cov, radius):
    """The circle's setup (its points, then its windows at the gradient's level) on the
    cases whose ∇p goes around the circle, with today's contour.circle_points beside the
    points as found before 2026-12-24 (tests/previous_contour.py circle_points_before; the
    windows by today's contour.circle_runs in both), in turn, best of 3; the same
    fingerprints asserted (the test compares the points bit by bit), and the gradient's
    whole time on the same cases. Then both Gauss–Hermite rules of the gradient on each
    case's main window, with the weights times e^{x²/2} from today's table beside their
    products formed at every node (previous_contour.hermite_before), the same sums asserted."""
    from previous_contour import TODAY, circle_setup_of_all, gradient_of_all, hermite_sums, hermite_windows

    m, c, r, _, rows = _circle_rows(mu, cov, radius)
    args = (m[rows], c[rows], r[rows])
    assert np.array_equal(circle_setup_of_all(*args, False, False), circle_setup_of_all(*args, False, True))
    times = {False: [], True: []}
    for _ in range(3):
        for before in (False, True):
            times[before].append(best_of(lambda: circle_setup_of_all(*args, False, before), repeat=1))
    t_now, t_before = (min(times[k]) / max(len(rows), 1) * 1e6 for k in (False, True))
    t_gradient = best_of(lambda: gradient_of_all(*args, TODAY), repeat=3) / max(len(rows), 1) * 1e6
    windows = hermite_windows(*args)
    assert np.array_equal(hermite_sums(windows, False), hermite_sums(windows, True))
    rules = {False: [], True: []}
    for _ in range(3):
        for before in (False, True):
            rules[before].append(best_of(lambda: hermite_sums(windows, before), repeat=1))
    h_now, h_before = (min(rules[k]) / max(len(rows), 1) * 1e6 for k in (False, True))
    print(f"{label + ', circle setup':<34s} {len(rows):12,d} cases: {t_now:.2f} us a case, the code before "
          f"{t_before:.2f} us ({t_before / t_now:.2f}x; the same points and windows); the two Gauss-Hermite rules "
          f"on the main window {h_now:.2f} us, before {h_before:.2f} us ({h_before / h_now:.2f}x; the same sums); "
          f"the gradient around the circle {t_gradient:.2f} us a case in all")


def three_obstacle_calls(label, mu, cov, radius, calls=2000):
    """One call with three cases (consecutive triples of the batch, each radius its own),
    papf beside the plain chord quadrature on the same triple [µs]. Each triple is timed
    once; the 20 slowest of papf's are timed again, both methods best of 5, so that the
    slowest triple is the cases' and not a pause of the machine's."""
    ours, plain = np.empty(calls), np.empty(calls)
    collision_probability(mu[:3], cov[:3], radius[:3])

    def triple(k):
        return mu[3 * k:3 * k + 3], cov[3 * k:3 * k + 3], radius[3 * k:3 * k + 3]

    for k in range(calls):
        m, c, r = triple(k)
        start = time.perf_counter()
        collision_probability(m, c, r)
        middle = time.perf_counter()
        plain_chord_probability(m, c, r)
        ours[k], plain[k] = middle - start, time.perf_counter() - middle
    ours, plain = ours * 1e6, plain * 1e6
    again = {int(k): (best_of(lambda: collision_probability(*triple(k))) * 1e6,
                      best_of(lambda: plain_chord_probability(*triple(k))) * 1e6) for k in np.argsort(ours)[-20:]}
    worst = max(again, key=lambda k: again[k][0])
    print(f"{'one call, 3 cases: ' + label:<34s} {np.median(ours):12.1f} us median, p99 {np.quantile(ours, 0.99):.1f} "
          f"({np.mean(ours <= 10):.0%} of {calls:,} triples <= 10 us); the slowest triple {again[worst][0]:.1f} us "
          f"(best of 5), the plain rule {again[worst][1]:.1f} us on it ({again[worst][0] / again[worst][1]:.2f}x); "
          f"plain chord rule {np.median(plain):.1f} us median (ratio of means {ours.mean() / plain.mean():.2f}, of "
          f"medians {np.median(ours) / np.median(plain):.2f})")


def main(seed: int = 2026):
    rng = np.random.default_rng(seed)
    planner = planner_cases(rng, N)
    domain = random_cases(rng, N)
    elongated = elongated_cases(rng, N)
    mixed = tuple(np.concatenate([a[: int(0.9 * N)], b[: N - int(0.9 * N)]]) for a, b in zip(planner, domain))
    print(f"collision_probability on batches of {N:,} cases (root seed {seed}), one core")
    rate_planner = throughput("planner cases", *planner)
    throughput("mixed: 90 % planner, 10 % domain", *mixed)
    throughput("accuracy domain (hard cases)", *domain)
    throughput("elongated (cond <= 1e3, R 0.3-100 s)", *elongated)
    print("the same batches beside the peers (best of 3, interleaved)")
    beside_peers("planner cases", *planner)
    beside_peers("elongated (cond <= 1e3, R 0.3-100 s)", *elongated)
    beside_peers("accuracy domain (hard cases)", *domain)
    split_by_method("elongated, by method", *elongated)
    split_by_method("accuracy domain, by method", *domain)
    cone_beside_general("elongated", *elongated)
    ray_rule_accuracy(seed)
    cone_beside_general("accuracy domain", *domain)
    inside_by_hermite_beside_disk("elongated, the ray rule", *elongated)
    inside_by_hermite_beside_disk("accuracy domain, the ray rule", *domain)
    chord_rule_stages("elongated, the chord rule's stages", *elongated)
    chord_offsets_beside_half_angles("elongated", *elongated)
    chord_rule_stages("accuracy domain, the chord rule", *domain)
    chord_rule_stages("tracked regime, the chord rule", *tracked_cases(np.random.default_rng(seed + 1), 20_000))
    general_beside_previous("elongated, the general method", *elongated)
    general_beside_previous("risk-sampling's rollouts, EKF", *risk_sampling_rollout_cases())
    q_from_chords_beside_circle("elongated", *elongated)
    q_from_chords_beside_circle("accuracy domain", *domain)
    contour_beside_previous("elongated", *(a[:20_000] for a in elongated))
    contour_beside_previous("accuracy domain", *(a[:20_000] for a in domain))
    circle_setup_beside_previous("elongated", *(a[:20_000] for a in elongated))
    circle_setup_beside_previous("accuracy domain", *(a[:20_000] for a in domain))
    for label, batch in (("elongated", elongated), ("accuracy domain", domain)):
        print(f"{'slowest single case: ' + label:<34s} {slowest_case(*batch, sample=20_000) * 1e6:12.1f} us "
              f"(of 20,000 cases, each a call of its own, best of 3)")
    three_obstacle_calls("elongated", *(a[:6000] for a in elongated))
    three_obstacle_calls("accuracy domain", *(a[:6000] for a in domain))
    tracked = tracked_cases(rng, 20_000)
    general_beside_previous("tracked regime, the general method", *tracked)
    q_from_chords_beside_circle("tracked regime", *tracked)
    contour_beside_previous("tracked regime", *tracked)
    circle_setup_beside_previous("tracked regime", *tracked)
    before = peak_memory_mib(lambda: None)
    rate = len(tracked[2]) / best_of(lambda: collision_probability(*tracked), repeat=3)
    after = peak_memory_mib(lambda: collision_probability(*tracked))
    inputs = sum(a.nbytes for a in tracked) / 2**20
    print(f"{'tracked regime (R/σ 1e3-1e4, cond to 1e6, near the edge)':<34s} {rate:12.3g} evaluations/s   "
          f"slowest single case {slowest_case(*tracked) * 1e3:.3f} ms (of 2,000); peak memory "
          f"+{max(after - before, 0):.0f} MiB for {inputs:.1f} MiB of inputs")

    sample = 20
    mu, cov, radius = (a[:sample] for a in planner)
    seconds = best_of(lambda: [dblquad_probability(mu[i], cov[i], radius[i]) for i in range(sample)], repeat=1)
    rate_dblquad = sample / seconds
    print(f"{'scipy dblquad of eq. (12)':<34s} {rate_dblquad:12.3g} evaluations/s   "
          f"(planner cases, {sample} of them); ratio {rate_planner / rate_dblquad:,.0f}x")

    means = np.array([[12.0, 9.0], [12.0, 15.0], [20.0, 28.0]])
    covs = np.array([[[3.6, 1.2], [1.2, 2.4]], [[3.6, -1.2], [-1.2, 2.4]], [[3.6, -1.2], [-1.2, 2.4]]])
    rel = means - np.array([6.0, 7.0])
    calls = 20_000
    collision_probability(rel, covs, 5.0)

    def two_calls():  # the code path before the flat batch's one compiled call: checks, then the kernel
        shape, mu, cov, radius = _prepare(rel, covs, 5.0)
        return _probability(mu, cov, radius, False).reshape(shape)

    assert np.array_equal(two_calls(), collision_probability(rel, covs, 5.0))
    one, two = [], []
    for _ in range(3):  # in turn
        one.append(best_of(lambda: [collision_probability(rel, covs, 5.0) for _ in range(calls)], repeat=1))
        two.append(best_of(lambda: [two_calls() for _ in range(calls)], repeat=1))
    print(f"{'one call, 3 obstacles':<34s} {min(one) / calls * 1e6:12.1f} us per call (checks and kernel in two calls, "
          f"the code path before: {min(two) / calls * 1e6:.1f} us, {min(two) / min(one):.2f}x)")

    # oracle episodes of case 2, the row included (the per-step table is not made, as in a
    # grid that keeps no steps); the PAPF beside the same planner on the NumPy step it had
    # before its step was compiled (tests/references.py), in turn, best of 5 each
    scenario = get_scenario("paper-case2")
    planners = {"papf": ProbabilisticAPF(), "papf, NumPy step": numpy_papf(),
                "papf-velocity": make_planner("papf-velocity"), "risk-sampling": make_planner("risk-sampling"),
                "papf-guided": make_planner("papf-guided")}
    times = {}
    for label, planner in planners.items():
        run_episode(scenario, planner, seed=0)
        times[label] = best_of(lambda: run_episode(scenario, planner, seed=0))
        steps = run_episode(scenario, planner, seed=0).summary["steps"]
        ratio = f"   ({times['papf, NumPy step'] / times['papf']:.2f}x faster than the NumPy step)" if label == "papf, NumPy step" else ""
        print(f"{'case-2 episode, oracle, ' + label:<34s} {times[label] * 1e3:12.1f} ms wall ({steps} steps, "
              f"{times[label] / steps * 1e6:.0f} us a step){ratio}")


    # the PAPF episode beside the code path before its step was fused (relative_risk, then
    # paper_field: tests/references.py two_call_papf) and before the row's step arrays were
    # stacked per span (step_arrays_per_step), in turn, twice, best of 5 each
    import papf.pipeline.evaluation as evaluation
    from references import step_arrays_per_step, two_call_papf

    stacked = evaluation.step_arrays
    fused = {}
    for label, planner, arrays in (("fused step", ProbabilisticAPF(), stacked),
                                   ("two calls", two_call_papf(), stacked),
                                   ("two calls, per-step arrays", two_call_papf(), step_arrays_per_step)) * 2:
        evaluation.step_arrays = arrays
        try:
            run_episode(scenario, planner, seed=0)
            fused.setdefault(label, []).append(best_of(lambda: run_episode(scenario, planner, seed=0)))
        finally:
            evaluation.step_arrays = stacked
    now = min(fused["fused step"])
    print(f"{'case-2 episode, oracle, papf':<34s} {now * 1e3:12.1f} ms; the step in two calls "
          f"{min(fused['two calls']) * 1e3:.1f} ms ({min(fused['two calls']) / now:.2f}x), and with the per-step "
          f"arrays too {min(fused['two calls, per-step arrays']) * 1e3:.1f} ms "
          f"({min(fused['two calls, per-step arrays']) / now:.2f}x: the code path before)")

    # the row's prior path risk (papf.pipeline.path_risk: eq. (12)'s event along the path, the
    # danger and the collision radius, three obstacles) on the PAPF's path, beside the line
    # scan it replaced (every path point on every line: tests/previous_path_risk.py), in turn
    import papf.pipeline.path_risk as path_risk
    from previous_path_risk import line_masses_every_point

    path = run_episode(scenario, ProbabilisticAPF(), seed=0).steps[["x", "y"]].to_numpy()
    block_scan = path_risk._line_masses

    def prior_risk():
        return [path_risk.path_probability(path, scenario.obstacles, r) for r in (scenario.danger_radius,
                                                                                 scenario.collision_radius)]

    pair = {}
    for label, scan in (("block scan", block_scan), ("every point", line_masses_every_point)) * 2:
        path_risk._line_masses = scan
        prior_risk()
        pair.setdefault(label, []).append(best_of(prior_risk))
        values = prior_risk()
        # and the whole oracle episode, its row included, with each scan
        pair.setdefault(label + " episode", []).append(best_of(lambda: run_episode(scenario, ProbabilisticAPF(), seed=0)))
    path_risk._line_masses = block_scan
    new, old = min(pair["block scan"]), min(pair["every point"])
    print(f"{'prior path risk of the papf path':<34s} {new * 1e3:12.2f} ms (the scan it replaced {old * 1e3:.2f} ms, "
          f"{old / new:.2f}x; R_s and the collision radius, 3 obstacles; values {values[0]:.6f}, {values[1]:.6f})")
    new, old = min(pair["block scan episode"]), min(pair["every point episode"])
    print(f"{'case-2 episode, oracle, papf':<34s} {new * 1e3:12.1f} ms with the block scan, {old * 1e3:.1f} ms with the "
          f"scan it replaced ({old / new:.2f}x)")


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=2026, help="root seed of the batches (default 2026)")
    main(parser.parse_args().seed)
