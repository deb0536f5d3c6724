"""The columns of the tables papf writes, declared once: name, dtype, unit, meaning.

``STEP_COLUMNS`` are the per-step table's (:func:`papf.pipeline.episode.run_episode`'s
``steps``), ``RUN_COLUMNS`` the runs table's (its ``summary``), ``GRID_COLUMNS`` what a
grid row adds. The evaluation (:mod:`papf.pipeline.evaluation`) writes them in this order,
the summary of a grid (:mod:`papf.experiments.analysis`) reads ``SUMMARY``, and the
README's tables are printed from here (``python -m papf.pipeline.schema``; a test checks
that they match). A new column is one entry here plus its computation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Column:
    """One column. ``per_obstacle``: one column per true obstacle i = 1 … n, named
    ``name`` with ``{i}`` replaced (consecutive per-obstacle columns repeat together, i
    outermost). ``absent``: the value a stage that does not report the column gets."""

    name: str
    dtype: str  # "float", "int", "bool" or "str"
    unit: str  # "" when it has none
    meaning: str
    per_obstacle: bool = False
    absent: object = None


STEP_COLUMNS = (
    Column("step", "int", "", "step index"),
    Column("t", "float", "s", "time"),
    Column("x", "float", "m", "vehicle position, x"),
    Column("y", "float", "m", "vehicle position, y"),
    Column("heading", "float", "rad", "vehicle heading χ at that step"),
    Column("heading_command", "float", "rad", "the planner's command χ_cmd (eq. (19)); NaN on the final row"),
    Column("p_{i}", "float", "", "probability that obstacle i is in the danger zone, eq. (12), from the estimate "
           "paired with it (NaN when no confirmed track is paired)", per_obstacle=True),
    Column("p_any", "float", "", "1 − Π(1 − p) over every estimate the planner was given (eq. (7)'s union; "
           "clutter tracks included: the planner sees them)"),
    Column("force_x", "float", "", "total force F_total, eq. (18), x"),
    Column("force_y", "float", "", "total force F_total, eq. (18), y"),
    Column("tracks", "int", "", "confirmed tracks handed to the planner"),
    Column("detections", "float", "", "detections in the step's scan (NaN: no scan)"),
    Column("truth_x_{i}", "float", "m", "true position of obstacle i, x", per_obstacle=True),
    Column("truth_y_{i}", "float", "m", "true position of obstacle i, y", per_obstacle=True),
    Column("est_x_{i}", "float", "m", "mean of the confirmed track paired with obstacle i (least total distance, "
           "as OSPA pairs), x; NaN when none", per_obstacle=True),
    Column("est_y_{i}", "float", "m", "the same, y", per_obstacle=True),
    Column("est_sxx_{i}", "float", "m²", "its covariance Σ_xx", per_obstacle=True),
    Column("est_sxy_{i}", "float", "m²", "its covariance Σ_xy", per_obstacle=True),
    Column("est_syy_{i}", "float", "m²", "its covariance Σ_yy", per_obstacle=True),
)

NAN = math.nan

# the columns a tracker reports through ``diagnostics()`` (papf.core.tracker), with the value
# a tracker that does not report one gets
TRACKER_COLUMNS = (
    Column("dropped_measurements", "int", "", "detections dropped as NaN/inf or at zero range (no bearing); "
           "0 for a tracker that does not count them", absent=0),
    Column("repaired_covariances", "int", "", "covariances repaired after losing symmetry or positive "
           "definiteness", absent=0),
    Column("reset_tracks", "int", "", "tracks restarted by the divergence monitor", absent=0),
    Column("nis_mean", "float", "", "mean NIS of the episode's updates", absent=NAN),
    Column("tracker_model", "str", "", "the motion model the tracker used (\"prior\": the oracle's)", absent=None),
)

RUN_COLUMNS = (
    Column("scenario", "str", "", "scenario name"),
    Column("planner", "str", "", "planner name"),
    Column("tracker", "str", "", "tracker name"),
    Column("vehicle", "str", "", "vehicle name"),
    Column("seed", "int", "", "the episode's seed (−1 for a Generator)"),
    Column("outcome", "str", "", "reached, collided, stuck, oscillating or timeout (see Outcomes)"),
    Column("collided", "bool", "", "the outcome as a flag, to average and plot"),
    Column("steps", "int", "", "steps taken"),
    Column("time_to_goal_s", "float", "s", "time to reach the goal; NaN if not reached"),
    Column("final_distance_m", "float", "m", "distance to the goal at the end"),
    Column("path_length_m", "float", "m", "length of the path driven"),
    Column("max_p_any", "float", "", "peak of p_any"),
    Column("mean_p_any", "float", "", "mean of p_any over the steps moved through"),
    Column("integrated_risk_s", "float", "s", "∫ p_any dt"),
    Column("heading_variation_rad", "float", "rad", "Σ|Δχ_cmd|: turning"),
    Column("min_clearance_m", "float", "m", "minimum distance to the true obstacles"),
    Column("time_in_danger_s", "float", "s", "sampling periods with a true obstacle within R_s"),
    Column("entered_danger_zone", "bool", "", "a true obstacle came within R_s"),
    Column("pos_rmse_m", "float", "m", "position RMSE of the paired estimates after the first scan"),
    Column("nees_mean", "float", "", "mean position NEES of the paired estimates after the first scan"),
    Column("ospa_m", "float", "m", "OSPA distance (c = 5 m, p = 2) between the confirmed tracks and the true "
           "obstacles, mean over the steps after the first scan"),
    Column("gospa_m", "float", "m", "GOSPA distance (c = 5 m, p = 2, α = 2: a missed obstacle or a false track "
           "costs c^p/2), mean over the same steps"),
    Column("track_breaks", "int", "", "times an obstacle's paired track changed identity"),
    Column("false_tracks", "int", "", "confirmed tracks of clutter: paired, at some step, with no obstacle while "
           "their last detection was clutter"),
    Column("violation_depth_m", "float", "m", "max(0, R_s − minimum clearance): how deep, not only whether"),
    Column("collision_clearance_m", "float", "m", "minimum clearance minus the collision radius; negative is "
           "a collision"),
    Column("spl", "float", "", "success weighted by path length (Anderson et al. 2018): ℓ/max(p, ℓ) if reached, "
           "else 0, ℓ the straight start–goal distance"),
    Column("deterministic_path", "bool", "", "the planner saw no measurement and drew no random number: every "
           "replicate drives this path"),
    Column("prior_danger_p", "float", "", "for a deterministic path, the prior probability that an obstacle comes "
           "within R_s of it (static obstacles; NaN otherwise)"),
    Column("prior_collision_p", "float", "", "the same, within the collision radius"),
    # how hard the world is, on its true obstacles at t = 0 (papf.pipeline.descriptors)
    Column("shortest_safe_path_m", "float", "m", "the shortest path keeping R_s from every true obstacle "
           "(lattice search); NaN when none exists"),
    Column("shortest_path_m", "float", "m", "the shortest path keeping the collision radius"),
    Column("detour_ratio", "float", "", "the shortest safe path over the straight start–goal distance"),
    Column("narrowest_gap_rs", "float", "", "the narrowest gap that path passes through: the distance between "
           "the two obstacles either side, in units of 2 R_s (NaN: none)"),
    Column("obstacle_density", "float", "", "the share of the corridor within 2 R_s of the straight line that "
           "lies within R_s of an obstacle"),
    Column("feasible", "bool", "", "a path keeping R_s from every true obstacle exists"),
    Column("spl_safe", "float", "", "SPL against the shortest safe path: ℓ/max(p, ℓ) if reached, else 0, ℓ "
           "the shortest safe path (NaN when none exists)"),
) + TRACKER_COLUMNS

GRID_COLUMNS = (
    Column("run_id", "str", "", "cell id and replicate"),
    Column("cell_id", "str", "", "a stable hash of the cell's parameters"),
    Column("cell_index", "int", "", "the cell's position in the grid"),
    Column("replicate", "int", "", "replicate number"),
    Column("world_id", "str", "", "root seed:scenario:replicate, the statistical unit: every run of one world "
           "sees the same true obstacles and noise"),
    Column("spec_hash", "str", "", "hash of the grid spec"),
    Column("status", "str", "", "ok or error"),
    Column("error", "str", "", "the error of a failed run"),
    Column("<section>.<parameter>", "", "", "the effective parameters of every stage that ran (after `error`)"),
    Column("wall_time_s", "float", "s", "the run's wall-clock time (last)"),
)


@dataclass(frozen=True)
class Statistic:
    """One column of a grid summary: ``kind`` "rate" (share of runs), "mean" (over the
    runs that finished) or "reached mean" (over the runs that reached the goal) of
    ``column``."""

    name: str
    column: str
    kind: str


SUMMARY = (
    Statistic("danger_zone_rate", "entered_danger_zone", "rate"),
    Statistic("peak_p", "max_p_any", "mean"),
    Statistic("mean_p", "mean_p_any", "mean"),
    Statistic("clearance_m", "min_clearance_m", "mean"),
    Statistic("violation_depth_m", "violation_depth_m", "mean"),
    Statistic("time_in_danger_s", "time_in_danger_s", "mean"),
    Statistic("spl", "spl", "mean"),
    Statistic("ospa_m", "ospa_m", "mean"),
    Statistic("gospa_m", "gospa_m", "mean"),
    Statistic("track_breaks", "track_breaks", "mean"),
    Statistic("false_tracks", "false_tracks", "mean"),
    Statistic("reset_tracks", "reset_tracks", "mean"),
    Statistic("path_length_m", "path_length_m", "reached mean"),
    Statistic("time_to_goal_s", "time_to_goal_s", "reached mean"),
)


def step_names(n: int) -> list[str]:
    """The per-step table's column names for n true obstacles, in order."""
    names, group = [], []
    for column in STEP_COLUMNS + (None,):
        if column is not None and column.per_obstacle:
            group.append(column.name)
            continue
        names += [g.format(i=i + 1) for i in range(n) for g in group]
        group = []
        if column is not None:
            names.append(column.name)
    return names


def run_names() -> list[str]:
    return [c.name for c in RUN_COLUMNS]


def markdown(columns) -> str:
    """A README table of ``columns``."""
    lines = ["| column | type | unit | meaning |", "|---|---|---|---|"]
    for c in columns:
        lines.append(f"| `{c.name.replace('{i}', 'i')}` | {c.dtype} | {c.unit} | {c.meaning} |")
    return "\n".join(lines)


def readme_tables() -> str:
    """The README's "Reading the tables" tables, as printed by ``python -m papf.pipeline.schema``."""
    return "\n\n".join([f"Per-step table:\n\n{markdown(STEP_COLUMNS)}",
                        f"Runs table:\n\n{markdown(RUN_COLUMNS)}",
                        f"A grid's row adds:\n\n{markdown(GRID_COLUMNS)}"]) + "\n"


if __name__ == "__main__":
    print(readme_tables(), end="")
