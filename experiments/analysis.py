"""Grouped summaries of a grid's runs table, with 95 % intervals whose unit is the world.

Runs that share a world (the same ``world_id``: one scenario and replicate, so the same
true obstacles and the same noise) are not independent: every planner, tracker and noise
level of a replicate sees that world. Every interval here therefore comes from a
bootstrap over *worlds*: a resample draws worlds with replacement and keeps all the
runs a group has in each drawn world together; the statistic is the mean over the
resampled runs (a ratio of sums, so a world with more runs in the group weighs more, as
it does in the estimate). Percentile intervals, seeded, vectorised over resamples and
metrics. A rate that is 0 (or 1) in every world gets the exact binomial interval with the
number of worlds as its n (a bootstrap would give a zero-width interval).
"""

from __future__ import annotations

import warnings
import zlib

import numpy as np
import pandas as pd

from papf.pipeline.outcomes import OUTCOMES
from papf.pipeline.schema import SUMMARY

CONFIDENCE = 0.95
BOOTSTRAP_RESAMPLES = 2000
# the statistics of a summary, as papf.pipeline.schema declares them: rates (share of the
# finished runs), means over the finished runs, and means over the runs that reached the
# goal only (a stuck run's chattering is no path)
RATES = tuple((s.name.removesuffix("_rate"), s.column) for s in SUMMARY if s.kind == "rate")
MEANS = tuple((s.column, s.name) for s in SUMMARY if s.kind == "mean")
REACHED_MEANS = tuple((s.column, s.name) for s in SUMMARY if s.kind == "reached mean")
QUANTILES = ((0.05, "clearance_q05_m"), (0.5, "clearance_q50_m"))
DEFAULT_BY = ("scenario", "planner.name", "tracker.name")
# the exact rate of a deterministic cell: the prior risk of its path (papf.pipeline.path_risk)
EXACT = (("danger_zone_rate_exact", "prior_danger_p"), ("collided_rate_exact", "prior_collision_p"))
_MATCH = 1e-9  # the prior risks of one cell's uncollided runs agree to this, or it is not deterministic


def rate_interval(successes: int, n: int) -> tuple[float, float]:
    """Clopper–Pearson (exact binomial) 95 % interval."""
    if n == 0:
        return float("nan"), float("nan")
    from scipy import stats  # (a second to import: only the commands that summarise pay it)

    ci = stats.binomtest(int(successes), int(n)).proportion_ci(confidence_level=CONFIDENCE, method="exact")
    return float(ci.low), float(ci.high)


def _generator(seed: int, key) -> np.random.Generator:
    """A group's own stream: its intervals do not depend on which other groups exist."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(zlib.crc32(repr(key).encode()),)))


def _resample_counts(worlds: int, resamples: int, rng: np.random.Generator, block: int = 10_000_000):
    """Blocks of (b, worlds) multiplicities: each row a draw of ``worlds`` worlds with replacement."""
    rows = max(1, min(resamples, block // max(worlds, 1)))
    done = 0
    while done < resamples:
        b = min(rows, resamples - done)
        picks = rng.integers(0, worlds, size=(b, worlds)) + (np.arange(b) * worlds)[:, None]
        yield np.bincount(picks.ravel(), minlength=b * worlds).reshape(b, worlds).astype(float)
        done += b


def world_bootstrap(sums: np.ndarray, counts: np.ndarray, *, rng: np.random.Generator,
                    resamples: int = BOOTSTRAP_RESAMPLES, rates=None):
    """(estimate, lo, hi), each (metrics,), of the mean over runs of several metrics, from
    per-world ``sums`` and ``counts`` of shape (worlds, metrics): a percentile bootstrap
    over worlds. ``rates`` (metrics,) marks 0/1 metrics, whose degenerate intervals are
    exact binomial ones over the worlds that have runs."""
    sums = np.asarray(sums, float).reshape(len(sums), -1)
    counts = np.asarray(counts, float).reshape(sums.shape)
    total = counts.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        estimate = sums.sum(axis=0) / total
        draws = []
        for weights in _resample_counts(len(sums), resamples, rng):
            draws.append((weights @ sums) / (weights @ counts))
    draws = np.concatenate(draws) if draws else np.full((0, sums.shape[1]), np.nan)
    tail = (1 - CONFIDENCE) / 2 * 100
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN column: its interval is NaN
        lo, hi = np.nanpercentile(draws, [tail, 100 - tail], axis=0) if len(draws) else (estimate * np.nan,) * 2
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    worlds = (counts > 0).sum(axis=0)
    lo[worlds < 2], hi[worlds < 2] = np.nan, np.nan
    with np.errstate(invalid="ignore", divide="ignore"):
        per_world = sums / counts
    for m in range(sums.shape[1]):  # every world gives the same value: so does every resample
        have = counts[:, m] > 0
        if have.sum() >= 2 and np.ptp(per_world[have, m]) == 0:
            lo[m] = hi[m] = estimate[m]
    if rates is not None:
        for m in np.flatnonzero(np.asarray(rates, bool)):
            have = counts[:, m] > 0
            if not have.any():
                continue
            if np.all(per_world[have, m] == 0) or np.all(per_world[have, m] == 1):
                k = int(round(per_world[have, m][0])) * int(have.sum())
                lo[m], hi[m] = rate_interval(k, int(have.sum()))
    return estimate, lo, hi


def mean_interval(values, worlds=None, seed: int = 0) -> tuple[float, float, float]:
    """(mean, low, high) of the finite ``values`` with a 95 % percentile bootstrap interval
    over ``worlds`` (one label per value; default: every value its own world)."""
    values = np.asarray(values, float)
    labels = np.arange(values.size) if worlds is None else np.asarray(worlds)
    keep = np.isfinite(values)
    values, labels = values[keep], labels[keep]
    if values.size == 0:
        return float("nan"), float("nan"), float("nan")
    codes, index = np.unique(labels, return_inverse=True)
    sums = np.bincount(index, weights=values, minlength=len(codes))
    counts = np.bincount(index, minlength=len(codes)).astype(float)
    estimate, lo, hi = world_bootstrap(sums[:, None], counts[:, None], rng=np.random.default_rng(seed))
    return float(estimate[0]), float(lo[0]), float(hi[0])


def _numeric(series: pd.Series) -> pd.Series:
    """A metric as numbers (booleans as 0/1); ValueError if it is not a metric."""
    values = pd.to_numeric(series, errors="coerce")
    if values.notna().sum() == 0 and series.notna().any():
        raise ValueError(f"metric {series.name!r} is not numeric")
    return values.astype(float)


def _metric_frame(ok: pd.DataFrame) -> tuple[pd.DataFrame, list[str], list[bool]]:
    """The per-run values that the summary averages: one column per summary name."""
    columns, names, rates = {}, [], []
    reached = ok["outcome"] == "reached" if "outcome" in ok else None
    if reached is not None:
        for label in OUTCOMES:
            columns[f"{label}_rate"] = (ok["outcome"] == label).astype(float)
            names.append(f"{label}_rate")
            rates.append(True)
        columns["success_rate"] = reached.astype(float)
        names.append("success_rate")
        rates.append(True)
    for name, column in RATES:
        if column in ok:
            columns[f"{name}_rate"] = _numeric(ok[column])
            names.append(f"{name}_rate")
            rates.append(True)
    for column, name in MEANS:
        if column in ok:
            columns[name] = _numeric(ok[column])
            names.append(name)
            rates.append(False)
    for column, name in REACHED_MEANS:
        if column in ok and reached is not None:
            columns[name] = _numeric(ok[column]).where(reached)
            names.append(name)
            rates.append(False)
    return pd.DataFrame(columns, index=ok.index), names, rates


def exact_rates(group: pd.DataFrame) -> dict:
    """The population danger-zone and collision rates of a group whose every cell has a
    path that does not depend on the world (``deterministic_path``): per cell, the prior
    risk of the path its uncollided runs drove (a collided run's path is a prefix of it),
    averaged over cells by runs. NaN for any other group."""
    out = {name: float("nan") for name, _ in EXACT}
    needed = {"deterministic_path", "cell_id", "outcome"} | {column for _, column in EXACT}
    if not needed <= set(group.columns) or group.empty or not group["deterministic_path"].astype(bool).all():
        return out
    for name, column in EXACT:
        values, weights = [], []
        for _, cell in group.groupby("cell_id", sort=False):
            full = cell.loc[cell["outcome"] != "collided", column].to_numpy(float)
            if full.size == 0 or not np.all(np.isfinite(full)) or np.ptp(full) > _MATCH:
                return {name: float("nan") for name, _ in EXACT}
            values.append(full[0])
            weights.append(len(cell))
        out[name] = float(np.average(values, weights=weights))
    return out


def summarize(runs: pd.DataFrame, by=DEFAULT_BY, *, seed: int = 0, resamples: int = BOOTSTRAP_RESAMPLES) -> pd.DataFrame:
    """One row per group: ``runs``, ``worlds`` (distinct ``world_id``), ``errors``, the rate
    of each outcome and of the danger zone, the means of the safety and risk metrics over
    finished runs, path length and time to goal over the runs that reached the goal
    (``reached_runs`` of them), SPL, clearance quantiles, and for deterministic cells the
    exact rates. Each value ``<name>`` has a 95 % interval ``<name>_lo``, ``<name>_hi``
    from a bootstrap over worlds (module docstring). Runs with status "error" are counted,
    not averaged."""
    by = list(by)
    missing = [c for c in by if c not in runs.columns]
    if missing:
        raise ValueError(f"unknown grouping columns {missing}; columns: {', '.join(runs.columns)}")
    runs = runs if "world_id" in runs else runs.assign(world_id=runs["run_id"])  # tables of older papf
    gid = runs.groupby(by, sort=False, dropna=False).ngroup() if by else pd.Series(0, index=runs.index)
    runs = runs.assign(_group=gid.to_numpy())
    ok = runs[runs["status"] == "ok"]
    values, names, rates = _metric_frame(ok)
    present = values.notna()
    frame = pd.concat([ok[["_group", "world_id"]], values.where(present, 0.0),
                       present.astype(float).add_suffix("__n")], axis=1)
    per_world = frame.groupby(["_group", "world_id"], sort=False).sum()
    world_parts = {g: part for g, part in per_world.groupby(level=0, sort=False)}
    ok_parts = {g: part for g, part in ok.groupby("_group", sort=False)}
    rows = []
    for g, group_runs in runs.groupby("_group", sort=True):
        first = group_runs.iloc[0]
        row = {c: first[c] for c in by}
        row.update(runs=int(len(group_runs)), worlds=int(group_runs["world_id"].nunique()),
                   errors=int((group_runs["status"] != "ok").sum()))
        group = ok_parts.get(g)
        if group is not None:
            table = world_parts[g]
            key = tuple(row[c] for c in by)
            estimate, lo, hi = world_bootstrap(table[names].to_numpy(float),
                                               table[[f"{n}__n" for n in names]].to_numpy(float),
                                               rng=_generator(seed, key), resamples=resamples, rates=rates)
            for j, name in enumerate(names):
                row[name], row[f"{name}_lo"], row[f"{name}_hi"] = float(estimate[j]), float(lo[j]), float(hi[j])
            if "outcome" in group:
                row["reached_runs"] = int((group["outcome"] == "reached").sum())
            if "min_clearance_m" in group:
                clearance = group["min_clearance_m"].to_numpy(float)
                clearance = clearance[np.isfinite(clearance)]
                for q, name in QUANTILES:
                    row[name] = float(np.quantile(clearance, q)) if clearance.size else float("nan")
            row.update(exact_rates(group))
        rows.append(row)
    return pd.DataFrame(rows)


def parameter_columns(runs: pd.DataFrame) -> list[str]:
    """The columns of a runs table that say what ran: ``scenario`` and the dotted ones."""
    return [c for c in runs.columns if c == "scenario" or "." in c]


def _key(frame: pd.DataFrame, columns: list[str]) -> pd.Series:
    """One integer key per row: rows with equal values in ``columns`` (NaN equal to NaN)
    share it."""
    if not columns:
        return pd.Series(0, index=frame.index)
    return frame.groupby(columns, sort=False, dropna=False).ngroup()


def _telling(frame: pd.DataFrame, columns: list[str]) -> list[str]:
    """The columns that tell rows apart, leaving out those that another kept column
    already determines (``tracker.filter`` once ``tracker.name`` is there); names first."""
    ordered = sorted(columns, key=lambda c: not c.endswith(".name"))
    kept: list[str] = []
    for c in ordered:
        if frame[c].nunique(dropna=False) < 2:
            continue
        if kept and (frame.groupby(kept, dropna=False)[c].nunique(dropna=False) <= 1).all():
            continue
        kept.append(c)
    return kept


def paired_difference(runs: pd.DataFrame, a, b, metric: str = "max_p_any", column="planner.name", *,
                      pool: bool = False, seed: int = 0, resamples: int = BOOTSTRAP_RESAMPLES) -> pd.DataFrame:
    """Paired comparison of two values of ``column`` (default two planners): a pair is two
    runs of one world (``world_id``) whose every other parameter is equal (one cell of the
    comparison; comparing ``<stage>.name``, the two stages' own parameters are theirs).
    One row per cell of the comparison, the parameters that tell the cells apart, the
    mean difference a − b of ``metric`` (booleans count as 0/1), its 95 % interval from a
    bootstrap over worlds, and the number of pairs and worlds. ``pool=True`` pools the
    cells of each scenario (``cells`` says how many), still resampling worlds."""
    if metric not in runs.columns:
        raise ValueError(f"unknown metric {metric!r}")
    if column not in runs.columns:
        raise ValueError(f"unknown column {column!r}")
    runs = runs if "world_id" in runs else runs.assign(world_id=runs["scenario"].astype(str) + ":" +
                                                       runs["replicate"].astype(str))
    ok = runs[runs["status"] == "ok"]
    values = _numeric(ok[metric])
    params = parameter_columns(ok)
    if column.endswith(".name"):  # the stages' own parameters (a tracker's sensor is its own too)
        prefixes = (column[:-len("name")],) + (("sensor.",) if column == "tracker.name" else ())
        own = [c for c in params if c.startswith(prefixes)]
    else:
        own = [column]
    others = [c for c in params if c not in own]
    mine = [c for c in own if c != column]
    frame = pd.DataFrame({"cell": _key(ok, others), "world": ok["world_id"].astype(str), "value": values,
                          "own": _key(ok, mine), "side": ok[column]}, index=ok.index)
    frame = pd.concat([frame, ok[others + mine]], axis=1)
    left = frame[frame["side"] == a].drop(columns="side")
    right = frame[frame["side"] == b][["cell", "world", "own", "value"] + mine]
    pairs = left.merge(right, on=["cell", "world"], suffixes=(" (a)", " (b)"))
    pairs = pairs.dropna(subset=["value (a)", "value (b)"])
    if pairs.empty:
        raise ValueError(f"no common worlds of {column} = {a!r} and {b!r} with every other parameter equal")
    pairs["diff"] = pairs["value (a)"] - pairs["value (b)"]
    varying = _telling(pairs, [c for c in others if c != "scenario"])
    varying += _telling(pairs, [f"{c} ({side})" for c in mine for side in "ab"])
    groups = ["scenario"] if pool else ["cell", "own (a)", "own (b)"]
    rows = []
    for key, group in pairs.groupby(groups, sort=False):
        per_world = group.groupby("world", sort=False)["diff"].agg(["sum", "count"])
        estimate, lo, hi = world_bootstrap(per_world[["sum"]].to_numpy(), per_world[["count"]].to_numpy(),
                                           rng=_generator(seed, key), resamples=resamples)
        row = {"scenario": group["scenario"].iloc[0]}
        if not pool:
            row.update({c: group[c].iloc[0] for c in varying})
        row.update({"metric": metric, "a": a, "b": b, "cells": int(group[["cell", "own (a)", "own (b)"]].drop_duplicates().shape[0]),
                    "pairs": int(len(group)), "worlds": int(len(per_world)),
                    "mean_difference": float(estimate[0]), "lo": float(lo[0]), "hi": float(hi[0])})
        rows.append(row)
    return pd.DataFrame(rows)


def calibration_table(steps: pd.DataFrame, danger_radius: float = 5.0, bins: int = 10) -> pd.DataFrame:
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


# --- difficulty: outcomes against a world descriptor ---------------------------------------

DIFFICULTY = ("detour_ratio", "narrowest_gap_rs", "obstacle_density")


def difficulty_table(runs: pd.DataFrame, descriptor: str = "detour_ratio", bins: int = 4, *,
                     seed: int = 0) -> pd.DataFrame:
    """Outcomes against how hard the world is: per tracker, planner and bin of a world
    descriptor (``detour_ratio``, ``narrowest_gap_rs``, ``obstacle_density``, ...; quantile
    bins over the worlds, each world counted once), the number of worlds and runs, the
    success rate (reached), the mean violation depth and the mean SPL against the shortest
    safe path (``spl_safe``), each with a 95 % bootstrap interval over worlds. Worlds whose
    descriptor is NaN (no safe path, no gap) are left out of the bins."""
    if descriptor not in runs.columns:
        raise ValueError(f"unknown descriptor {descriptor!r}; the runs hold "
                         f"{', '.join(c for c in DIFFICULTY if c in runs.columns) or 'none'}")
    if isinstance(bins, bool) or int(bins) != bins or bins < 1:
        raise ValueError(f"bins must be a positive integer, got {bins!r}")
    ok = runs[(runs["status"] == "ok") & np.isfinite(_numeric(runs[descriptor]))].copy()
    ok[descriptor] = _numeric(ok[descriptor])
    per_world = ok.groupby("world_id")[descriptor].first()
    columns = ["tracker.name", "planner.name", "bin", "bin_lo", "bin_hi", "descriptor_mean", "worlds", "runs"]
    metrics = (("success", lambda g: (g["outcome"] == "reached").astype(float)),
               ("violation_depth_m", lambda g: _numeric(g["violation_depth_m"])),
               ("spl_safe", lambda g: _numeric(g["spl_safe"])))
    for name, _ in metrics:
        columns += [name, f"{name}_lo", f"{name}_hi"]
    if per_world.nunique() < 2:
        return pd.DataFrame(columns=columns)
    edges = np.unique(np.quantile(per_world.to_numpy(), np.linspace(0.0, 1.0, int(bins) + 1)))
    ok["bin"] = np.clip(np.searchsorted(edges, ok[descriptor].to_numpy(), side="right") - 1, 0, len(edges) - 2)
    rows = []
    for (tracker, planner, b), group in ok.groupby(["tracker.name", "planner.name", "bin"], sort=True):
        worlds = group["world_id"].to_numpy()
        row = {"tracker.name": tracker, "planner.name": planner, "bin": int(b), "bin_lo": float(edges[b]),
               "bin_hi": float(edges[b + 1]), "descriptor_mean": float(group[descriptor].mean()),
               "worlds": int(len(set(worlds))), "runs": int(len(group))}
        for name, values in metrics:
            row[name], row[f"{name}_lo"], row[f"{name}_hi"] = mean_interval(values(group).to_numpy(float), worlds, seed)
        rows.append(row)
    return pd.DataFrame(rows, columns=columns)
