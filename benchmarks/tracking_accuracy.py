"""Tracking accuracy on case 2 (PAPF path, default sensor): the default EKF beside the
track management before issue 12 (``BEFORE``, tests/tracking_accuracy.py), per obstacle
O1/O2/O3: position RMSE while in view, coverage in view (a confirmed track within 5 m),
the share of steps after the first scan whose ANEES over the runs lies in its two-sided
95 % band, confirmed clutter tracks, track breaks and NIS restarts, on two disjoint seed
sets, with tracks started from the prior map and from measurements (and, with the prior,
the default with ``negative_information``); the UKF beside the EKF; and the default on
two sets of 60 runs (seeds 0-59 and 60-119).

Run: ``.venv/bin/python benchmarks/tracking_accuracy.py`` (about 10 minutes). Prints the
figures the README quotes.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from tracking_accuracy import BEFORE, accuracy, report  # noqa: E402


def main():
    warnings.simplefilter("ignore", RuntimeWarning)  # ANEES of steps no run has an estimate at
    for seeds in (range(0, 30), range(30, 60)):
        for start in ("prior", "measurement"):
            settings = [("before", BEFORE), ("default", {})]
            if start == "prior":  # a prior waiting at the edge of the range is where the misses speak
                settings.append(("negative info", {"negative_information": True}))
            for label, params in settings:
                result = accuracy(seeds, start=start, **params)
                print(report(f"seeds {seeds.start}-{seeds.stop - 1} {start:<11s} {label}", result), flush=True)
    # the UKF beside the EKF, on the same scans
    for tracker in ("ekf", "ukf"):
        print(report(f"seeds 0-29 prior       default {tracker}", accuracy(range(30), tracker=tracker)), flush=True)
    # the default on two sets of 60 runs, to see how far the 30-run figures carry
    for seeds in (range(0, 60), range(60, 120)):
        for start in ("prior", "measurement"):
            print(report(f"seeds {seeds.start}-{seeds.stop - 1} {start:<11s} default", accuracy(seeds, start=start)),
                  flush=True)


if __name__ == "__main__":
    main()
