"""The closed loop: sensor → tracker → planner → vehicle, one step per sampling period.

The loop steps and records (:class:`papf.pipeline.recording.Recording`); the tables are
made from the recording afterwards (:mod:`papf.pipeline.evaluation`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd

from papf.core import planner as planner_contract
from papf.core import tracker as tracker_contract
from papf.core import vehicle as vehicle_contract
from papf.core.vehicle import VehicleState
from papf.pipeline import evaluation
from papf.pipeline.outcomes import OutcomeRules
from papf.pipeline.recording import Recording
from papf.pipeline.scenarios import Scenario
from papf.pipeline.vehicles import HolonomicVehicle
from papf.pipeline.world import World, nearest_squared
from papf.planning.collision import collision_probability
from papf.tracking.oracle import OracleTracker
from papf.tracking.sensors import RangeBearingSensor


@dataclass(frozen=True, eq=False)
class Episode:
    """The tables of one episode: ``summary`` (one row, as a dict of plain values;
    ``pandas.DataFrame([summary])`` makes it a table) and ``steps`` (one row per step,
    made from the recording when first asked for: a grid that keeps no steps never
    builds it)."""

    summary: dict
    recording: Recording
    spans: list
    arrays: evaluation.StepArrays

    @cached_property
    def steps(self) -> pd.DataFrame:
        return evaluation.steps_table(self.recording, self.spans, self.arrays)


def episode_generator(seed) -> np.random.Generator:
    """The episode's generator from an int, a SeedSequence or a Generator (never None)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, (int, np.integer, np.random.SeedSequence)) and not isinstance(seed, bool):
        return np.random.default_rng(seed)
    raise ValueError(f"seed must be an int, a numpy SeedSequence or a Generator, got {seed!r}")


def run_episode(scenario: Scenario, planner, *, seed, tracker=None, sensor=None, vehicle=None,
                dt: float = 0.1, max_steps: int | None = None, outcome_rules: OutcomeRules | None = None,
                observer=None) -> Episode:
    """Run one episode until the goal is reached (within the scenario's tolerance) or the
    step limit; return its per-step table and summary row.

    Parameters
    ----------
    scenario : start, goal and obstacle beliefs; the true positions are drawn from the
        beliefs (or taken as given) at the start of the episode
    planner : any :class:`papf.core.planner.Planner`
    seed : int, SeedSequence or Generator: the episode's only source of randomness. It is
        split into independent streams for the world, the sensor, the tracker and the
        planner, so that swapping the planner leaves the world and the noise alone.
    tracker : the estimate stage (:class:`papf.core.tracker.Tracker`); default
        :class:`papf.tracking.OracleTracker` (the paper's assumption: the planner is handed
        the given μ/Σ)
    sensor : default :class:`papf.tracking.RangeBearingSensor` with its defaults, used only
        when the tracker takes measurements
    vehicle : default :class:`papf.pipeline.vehicles.HolonomicVehicle` (eq. (5), u = 1 m/s)
    dt : sampling period T [s]
    outcome_rules : how an episode that did not reach the goal is labelled
        (:class:`papf.pipeline.outcomes.OutcomeRules`); a collision with a true obstacle ends it
    observer : called each step as ``observer(k, state, estimates, scan, truth)`` (the
        vehicle state, the tracker's EstimateSet, the scan or None, the true positions),
        to watch a run (``papf replay``); it changes nothing in the episode
    """
    rng = episode_generator(seed)
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    world_rng, sensor_rng, tracker_rng, planner_rng = rng.spawn(4)
    planner_state = planner_rng.bit_generator.state
    tracker = OracleTracker() if tracker is None else tracker
    vehicle = HolonomicVehicle() if vehicle is None else vehicle
    plans, tracks, drives = (planner_contract.traits(planner), tracker_contract.traits(tracker),
                             vehicle_contract.traits(vehicle))
    if tracks.needs_measurements:
        sensor = RangeBearingSensor() if sensor is None else sensor
    else:
        sensor = None
    limit = scenario.max_steps if max_steps is None else int(max_steps)

    world = World(scenario, world_rng)
    truth = world.positions
    tracker.reset(scenario, tracker_rng)
    if plans.keeps_state:
        planner.reset()
    goal = np.asarray(scenario.goal, float)
    n = len(scenario.obstacles)
    rec = Recording(limit + 1, n, dt)
    state = VehicleState(*scenario.start, scenario.heading0, drives.speed)
    reuse = plans.safety_radius == scenario.danger_radius  # the planner's own p_i are eq. (12) at R_s

    reached = collided = False
    collision_r2 = scenario.collision_radius**2
    gx, gy, tolerance = float(goal[0]), float(goal[1]), scenario.goal_tolerance
    k = 0
    while True:
        t = k * dt
        pose = np.array([state.x, state.y, state.heading])
        position = pose[:2]
        scan = None
        if sensor is not None and sensor.scans_at(k):
            scan = sensor.measure(t, pose, truth, sensor_rng)
        estimates = tracker.update(t, pose, scan)
        means, covs = estimates.for_planner()
        if n and not collided:
            collided = nearest_squared(truth, state.x, state.y) <= collision_r2
        done = reached or collided or k == limit
        cmd = None
        if not done:
            if plans.uses_velocity:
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
        rec.record(k, t, state, cmd, p, estimates, truth, scan)
        if observer is not None:
            observer(k, state, estimates, scan, truth)
        if done:
            break
        state = vehicle.step(state, cmd.heading, dt)
        world.advance(dt)
        truth = world.positions
        k += 1
        reached = math.hypot(state.x - gx, state.y - gy) <= tolerance

    rec.reached, rec.collided, rec.final_state = reached, collided, state
    rec.deterministic = sensor is None and planner_rng.bit_generator.state == planner_state
    spans = evaluation.paired_spans(rec)
    arrays = evaluation.step_arrays(rec, spans)
    names = {"planner": plans.name, "tracker": tracks.name, "vehicle": drives.name}
    summary = evaluation.summary(rec, scenario, names=names, seed=seed,
                                 rules=OutcomeRules() if outcome_rules is None else outcome_rules,
                                 tracker_report=tracker_contract.diagnostics(tracker, tracks.reports), spans=spans,
                                 arrays=arrays)
    return Episode(summary, rec, spans, arrays)
