"""What the ANEES-in-band criterion can show: a perfectly consistent filter (linear, exact
model: a static 2-D target with prior N(0, 4 I), its position measured with R = I every
step) over 30 runs and 450 steps, repeated 300 times. The per-step ANEES of 30 runs lies in
its two-sided 95 % band on each step with probability 0.95, but the steps are strongly
correlated (one error carried forward), so the share of steps in band varies widely from
one set of 30 runs to the next. Prints its median, 5–95 % range, and how often it reaches
0.95 and 0.90.

Run: ``.venv/bin/python benchmarks/anees_criterion.py`` (about 10 s).
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2


def share_in_band(rng, runs=30, steps=450) -> float:
    lo, hi = chi2.ppf(0.025, 2 * runs) / runs, chi2.ppf(0.975, 2 * runs) / runs
    x = rng.normal(0.0, 2.0, (runs, 2))
    total = np.zeros((runs, 2))
    nees = np.empty((runs, steps))
    for k in range(steps):
        total += x + rng.normal(0.0, 1.0, (runs, 2))
        P = 1.0 / (0.25 + k + 1)  # posterior variance after k + 1 updates (information form)
        e = P * total - x
        nees[:, k] = (e**2).sum(axis=1) / P
    anees = nees.mean(axis=0)
    return float(np.mean((anees >= lo) & (anees <= hi)))


def main(trials=300):
    rng = np.random.default_rng(0)
    shares = np.array([share_in_band(rng) for _ in range(trials)])
    print(f"a consistent filter, 30 runs x 450 steps, {trials} repetitions: share of steps with ANEES in its "
          f"95 % band: median {np.median(shares):.3f}, 5-95 % {np.quantile(shares, 0.05):.3f}-"
          f"{np.quantile(shares, 0.95):.3f}; reaches 0.95 in {np.mean(shares >= 0.95):.0%}, "
          f"0.90 in {np.mean(shares >= 0.90):.0%} of the repetitions")


if __name__ == "__main__":
    main()
