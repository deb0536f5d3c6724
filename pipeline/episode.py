"""The closed loop: estimate stage → planner → vehicle, one step per sampling period."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from pipeline import metrics
from pipeline.scenarios import Scenario
from pipeline.vehicles import HolonomicVehicle, VehicleState
from planning.collision import collision_probability
from tracking.oracle import OracleTracker


@dataclass(frozen=True, eq=False)
class Episode:
    """The two tables of one episode: ``steps`` (one row per step) and ``summary`` (one
    row, as a dict of plain values; ``pandas.DataFrame([summary])`` makes it a table)."""

    steps: pd.DataFrame
    summary: dict


def _generator(seed) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, (int, np.integer, np.random.SeedSequence)) and not isinstance(seed, bool):
        return np.random.default_rng(seed)
    raise ValueError(f"seed must be an int, a numpy SeedSequence or a Generator, got {seed!r}")


def run_episode(scenario: Scenario, planner, *, seed, tracker=None, vehicle=None,
                dt: float = 0.1, max_steps: int | None = None) -> Episode:
    """Run one episode until the goal is reached (within the scenario's tolerance) or the
    step limit; return its per-step table and summary row.

    Parameters
    ----------
    scenario : the start, goal and obstacles
    planner : any :class:`planning.planners.Planner`
    seed : int, SeedSequence or Generator; the episode's only source of randomness
    tracker : the estimate stage; default :class:`tracking.OracleTracker` (the paper's
        assumption: the planner is handed the given μ/Σ)
    vehicle : default :class:`pipeline.vehicles.HolonomicVehicle` (eq. 5, u = 1 m/s)
    dt : sampling period T [s]
    """
    rng = _generator(seed)
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    tracker = OracleTracker() if tracker is None else tracker
    vehicle = HolonomicVehicle() if vehicle is None else vehicle
    limit = scenario.max_steps if max_steps is None else int(max_steps)
    tracker.reset(scenario, rng)

    goal = np.asarray(scenario.goal, float)
    n = len(scenario.obstacles)
    size = limit + 1
    t = np.full(size, np.nan)
    xy = np.full((size, 2), np.nan)
    heading = np.full(size, np.nan)
    command = np.full(size, np.nan)
    force = np.full((size, 2), np.nan)
    p = np.full((size, n), np.nan)
    state = VehicleState(*scenario.start, scenario.heading0, getattr(vehicle, "speed", 1.0))
    reuse = getattr(planner, "safety_radius", None) == scenario.danger_radius

    reached = False
    k = 0
    while True:
        position = np.array([state.x, state.y])
        t[k], xy[k], heading[k] = k * dt, position, state.heading
        estimates = tracker.update(k * dt, state, ())
        means, covs = estimates.for_planner()
        done = reached or k == limit
        if done:
            step_p = collision_probability(means - position, covs, scenario.danger_radius)
        else:
            cmd = planner.command(position, state.heading, goal, means, covs, rng)
            command[k], force[k] = cmd.heading, cmd.force
            if reuse and cmd.probabilities is not None and len(cmd.probabilities) == len(means):
                step_p = cmd.probabilities
            else:
                step_p = collision_probability(means - position, covs, scenario.danger_radius)
        if len(step_p) == n:
            p[k] = step_p
        if done:
            break
        state = vehicle.step(state, cmd.heading, dt)
        k += 1
        reached = math.hypot(state.x - goal[0], state.y - goal[1]) <= scenario.goal_tolerance

    rows = k + 1
    p_any = metrics.union_probability(p[:rows])
    columns = {"step": np.arange(rows), "t": t[:rows], "x": xy[:rows, 0], "y": xy[:rows, 1],
               "heading": heading[:rows], "heading_command": command[:rows]}
    for i in range(n):
        columns[f"p_{i + 1}"] = p[:rows, i]
    columns["p_any"] = p_any
    columns["force_x"], columns["force_y"] = force[:rows, 0], force[:rows, 1]
    steps = pd.DataFrame(columns)

    moving = p_any[:-1]  # the risk over the steps the vehicle moved through
    summary = {
        "scenario": scenario.name,
        "planner": getattr(planner, "name", type(planner).__name__),
        "tracker": getattr(tracker, "name", type(tracker).__name__),
        "vehicle": getattr(vehicle, "name", type(vehicle).__name__),
        "seed": _seed_label(seed),
        "outcome": "reached" if reached else "timeout",
        "steps": int(k),
        "time_to_goal_s": float(k * dt) if reached else float("nan"),
        "path_length_m": metrics.path_length(xy[:rows, 0], xy[:rows, 1]),
        "max_p_any": float(np.max(p_any)),
        "mean_p_any": float(np.mean(moving)) if len(moving) else float(p_any[0]),
        "integrated_risk": float(np.sum(moving) * dt),
        "heading_variation_rad": metrics.heading_variation(command[:k]) if k > 1 else 0.0,
        "final_distance_m": float(math.hypot(state.x - goal[0], state.y - goal[1])),
    }
    return Episode(steps, summary)


def _seed_label(seed):
    if isinstance(seed, (int, np.integer)):
        return int(seed)
    if isinstance(seed, np.random.SeedSequence):
        return int(seed.entropy) if isinstance(seed.entropy, int) else str(seed.entropy)
    return -1
