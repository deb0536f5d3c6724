"""Standard figures of a grid: a metric against each numeric axis, one line per planner,
with 95 % intervals. Imports matplotlib, like the paper figures."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from papf.experiments.analysis import DIFFICULTY, difficulty_table, exact_rates, mean_interval  # noqa: E402
from papf.experiments.figures import save_figure  # noqa: E402


def _axis_panels(runs):
    """((tracker, axis, other axes), runs) for every numeric parameter that varies among the
    runs of one tracker: one figure each, one line per planner and value of the other
    varying parameters."""
    for tracker, part in runs.groupby("tracker.name", sort=False):
        varying = [c for c in part.columns if "." in c and part[c].dtype.kind in "fi" and part[c].nunique() > 1]
        for axis in varying:
            yield (tracker, axis, [c for c in varying if c != axis]), part


# metrics whose population rate a deterministic cell has exactly (papf.experiments.analysis)
_EXACT = {"entered_danger_zone": "danger_zone_rate_exact", "collided": "collided_rate_exact"}


def _world_mean(runs, metric):
    """(mean, lo, hi) of a metric over runs, the interval from a bootstrap over worlds."""
    worlds = runs["world_id"].to_numpy() if "world_id" in runs else None
    return mean_interval(runs[metric].to_numpy(float), worlds)


def reliability_diagram(steps, runs, out: Path, danger_radius=5.0) -> list[Path]:
    """Predicted probability of collision against the observed frequency, per tracker."""
    from papf.experiments.analysis import calibration_table

    files = []
    trackers = runs.set_index("run_id")["tracker.name"]
    for tracker, ids in trackers.groupby(trackers):
        part = steps[steps["run_id"].isin(set(ids.index))]
        table = calibration_table(part, danger_radius)
        fig, ax = plt.subplots(figsize=(4.8, 4.6))
        ax.plot([0, 1], [0, 1], "k:", lw=1, label="perfect calibration")
        err = np.array([table["observed"] - table["observed_lo"], table["observed_hi"] - table["observed"]])
        ax.errorbar(table["predicted"], table["observed"], yerr=err, fmt="o-", capsize=3, label="observed (95 % CI)")
        ax.set(xlim=(0, 1), ylim=(0, 1), xlabel="predicted p_i", ylabel="frequency of the true obstacle in the danger zone",
               title=f"reliability, tracker {tracker}")
        ax.legend(fontsize=8)
        files.append(save_figure(fig, out / f"reliability_{tracker}.png", dpi=110))
    return files


FIGURE_GROUPS = ("scenarios", "difficulty", "reliability")


def grid_figures(runs, out: Path, *, metric="max_p_any", steps=None, groups=FIGURE_GROUPS) -> list[Path]:
    """Per scenario: one PNG per tracker and numeric parameter that varies (the metric
    against it, one line per planner, 95 % intervals over worlds), and a bar chart of the metric by
    planner and tracker; then the difficulty curves (:func:`difficulty_figures`) and, with
    ``steps``, the reliability diagrams; returns the paths. ``groups`` draws some of these
    only (a subset of :data:`FIGURE_GROUPS`), for processes that share the drawing."""
    unknown = sorted(set(groups) - set(FIGURE_GROUPS))
    if unknown:
        raise ValueError(f"unknown figure group(s) {', '.join(unknown)}; known: {', '.join(FIGURE_GROUPS)}")
    if metric not in runs.columns:
        raise ValueError(f"unknown metric {metric!r}; numeric columns: "
                         f"{', '.join(c for c in runs.columns if runs[c].dtype.kind in 'fi')}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ok = runs[runs["status"] == "ok"]
    files = []
    for scenario, sub in ok.groupby("scenario", sort=False) if "scenarios" in groups else ():
        for (tracker, axis, others), part in _axis_panels(sub):
            fig, ax = plt.subplots(figsize=(6, 4))
            for key, group in part.groupby(["planner.name", *others], sort=False, dropna=False):
                key = key if isinstance(key, tuple) else (key,)
                planner = ", ".join([str(key[0])] + [f"{o}={v:g}" for o, v in zip(others, key[1:])])
                xs = sorted(group[axis].unique())
                stats = [_world_mean(group[group[axis] == x], metric) for x in xs]
                mean = np.array([s[0] for s in stats])
                lo = np.array([s[1] for s in stats])
                hi = np.array([s[2] for s in stats])
                line, = ax.plot(xs, mean, marker="o", label=planner)
                ax.fill_between(xs, lo, hi, alpha=0.2)
                if metric in _EXACT:  # a deterministic cell's rate is known: drawn dashed
                    exact = [exact_rates(group[group[axis] == x])[_EXACT[metric]] for x in xs]
                    if np.all(np.isfinite(exact)):
                        ax.plot(xs, exact, ls="--", color=line.get_color(), label=f"{planner} (exact)")
            ax.set(xlabel=axis, ylabel=metric, title=f"{scenario}, tracker {tracker}: {metric} against {axis} (95 % CI)")
            ax.title.set_fontsize(9)
            ax.legend(fontsize=7, framealpha=0.6)
            files.append(save_figure(fig, out / f"{scenario}_{tracker}_{metric}_vs_{axis}.png", dpi=110))
        fig, ax = plt.subplots(figsize=(7, 4))
        labels, means, errors = [], [], []
        for key, group in sub.groupby(["planner.name", "tracker.name"], sort=False):
            m, lo, hi = _world_mean(group, metric)
            labels.append(" / ".join(key))
            means.append(m)
            errors.append([max(0.0, m - lo) if np.isfinite(lo) else 0.0, max(0.0, hi - m) if np.isfinite(hi) else 0.0])
        ax.bar(range(len(labels)), means, yerr=np.array(errors).T, capsize=3)
        ax.set_xticks(range(len(labels)), labels, rotation=45, ha="right", fontsize=8)
        ax.set(ylabel=metric, title=f"{scenario}: {metric} by planner / tracker (95 % CI)")
        files.append(save_figure(fig, out / f"{scenario}_{metric}_by_stage.png", dpi=110))
    if "difficulty" in groups:
        files += difficulty_figures(ok, out)
    if "reliability" in groups and steps is not None and len(steps):
        files += reliability_diagram(steps, ok, out)
    return files


DIFFICULTY_PANELS = (("success", "success (reached)"), ("violation_depth_m", "violation depth [m]"),
                     ("spl_safe", "SPL (shortest safe path)"))
MIN_WORLDS = 20  # fewer worlds than this make no difficulty curve


def difficulty_figures(runs, out: Path, bins: int = 4) -> list[Path]:
    """Per tracker and world descriptor (detour ratio, narrowest gap, obstacle density):
    success, violation depth and SPL against the descriptor, binned, one line per planner,
    95 % intervals over worlds. Drawn when the runs hold at least MIN_WORLDS worlds."""
    ok = runs[runs["status"] == "ok"]
    if "world_id" not in ok or ok["world_id"].nunique() < MIN_WORLDS:
        return []
    files = []
    for descriptor in DIFFICULTY:
        if descriptor not in ok:
            continue
        table = difficulty_table(ok, descriptor, bins)
        for tracker, part in table.groupby("tracker.name", sort=False):
            if part["bin"].nunique() < 2:
                continue
            fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
            for planner, lines in part.groupby("planner.name", sort=False):
                for ax, (metric, label) in zip(axes, DIFFICULTY_PANELS):
                    line, = ax.plot(lines["descriptor_mean"], lines[metric], marker="o", label=planner)
                    ax.fill_between(lines["descriptor_mean"], lines[f"{metric}_lo"], lines[f"{metric}_hi"],
                                    alpha=0.15, color=line.get_color())
                    ax.set(xlabel=descriptor, ylabel=label)
            axes[0].legend(fontsize=7, framealpha=0.6)
            fig.suptitle(f"tracker {tracker}: outcomes against {descriptor} ({bins} bins of worlds, 95 % CI over worlds)",
                         fontsize=9)
            files.append(save_figure(fig, out / f"difficulty_{tracker}_vs_{descriptor}.png", dpi=110))
    return files
