"""The tracker's consistency beside the best estimate its scans allow: on case 2 (PAPF path,
default sensor, the default EKF started from the prior map), every obstacle's estimate at
every 5th step is set beside the batch maximum a posteriori estimate from the prior and
*every true detection* of that obstacle up to that step (the scan's own labels: no
association, no clutter, no missed update), found by Gauss–Newton on the range–bearing
model with its Laplace covariance. No filter that sees those scans up to that step can do
better under the model; if it too leaves the ANEES outside its 95 % band on the same
steps, the shortfall belongs to the drawn noise, not to the tracker.

Prints per obstacle O1/O2/O3: position RMSE at the sampled steps, the share of sampled
steps whose ANEES over the runs lies in its two-sided 95 % band, and the median and largest
distance between the two estimates, for two disjoint sets of 30 seeds.

Run: ``.venv/bin/python benchmarks/optimal_estimate_peer.py`` (about 2 minutes).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.stats import chi2

from papf.pipeline import get_scenario, metrics, run_episode
from papf.planning.planners import ProbabilisticAPF
from papf.tracking import RangeBearingSensor
from papf.tracking.registry import make_tracker

EVERY = 5  # sampled steps
ITERATIONS = 8  # Gauss–Newton from the prior mean


def _wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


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
        y_b = _wrap(z[:, 1] - (np.arctan2(d[:, 1], d[:, 0]) - poses[:, 2]))
        hr = d / r[:, None]  # ∂r/∂x
        hb = np.stack([-d[:, 1], d[:, 0]], axis=1) / r2[:, None]  # ∂b/∂x
        info = prior_info + info_r * hr.T @ hr + info_b * hb.T @ hb
        grad = prior_info @ (mean - x) + info_r * hr.T @ y_r + info_b * hb.T @ y_b
        x = x + np.linalg.solve(info, grad)
    return x, np.linalg.inv(info)


def run(seeds, scenario, sensor):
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


def summary(records):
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


def main():
    scenario, sensor = get_scenario("paper-case2"), RangeBearingSensor()
    for seeds in (range(0, 30), range(30, 60)):
        out, gap = summary(run(seeds, scenario, sensor))
        print(f"seeds {seeds.start}-{seeds.stop - 1}, every {EVERY}th step, O1/O2/O3")
        for label, (rmse, band, _) in out.items():
            print(f"  {label:<10s} RMSE {'/'.join(f'{v:.3f}' for v in rmse)} m   ANEES in band "
                  f"{'/'.join(f'{v:.2f}' for v in band)}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            median, largest = np.nanmedian(gap, axis=(0, 1)), np.nanmax(gap, axis=(0, 1))
        print(f"  |EKF - batch MAP| at the sampled steps: median {'/'.join(f'{v * 1e3:.1f}' for v in median)} mm, "
              f"largest {'/'.join(f'{v:.3f}' for v in largest)} m")


if __name__ == "__main__":
    main()
