"""Tracking accuracy over many seeded episodes (helper for the tests and the benchmark):
per true obstacle, the position RMSE while it is in view, the share of in-view steps it is
covered by a confirmed track within the OSPA cut-off, and the share of steps after the
first scan whose ANEES over the runs lies in its two-sided 95 % band; and false tracks."""

from __future__ import annotations

import warnings

import numpy as np
from scipy.stats import chi2

from papf.core.angles import wrap_angle
from papf.pipeline import metrics
from papf.pipeline.episode import run_episode
from papf.pipeline.scenarios import get_scenario
from papf.planning.planners import ProbabilisticAPF
from papf.tracking import RangeBearingSensor, make_tracker

# the track management before issue 12 (today's code path in the benchmarks, beside the
# default): association only while surely in view, no priority for confirmed tracks, no
# clutter test, the NIS monitor restarting tracks from their latest detection, 3 of 5
BEFORE = dict(in_view_only=True, confirmed_first=False, clutter_test=False, divergence="nis", confirm=(3, 5),
              soft_update=False)


def accuracy(seeds, *, tracker="ekf", start="prior", scenario="paper-case2", max_steps=None, **tracker_params):
    sensor = RangeBearingSensor()
    sc = get_scenario(scenario)
    n = len(sc.obstacles)
    sums = []  # per run (one world each) and obstacle: summed squared error and count, in view
    covered = np.zeros(n)
    in_view = np.zeros(n)
    nees_runs = []
    false_tracks = breaks = resets = 0
    for seed in seeds:
        ep = run_episode(sc, ProbabilisticAPF(), seed=seed, tracker=make_tracker(tracker, start=start, **tracker_params),
                         sensor=sensor, max_steps=max_steps)
        s = ep.steps
        false_tracks += ep.summary["false_tracks"]
        breaks += ep.summary["track_breaks"]
        resets += ep.summary["reset_tracks"]
        err, cov = metrics.position_errors(s, n)
        truth = np.stack([s[[f"truth_x_{i + 1}" for i in range(n)]].to_numpy(), s[[f"truth_y_{i + 1}" for i in range(n)]].to_numpy()], -1)
        dist = np.hypot(truth[..., 0] - s["x"].to_numpy()[:, None], truth[..., 1] - s["y"].to_numpy()[:, None])
        view = dist <= sensor.max_range
        e2 = np.sum(err**2, -1)
        sums.append(np.zeros((n, 2)))
        for i in range(n):
            v = view[:, i]
            in_view[i] += v.sum()
            good = v & (e2[:, i] < metrics.OSPA_CUTOFF**2)  # NaN (no track) compares False
            covered[i] += good.sum()
            sums[-1][i] = e2[good, i].sum(), good.sum()
        nees_runs.append(metrics.nees(err, cov))
    rows = min(len(v) for v in nees_runs)
    stack = np.stack([v[:rows] for v in nees_runs])  # (runs, steps, n)
    anees = np.nanmean(stack, axis=0)
    counts = np.sum(np.isfinite(stack), axis=0)
    lo = chi2.ppf(0.025, 2 * counts) / np.maximum(counts, 1)
    hi = chi2.ppf(0.975, 2 * counts) / np.maximum(counts, 1)
    band = [float(np.mean((anees[1:, i] >= lo[1:, i]) & (anees[1:, i] <= hi[1:, i]))) for i in range(n)]
    sums = np.stack(sums)  # (runs, n, 2)
    # 95 % percentile bootstrap over worlds (runs), 2,000 resamples, seeded
    weights = np.random.default_rng(0).multinomial(len(sums), np.full(len(sums), 1 / len(sums)), size=2000)
    boot = np.sqrt(np.einsum("br,rn->bn", weights, sums[..., 0]) / np.einsum("br,rn->bn", weights, sums[..., 1]))
    return {"rmse_m": list(np.sqrt(sums[..., 0].sum(0) / sums[..., 1].sum(0))),
            "rmse_interval_m": [tuple(np.quantile(boot[:, i], [0.025, 0.975])) for i in range(n)],
            "coverage": list(covered / np.maximum(in_view, 1)), "anees_band": band,
            "false_tracks": false_tracks, "track_breaks": breaks, "reset_tracks": resets, "runs": len(list(seeds)),
            "run_sums": sums}


def report(label, result) -> str:
    fmt = lambda values, f: "/".join(f.format(v) for v in values)  # noqa: E731
    rmse = "/".join(f"{v:.3f} ({lo:.3f}-{hi:.3f})" for v, (lo, hi) in zip(result["rmse_m"], result["rmse_interval_m"]))
    return (f"{label:<36s} rmse {rmse} m  coverage {fmt(result['coverage'], '{:.4f}')}  "
            f"ANEES in band {fmt(result['anees_band'], '{:.2f}')}  false {result['false_tracks']}  "
            f"breaks {result['track_breaks']}  restarts {result['reset_tracks']}  ({result['runs']} runs)")


# --- beside the best estimate the scans allow (benchmarks/optimal_estimate_peer.py) ---

EVERY = 5  # sampled steps
ITERATIONS = 8  # Gauss–Newton from the prior mean


def batch_map(mean, cov, poses, z, noise):
    """The MAP position from the prior N(mean, cov) and range–bearing detections ``z``
    (m, 2) taken from ``poses`` (m, 3), and its Laplace covariance."""
    prior_info = np.linalg.inv(cov)
    info_r, info_b = 1.0 / noise[0, 0], 1.0 / noise[1, 1]
    x = np.array(mean, float)
    for _ in range(ITERATIONS):
        d = x - poses[:, :2]
        r2 = d[:, 0] ** 2 + d[:, 1] ** 2
        r = np.sqrt(r2)
        y_r = z[:, 0] - r
        y_b = wrap_angle(z[:, 1] - (np.arctan2(d[:, 1], d[:, 0]) - poses[:, 2]))
        hr = d / r[:, None]  # ∂r/∂x
        hb = np.stack([-d[:, 1], d[:, 0]], axis=1) / r2[:, None]  # ∂b/∂x
        info = prior_info + info_r * hr.T @ hr + info_b * hb.T @ hb
        grad = prior_info @ (mean - x) + info_r * hr.T @ y_r + info_b * hb.T @ y_b
        x = x + np.linalg.solve(info, grad)
    return x, np.linalg.inv(info)


def beside_batch_map(seeds, scenario, sensor):
    """Per run (one world each): the default EKF's errors and covariances at every
    EVERY-th step and the batch MAP estimate's (:func:`batch_map`) from the prior and every
    true detection of each obstacle up to that step."""
    n = len(scenario.obstacles)
    records = []
    for seed in seeds:
        detections = [[] for _ in range(n)]

        def observe(k, state, estimates, scan, truth, detections=detections):
            if scan is None:
                return
            origin, z = np.asarray(scan.origin), np.asarray(scan.z, float)
            for j in np.flatnonzero(origin >= 0):
                detections[origin[j]].append((k, *np.asarray(scan.pose, float), *z[j]))

        episode = run_episode(scenario, ProbabilisticAPF(), seed=seed, tracker=make_tracker("ekf"), sensor=sensor,
                              observer=observe)
        err, cov = metrics.position_errors(episode.steps, n)
        truth = np.stack([episode.steps[[f"truth_x_{i + 1}" for i in range(n)]].to_numpy(),
                          episode.steps[[f"truth_y_{i + 1}" for i in range(n)]].to_numpy()], -1)
        steps = np.arange(EVERY, len(err), EVERY)
        best_err = np.full((len(steps), n, 2), np.nan)
        best_cov = np.full((len(steps), n, 2, 2), np.nan)
        for i, prior in enumerate(scenario.obstacles):
            table = np.array(detections[i], float).reshape(-1, 6)
            for row, k in enumerate(steps):
                upto = table[table[:, 0] <= k]
                x, P = batch_map(prior.mean, prior.cov, upto[:, 1:4], upto[:, 4:6], sensor.noise)
                best_err[row, i], best_cov[row, i] = x - truth[k, i], P
        records.append((err[steps], cov[steps], best_err, best_cov))
    return records


def batch_map_summary(records):
    """Per estimator (EKF, batch MAP): RMSE (n,) over the sampled steps, the share of them
    whose ANEES over the runs lies in its two-sided 95 % band (n,), and the errors; and
    the distance between the two estimates (runs, steps, n)."""
    rows = min(len(r[0]) for r in records)
    out = {}
    for label, e_at, c_at in (("EKF", 0, 1), ("batch MAP", 2, 3)):
        err = np.stack([r[e_at][:rows] for r in records])
        cov = np.stack([r[c_at][:rows] for r in records])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            nees = metrics.nees(err, cov)  # (runs, steps, n)
            anees = np.nanmean(nees, axis=0)
        counts = np.sum(np.isfinite(nees), axis=0)
        lo = chi2.ppf(0.025, 2 * counts) / np.maximum(counts, 1)
        hi = chi2.ppf(0.975, 2 * counts) / np.maximum(counts, 1)
        inside = (anees >= lo) & (anees <= hi)
        e2 = np.sum(err**2, axis=-1)
        out[label] = (np.sqrt(np.nanmean(e2, axis=(0, 1))), inside.mean(axis=0), err)
    gap = np.hypot(*(out["EKF"][2] - out["batch MAP"][2]).transpose(3, 0, 1, 2))  # (runs, steps, n)
    return out, gap
