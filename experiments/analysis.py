"""Grouped summaries of a grid's runs table, with 95 % confidence intervals."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from pipeline.outcomes import OUTCOMES

# (column in the runs table, name in the summary); rates get exact binomial intervals,
# means a percentile bootstrap interval (scipy.stats.bootstrap, seeded).
RATES = (("outcome", "success"), ("entered_danger_zone", "danger_zone"))
MEANS = (("max_p_any", "peak_p"), ("mean_p_any", "mean_p"), ("min_clearance_m", "clearance_m"),
         ("path_length_m", "path_length_m"), ("time_to_goal_s", "time_to_goal_s"))
DEFAULT_BY = ("scenario", "planner.name", "tracker.name")


def rate_interval(successes: int, n: int) -> tuple[float, float]:
    """Clopper–Pearson (exact binomial) 95 % interval."""
    if n == 0:
        return float("nan"), float("nan")
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(confidence_level=0.95, method="exact")
    return float(ci.low), float(ci.high)


BOOTSTRAP_RESAMPLES = 2000


def mean_interval(values: np.ndarray, seed: int = 0) -> tuple[float, float, float]:
    """(mean, low, high): percentile bootstrap 95 % interval of the mean of the finite
    values (``scipy.stats.bootstrap`` with a seeded generator, so a summary is repeatable)."""
    values = np.asarray(values, float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return float("nan"), float("nan"), float("nan")
    mean = float(values.mean())
    if values.size == 1:
        return mean, float("nan"), float("nan")
    if np.all(values == values[0]):
        return mean, mean, mean
    result = stats.bootstrap((values,), np.mean, n_resamples=BOOTSTRAP_RESAMPLES, method="percentile",
                             confidence_level=0.95, rng=np.random.default_rng(seed))
    return mean, float(result.confidence_interval.low), float(result.confidence_interval.high)


def summarize(runs: pd.DataFrame, by=DEFAULT_BY) -> pd.DataFrame:
    """One row per group: runs, failed runs, the rate of each outcome (reached, collided,
    stuck, oscillating, timeout), and per metric its value and 95 % interval (``<name>``,
    ``<name>_lo``, ``<name>_hi``). Runs with status "error" are counted, not averaged."""
    by = [c for c in by if c in runs.columns]
    missing = [c for c in by if c not in runs.columns]
    if missing:
        raise ValueError(f"unknown grouping columns {missing}; columns: {', '.join(runs.columns)}")
    rows = []
    groups = runs.groupby(by, sort=False, dropna=False) if by else [((), runs)]
    for key, group in groups:
        key = key if isinstance(key, tuple) else (key,)
        ok = group[group["status"] == "ok"]
        row = dict(zip(by, key))
        row["runs"] = int(len(group))
        row["errors"] = int((group["status"] != "ok").sum())
        rates = []  # (name, boolean series)
        if "outcome" in ok:
            rates += [(label, ok["outcome"] == label) for label in OUTCOMES]
        rates += [(name, ok[column] == "reached" if column == "outcome" else ok[column].astype(bool))
                  for column, name in RATES if column in ok]
        for name, flags in rates:
            hits = int(flags.sum())
            lo, hi = rate_interval(hits, len(ok))
            row[f"{name}_rate"], row[f"{name}_rate_lo"], row[f"{name}_rate_hi"] = (
                hits / len(ok) if len(ok) else float("nan"), lo, hi)
        for column, name in MEANS:
            if column not in ok:
                continue
            values = ok[column] if column != "time_to_goal_s" else ok.loc[ok["outcome"] == "reached", column]
            row[name], row[f"{name}_lo"], row[f"{name}_hi"] = mean_interval(values.to_numpy(float))
        rows.append(row)
    return pd.DataFrame(rows)


def paired_difference(runs: pd.DataFrame, a: str, b: str, metric: str = "max_p_any", column="planner.name"):
    """Paired comparison of two values of ``column`` (default two planners) on common
    worlds: runs that agree on every other parameter and the replicate share their seed,
    so each pair sees the same world and noise. Returns a table per scenario of the mean
    difference a − b of ``metric``, its 95 % bootstrap interval and the number of pairs."""
    if metric not in runs.columns:
        raise ValueError(f"unknown metric {metric!r}")
    ok = runs[runs["status"] == "ok"]
    params = [c for c in ok.columns if "." in c or c == "scenario"]
    keys = [c for c in params if c != column] + ["replicate"]
    values = pd.to_numeric(ok[metric], errors="coerce").astype(float)  # booleans count as 0/1
    if values.isna().all():
        raise ValueError(f"metric {metric!r} is not numeric")
    ok = ok.assign(**{metric: values})
    left = ok[ok[column] == a].set_index(keys)[metric]
    right = ok[ok[column] == b].set_index(keys)[metric]
    joined = pd.concat([left.rename("a"), right.rename("b")], axis=1, join="inner").dropna()
    if joined.empty:
        raise ValueError(f"no common runs of {column} = {a!r} and {b!r}")
    joined = joined.reset_index()
    rows = []
    for scenario, group in joined.groupby("scenario", sort=False):
        diff = (group["a"] - group["b"]).to_numpy()
        mean, lo, hi = mean_interval(diff)
        rows.append({"scenario": scenario, "metric": metric, "a": a, "b": b, "pairs": int(len(diff)),
                     "mean_difference": mean, "lo": lo, "hi": hi})
    return pd.DataFrame(rows)


def calibration_table(steps: pd.DataFrame, danger_radius: float = 5.0, bins: int = 10, by_run=None) -> pd.DataFrame:
    """Reliability of the predicted probability of collision (the check the paper could not
    make): per bin of predicted p_i (one per obstacle and step, from the estimates the
    planner saw), the mean prediction and the observed frequency with which that obstacle's
    true position was inside the danger zone, with an exact binomial interval.

    Steps of one run are strongly correlated (the truth is one draw per run), so the
    interval counts each (run, obstacle) once per bin: ``runs`` is that number and the
    frequency is the mean over them of the per-run frequencies.
    """
    n = sum(1 for c in steps.columns if c.startswith("truth_x_"))
    frames = []
    for i in range(1, n + 1):
        if f"p_{i}" not in steps:
            continue
        d = np.hypot(steps["x"] - steps[f"truth_x_{i}"], steps["y"] - steps[f"truth_y_{i}"])
        frames.append(pd.DataFrame({"run_id": steps["run_id"], "obstacle": i, "p": steps[f"p_{i}"],
                                    "inside": (d <= danger_radius).astype(float)}))
    table = pd.concat(frames, ignore_index=True).dropna(subset=["p"])
    edges = np.linspace(0.0, 1.0, bins + 1)
    table["bin"] = np.clip(np.digitize(table["p"], edges) - 1, 0, bins - 1)
    per_run = table.groupby(["bin", "run_id", "obstacle"]).agg(p=("p", "mean"), inside=("inside", "mean")).reset_index()
    rows = []
    for b, group in per_run.groupby("bin"):
        k = len(group)
        hits = float(group["inside"].sum())
        lo, hi = rate_interval(int(round(hits)), k)
        rows.append({"bin_lo": edges[b], "bin_hi": edges[b + 1], "runs": k, "predicted": float(group["p"].mean()),
                     "observed": hits / k, "observed_lo": lo, "observed_hi": hi})
    return pd.DataFrame(rows)
