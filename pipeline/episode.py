"""The closed loop: sensor → tracker → planner → vehicle, one step per sampling period."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import linear_sum_assignment

from pipeline import metrics
from pipeline.outcomes import OutcomeRules
from pipeline.scenarios import Scenario
from pipeline.vehicles import HolonomicVehicle, VehicleState
from pipeline.world import World
from planning.collision import collision_probability
from tracking.oracle import OracleTracker
from tracking.sensors import RangeBearingSensor


@dataclass(frozen=True, eq=False)
class Episode:
    """The tables of one episode: ``steps`` (one row per step) and ``summary`` (one row,
    as a dict of plain values; ``pandas.DataFrame([summary])`` makes it a table)."""

    steps: pd.DataFrame
    summary: dict


def episode_generator(seed) -> np.random.Generator:
    """The episode's generator from an int, a SeedSequence or a Generator (never None)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, (int, np.integer, np.random.SeedSequence)) and not isinstance(seed, bool):
        return np.random.default_rng(seed)
    raise ValueError(f"seed must be an int, a numpy SeedSequence or a Generator, got {seed!r}")


def run_episode(scenario: Scenario, planner, *, seed, tracker=None, sensor=None, vehicle=None,
                dt: float = 0.1, max_steps: int | None = None, outcome_rules: OutcomeRules | None = None) -> Episode:
    """Run one episode until the goal is reached (within the scenario's tolerance) or the
    step limit; return its per-step table and summary row.

    Parameters
    ----------
    scenario : start, goal and obstacle beliefs; the true positions are drawn from the
        beliefs (or taken as given) at the start of the episode
    planner : any :class:`planning.planners.Planner`
    seed : int, SeedSequence or Generator: the episode's only source of randomness. It is
        split into independent streams for the world, the sensor, the tracker and the
        planner, so that swapping the planner leaves the world and the noise alone.
    tracker : the estimate stage; default :class:`tracking.OracleTracker` (the paper's
        assumption: the planner is handed the given μ/Σ)
    sensor : default :class:`tracking.RangeBearingSensor` with its defaults, used only when
        the tracker takes measurements
    vehicle : default :class:`pipeline.vehicles.HolonomicVehicle` (eq. 5, u = 1 m/s)
    dt : sampling period T [s]
    outcome_rules : how an episode that did not reach the goal is labelled
        (:class:`pipeline.outcomes.OutcomeRules`); a collision with a true obstacle ends it
    """
    rng = episode_generator(seed)
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    world_rng, sensor_rng, tracker_rng, planner_rng = rng.spawn(4)
    planner_state = planner_rng.bit_generator.state
    tracker = OracleTracker() if tracker is None else tracker
    if getattr(tracker, "needs_measurements", True):
        sensor = RangeBearingSensor() if sensor is None else sensor
    else:
        sensor = None
    vehicle = HolonomicVehicle() if vehicle is None else vehicle
    limit = scenario.max_steps if max_steps is None else int(max_steps)

    world = World(scenario, world_rng)
    truth = world.positions
    tracker.reset(scenario, tracker_rng)
    goal = np.asarray(scenario.goal, float)
    n = len(scenario.obstacles)
    size = limit + 1
    log = _Log(size, n)
    state = VehicleState(*scenario.start, scenario.heading0, getattr(vehicle, "speed", 1.0))
    reuse = getattr(planner, "safety_radius", None) == scenario.danger_radius
    uses_velocity = bool(getattr(planner, "uses_velocity", False))
    first_scan = None

    rules = OutcomeRules() if outcome_rules is None else outcome_rules
    reached = collided = False
    collision_r2 = scenario.collision_radius**2
    k = 0
    while True:
        position = np.array([state.x, state.y])
        pose = np.array([state.x, state.y, state.heading])
        scan = None
        if sensor is not None and sensor.scans_at(k):
            scan = sensor.measure(k * dt, pose, truth, sensor_rng)
            first_scan = k if first_scan is None else first_scan
        estimates = tracker.update(k * dt, pose, scan)
        means, covs = estimates.for_planner()
        if n and not collided:
            gap = truth - position
            collided = bool(np.min(gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1]) <= collision_r2)
        done = reached or collided or k == limit
        cmd = None
        if not done:
            if uses_velocity:
                velocities, velocity_covs, cross_covs = estimates.velocities_for_planner()
                cmd = planner.command(position, state.heading, goal, means, covs, planner_rng, velocities=velocities,
                                      velocity_covs=velocity_covs, cross_covs=cross_covs, own_speed=state.speed)
            else:
                cmd = planner.command(position, state.heading, goal, means, covs, planner_rng)
        if (cmd is not None and reuse and cmd.probabilities is not None
                and len(cmd.probabilities) == len(means)):
            p = cmd.probabilities
        else:
            p = collision_probability(means - position, covs, scenario.danger_radius)
        log.record(k, k * dt, state, cmd, p, estimates, truth, scan)
        if done:
            break
        state = vehicle.step(state, cmd.heading, dt)
        world.advance(dt)
        truth = world.positions
        k += 1
        reached = math.hypot(state.x - goal[0], state.y - goal[1]) <= scenario.goal_tolerance

    steps = log.table(k + 1)
    goal_distance = np.hypot(steps["x"].to_numpy() - goal[0], steps["y"].to_numpy() - goal[1])
    outcome = rules.classify(reached=reached, collided=collided, goal_distance=goal_distance,
                             command=steps["heading_command"].to_numpy(), dt=dt)
    summary = {
        "scenario": scenario.name,
        "planner": getattr(planner, "name", type(planner).__name__),
        "tracker": getattr(tracker, "name", type(tracker).__name__),
        "vehicle": getattr(vehicle, "name", type(vehicle).__name__),
        "seed": _seed_label(seed),
        "outcome": outcome,
        "collided": outcome == "collided",  # the outcome as a flag, to average and plot
        "steps": int(k),
        "time_to_goal_s": float(k * dt) if reached else float("nan"),
        "final_distance_m": float(math.hypot(state.x - goal[0], state.y - goal[1])),
    }
    summary.update(metrics.episode_metrics(steps, n, dt, scenario.danger_radius, first_scan))
    summary.update(metrics.safety_metrics(summary["min_clearance_m"], scenario))
    summary["spl"] = metrics.spl(reached, summary["path_length_m"], scenario.start, scenario.goal)
    # the path cannot depend on the drawn world when the planner saw no measurement and drew
    # no random number: every replicate then drives it, and its prior risk is the cell's rate
    fixed = sensor is None and planner_rng.bit_generator.state == planner_state
    summary["deterministic_path"] = bool(fixed)
    summary.update(metrics.prior_path_risk(steps, scenario) if fixed else metrics.NO_PRIOR_RISK)
    diagnostics = getattr(tracker, "diagnostics", None)
    summary.update(diagnostics() if diagnostics else {})
    return Episode(steps, summary)


class _Log:
    """Preallocated per-step arrays of one episode; a DataFrame at the end."""

    def __init__(self, size, n):
        self.n = n
        self.t = np.full(size, np.nan)
        self.xy = np.full((size, 2), np.nan)
        self.heading = np.full(size, np.nan)
        self.command = np.full(size, np.nan)
        self.force = np.full((size, 2), np.nan)
        self.p = np.full((size, n), np.nan)
        self.p_any = np.full(size, np.nan)
        self.truth = np.full((size, n, 2), np.nan)
        self.est = np.full((size, n, 2), np.nan)
        self.est_cov = np.full((size, n, 2, 2), np.nan)
        self.tracks = np.zeros(size, int)
        self.detections = np.full(size, np.nan)
        self._estimates = None
        self._spans = []  # (first step, estimates, pairs) whenever the estimates change
        self._p = []

    def record(self, k, t, state, cmd, p, estimates, truth, scan):
        self.t[k] = t
        self.xy[k] = state.x, state.y
        self.heading[k] = state.heading
        if cmd is not None:
            self.command[k] = cmd.heading
            self.force[k] = cmd.force
        self.p_any[k] = 1.0 - math.prod(1.0 - float(v) for v in p)
        self.truth[k] = truth
        if scan is not None:
            self.detections[k] = len(scan.z)
        if estimates is not self._estimates:  # the pairing changes only with the estimates
            self._estimates = estimates
            self._pair(estimates, truth)
            self._spans.append((k, estimates, self._pairs))
        self.tracks[k] = self._confirmed
        self._p.append(p)

    def _fill_estimates(self, rows):
        """Per obstacle and step, the paired estimate and its p (filled once, at the end)."""
        ends = [start for start, _, _ in self._spans[1:]] + [rows]
        for (start, estimates, pairs), end in zip(self._spans, ends):
            for i, j, c in pairs:
                self.est[start:end, i] = estimates.means[j]
                self.est_cov[start:end, i] = estimates.covs[j]
                self.p[start:end, i] = [self._p[k][c] for k in range(start, end)]

    def _pair(self, estimates, truth):
        """(obstacle, estimate index, index among the confirmed) for each paired obstacle:
        the confirmed track assigned to it by least total distance (as tracking metrics
        such as OSPA pair estimates with truths), so that two tracks that swap obstacles are
        each scored against the obstacle they are at. The oracle's one estimate per
        obstacle, in order, is paired as given."""
        confirmed = np.flatnonzero(estimates.confirmed)
        self._confirmed = int(confirmed.size)
        if len(estimates) == self.n == confirmed.size and np.array_equal(estimates.labels, np.arange(self.n)):
            self._pairs = [(i, i, i) for i in range(self.n)]
        elif confirmed.size and self.n:
            gap = np.hypot(*(truth[:, None, :] - estimates.means[confirmed][None, :, :]).transpose(2, 0, 1))
            rows, cols = linear_sum_assignment(gap)
            self._pairs = [(int(i), int(confirmed[c]), int(c)) for i, c in zip(rows, cols)]
        else:
            self._pairs = []

    def table(self, rows) -> pd.DataFrame:
        self._fill_estimates(rows)
        columns = {"step": np.arange(rows), "t": self.t[:rows], "x": self.xy[:rows, 0], "y": self.xy[:rows, 1],
                   "heading": self.heading[:rows], "heading_command": self.command[:rows]}
        for i in range(self.n):
            columns[f"p_{i + 1}"] = self.p[:rows, i]
        columns["p_any"] = self.p_any[:rows]
        columns["force_x"], columns["force_y"] = self.force[:rows, 0], self.force[:rows, 1]
        columns["tracks"] = self.tracks[:rows]
        columns["detections"] = self.detections[:rows]
        for i in range(self.n):
            s = i + 1
            columns[f"truth_x_{s}"], columns[f"truth_y_{s}"] = self.truth[:rows, i, 0], self.truth[:rows, i, 1]
            columns[f"est_x_{s}"], columns[f"est_y_{s}"] = self.est[:rows, i, 0], self.est[:rows, i, 1]
            columns[f"est_sxx_{s}"] = self.est_cov[:rows, i, 0, 0]
            columns[f"est_sxy_{s}"] = self.est_cov[:rows, i, 0, 1]
            columns[f"est_syy_{s}"] = self.est_cov[:rows, i, 1, 1]
        return pd.DataFrame(columns)


def _seed_label(seed):
    if isinstance(seed, (int, np.integer)):
        return int(seed)
    if isinstance(seed, np.random.SeedSequence):
        return int(seed.entropy) if isinstance(seed.entropy, int) else str(seed.entropy)
    return -1
