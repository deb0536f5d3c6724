"""Filter consistency as tracking engineers check it (seeded; CI runs these).

NEES: over N = 100 Monte Carlo runs of the paper's case 2 with the default sensor
(σ_r = 0.5 m, σ_b = 2°, 30 m, 360°, P_d = 0.95, λ = 0.5 clutter per scan), truth drawn
from the prior each run, the average position NEES of each obstacle at each step
(over the runs in which a confirmed track follows it) must lie inside the two-sided 95 %
band of a χ² with 2·N_k degrees of freedom divided by N_k (N_k = 100: [1.63, 2.41]), on at
least 90 % of the (step, obstacle) pairs after the first scan.

NIS: the time-averaged NIS of a single long run, over its K updates, must lie inside the
two-sided 95 % band of χ²(2K)/K.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from scipy.stats import chi2

from papf.pipeline import get_scenario, run_episode
from papf.pipeline.metrics import nees, position_errors
from papf.planning.planners import ProbabilisticAPF
from papf.tracking import make_tracker

RUNS = 100
STEPS = 250  # 25 s of case 2: the approach and the pass between O1 and O2, O3 coming into range


def _nees_of_run(args):
    name, seed = args
    episode = run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=seed, tracker=make_tracker(name),
                          max_steps=STEPS)
    err, cov = position_errors(episode.steps, 3)
    out = np.full((STEPS + 1, 3), np.nan)
    values = nees(err, cov)
    out[: len(values)] = values
    return out


@pytest.mark.statistical
@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_average_nees_inside_the_chi_square_band(name):
    with ProcessPoolExecutor(max_workers=2) as pool:
        table = np.array(list(pool.map(_nees_of_run, [(name, seed) for seed in range(RUNS)])))
    after_first_scan = table[:, 1:, :]  # the default sensor scans at step 0
    count = np.sum(np.isfinite(after_first_scan), axis=0)
    average = np.nanmean(after_first_scan, axis=0)
    lo, hi = chi2.ppf(0.025, 2 * count) / count, chi2.ppf(0.975, 2 * count) / count
    inside = (average >= lo) & (average <= hi)
    assert count.min() >= 90  # a confirmed track follows each obstacle in nearly every run
    assert inside.mean() >= 0.90, (inside.mean(), np.nanmean(average))


@pytest.mark.statistical
@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_time_averaged_nis_of_one_long_run_inside_its_band(name):
    tracker = make_tracker(name)
    run_episode(get_scenario("paper-case2"), ProbabilisticAPF(), seed=2026, tracker=tracker, max_steps=1000)
    nis = np.array(tracker.nis)
    k = len(nis)
    lo, hi = chi2.ppf(0.025, 2 * k) / k, chi2.ppf(0.975, 2 * k) / k
    assert k > 1000
    assert lo <= nis.mean() <= hi, (nis.mean(), lo, hi)
