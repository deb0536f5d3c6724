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

import sys
import warnings
from pathlib import Path

import numpy as np

from papf.pipeline import get_scenario
from papf.tracking import RangeBearingSensor

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from tracking_accuracy import EVERY, batch_map_summary, beside_batch_map  # noqa: E402


def main():
    scenario, sensor = get_scenario("paper-case2"), RangeBearingSensor()
    for seeds in (range(0, 30), range(30, 60)):
        out, gap = batch_map_summary(beside_batch_map(seeds, scenario, sensor))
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
