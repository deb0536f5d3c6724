"""What the soft update (``KalmanTracker(soft_update=True)``, issue 12) does on case 2, the
figures the README quotes about it:

- how far the weights of the updates fall short of 1 (5 runs of the PAPF path, seeds 0-4);
- the world of seed 54, where O3's broad prior took a clutter detection beyond the range:
  O3's track error with hard and with soft updates, the scans it stayed more than 4 m off
  (and how many of them in view), and its error at the first scans in view;
- where O2's ANEES leaves its 95 % band on seeds 0-29 (prior start): the steps, the ANEES
  there, and the runs whose NEES carries it, with their closest approach to O2.

Run: ``.venv/bin/python benchmarks/soft_update.py`` (about 2 minutes).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.stats import chi2

import papf.tracking.trackers as trackers
from papf.pipeline import metrics
from papf.pipeline.episode import run_episode
from papf.pipeline.scenarios import get_scenario
from papf.planning.planners import ProbabilisticAPF
from papf.tracking import RangeBearingSensor, make_tracker

SCENARIO = get_scenario("paper-case2")
SENSOR = RangeBearingSensor()


def episode(seed, **params):
    return run_episode(SCENARIO, ProbabilisticAPF(), seed=seed, tracker=make_tracker("ekf", **params), sensor=SENSOR)


def weights(seeds=range(5)):
    recorded = []
    compute = trackers.association_weights

    def spy(*args, **kwargs):
        out = compute(*args, **kwargs)
        recorded.extend(out.tolist())
        return out

    trackers.association_weights = spy
    try:
        for seed in seeds:
            episode(seed)
    finally:
        trackers.association_weights = compute
    short = 1.0 - np.array(recorded)
    q50, q99 = np.quantile(short, [0.5, 0.99])
    print(f"weights of {len(short):,} updates (seeds {seeds.start}-{seeds.stop - 1}): 1 - weight median {q50:.1e}, "
          f"99 % below {q99:.1e}; {np.mean(short > 1e-2):.2%} above 0.01, largest {short.max():.2f}")


def edge_world(seed=54, obstacle=2):
    for soft in (False, True):
        steps = episode(seed, soft_update=soft).steps
        err, _ = metrics.position_errors(steps, 3)
        error = np.hypot(*err[:, obstacle].T)
        truth = steps[[f"truth_x_{obstacle + 1}", f"truth_y_{obstacle + 1}"]].to_numpy()
        distance = np.hypot(truth[:, 0] - steps["x"].to_numpy(), truth[:, 1] - steps["y"].to_numpy())
        view = distance <= SENSOR.max_range
        off = error > 4.0
        first = int(np.argmax(view))
        print(f"seed {seed}, O{obstacle + 1}, {'soft' if soft else 'hard'} updates: more than 4 m off on {off.sum()} scans "
              f"({(off & view).sum()} in view); error at the first 4 scans in view (from step {first}): "
              + ", ".join(f"{e:.2f}" for e in error[first:first + 4]) + " m")


def o2_band(seeds=range(30), obstacle=1):
    runs, approach = [], []
    for seed in seeds:
        steps = episode(seed).steps
        err, cov = metrics.position_errors(steps, 3)
        runs.append(metrics.nees(err, cov)[:, obstacle])
        truth = steps[[f"truth_x_{obstacle + 1}", f"truth_y_{obstacle + 1}"]].to_numpy()
        approach.append(np.hypot(truth[:, 0] - steps["x"].to_numpy(), truth[:, 1] - steps["y"].to_numpy()))
    rows = min(len(r) for r in runs)
    stack = np.stack([r[:rows] for r in runs])
    anees = np.nanmean(stack, axis=0)
    count = np.sum(np.isfinite(stack), axis=0)
    hi = chi2.ppf(0.975, 2 * count) / np.maximum(count, 1)
    lo = chi2.ppf(0.025, 2 * count) / np.maximum(count, 1)
    out = np.flatnonzero((anees < lo) | (anees > hi))
    out = out[out > 0]
    above = out[anees[out] > hi[out]]
    print(f"O{obstacle + 1}'s ANEES over seeds {seeds.start}-{seeds.stop - 1} (prior start): in band on "
          f"{1 - len(out) / (rows - 1):.3f} of {rows - 1} steps; {len(above)} steps above it, from step "
          f"{above.min() if len(above) else '-'} to {above.max() if len(above) else '-'}, ANEES "
          f"{anees[above].min():.2f}-{anees[above].max():.2f} against an upper edge of {hi[above].min():.2f}")
    if len(above):
        carried = np.nanmean(stack[:, above], axis=1)
        for j in np.argsort(-np.nan_to_num(carried))[:4]:
            print(f"  seed {seeds[j]}: mean NEES {carried[j]:.1f} over those steps, closest approach to "
                  f"O{obstacle + 1} before them {approach[j][:above.max()].min():.1f} m")


def main():
    warnings.simplefilter("ignore", RuntimeWarning)  # ANEES of steps no run has an estimate at
    weights()
    edge_world()
    o2_band()


if __name__ == "__main__":
    main()
