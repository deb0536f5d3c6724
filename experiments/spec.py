"""Experiment grids: a TOML spec of a base configuration, axes to vary and replicates.

A *cell* is one combination of axis values applied to the base configuration, as a flat
mapping of dotted parameter names (``planner.eta_p``) to values; cells are the cartesian
product of the axes in a deterministic order (the axes in the order written, the last
varying fastest). ``[[subgrid]]`` tables each give axes of their own (added to or
replacing the top-level ones): the grid is then the union of the sub-grids, which is how
combinations that make no sense are left out. Everything is validated, and every cell's
stages are built once, before any run.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

from pipeline.scenarios import SCENARIOS, get_scenario
from pipeline.vehicles import HolonomicVehicle, UnicycleVehicle
from planning.registry import PLANNERS, make_planner
from tracking.registry import TRACKERS, make_tracker
from tracking.sensors import RangeBearingSensor

DEFAULT_GRID = Path(__file__).with_name("grids") / "default.toml"
TOP_LEVEL = ("replicates", "seed", "steps", "base", "axes", "subgrid")
SECTIONS = ("scenario", "planner", "tracker", "sensor", "vehicle", "run")
VEHICLES = {"holonomic": HolonomicVehicle, "unicycle": UnicycleVehicle}
RUN_KEYS = ("dt", "max_steps")
DEFAULTS = {"scenario": "paper-case2", "planner.name": "papf", "tracker.name": "oracle",
            "vehicle.name": "holonomic", "run.dt": 0.1}


class SpecError(ValueError):
    """A grid spec that cannot run; the message names the key and the valid choices."""


@dataclass(frozen=True)
class Cell:
    """One configuration of the grid: dotted parameter → value, in a fixed key order."""

    params: tuple[tuple[str, object], ...]

    def get(self, key, default=None):
        return dict(self.params).get(key, default)

    @property
    def cell_id(self) -> str:
        """A short stable hash of the parameters."""
        return hashlib.sha1(_canonical(dict(self.params)).encode()).hexdigest()[:12]

    def section(self, name: str) -> dict:
        prefix = name + "."
        return {k[len(prefix):]: v for k, v in self.params if k.startswith(prefix)}


@dataclass(frozen=True)
class GridSpec:
    """A validated grid: its cells, replicates, root seed and the raw spec (for the manifest)."""

    cells: tuple[Cell, ...]
    replicates: int
    seed: int
    steps: bool
    raw: dict

    @property
    def spec_hash(self) -> str:
        return hashlib.sha256(_canonical(self.raw).encode()).hexdigest()[:16]

    @property
    def runs(self) -> int:
        return len(self.cells) * self.replicates

    @property
    def parameters(self) -> dict[str, str]:
        """Every parameter some cell sets, and the kind of its values ("number" or "text").
        Subgrids may set different ones; every runs shard carries them all (missing: NaN)."""
        kinds: dict[str, str] = {}
        for cell in self.cells:
            for name, value in cell.params:
                numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
                if kinds.get(name) != "text":
                    kinds[name] = "number" if numeric else "text"
        return kinds


def _canonical(value) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


def _flatten(base: dict) -> dict:
    """{"planner": {"name": "papf", "eta_p": 20}, "scenario": "x"} → dotted keys."""
    flat = {}
    for key, value in base.items():
        if key not in SECTIONS:
            raise SpecError(f"unknown key base.{key}; valid: {', '.join(SECTIONS)}")
        if isinstance(value, dict):
            for sub, v in value.items():
                flat[f"{key}.{sub}"] = v
        elif key == "scenario":
            flat["scenario"] = value
        else:
            raise SpecError(f"base.{key} must be a table, e.g. {key} = {{ name = ... }}")
    return flat


def _valid_fields(factory) -> list[str]:
    target = getattr(factory, "func", factory)
    return [f.name for f in fields(target) if f.init]


def build_stages(cell: Cell):
    """(scenario, planner, tracker, sensor, vehicle, dt, max_steps) of one cell; a
    SpecError names the offending key."""
    try:
        scenario = get_scenario(cell.get("scenario"))
    except ValueError as err:
        raise SpecError(f"scenario: {err}") from None
    stages = {}
    for section, registry, make in (("planner", PLANNERS, make_planner), ("tracker", TRACKERS, make_tracker)):
        params = cell.section(section)
        name = params.pop("name", None)
        if name not in registry:
            raise SpecError(f"{section}.name: unknown {section} {name!r}; known: {', '.join(registry)}")
        # a key must be a parameter of some registered stage of the section (else it is a
        # typo); it goes to the stages that take it, so that one base serves every axis value
        accepted = {n: [f for f in _valid_fields(f_) if f != "name"] for n, f_ in registry.items()}
        known = sorted({f for names in accepted.values() for f in names})
        for key in params:
            if key not in known:
                raise SpecError(f"unknown key {section}.{key}; valid: {', '.join(known)}")
        params = {k: v for k, v in params.items() if k in accepted[name]}
        try:
            stages[section] = make(name, **params)
        except ValueError as err:
            raise SpecError(f"{section}: {err}") from None
    sensor_params = cell.section("sensor")
    valid = _valid_fields(RangeBearingSensor)
    for key in sensor_params:
        if key not in valid:
            raise SpecError(f"unknown key sensor.{key}; valid: {', '.join(valid)}")
    try:
        sensor = RangeBearingSensor(**sensor_params)
    except (TypeError, ValueError) as err:
        raise SpecError(f"sensor: {err}") from None
    vehicle_params = cell.section("vehicle")
    vehicle_name = vehicle_params.pop("name", "holonomic")
    if vehicle_name not in VEHICLES:
        raise SpecError(f"vehicle.name: unknown vehicle {vehicle_name!r}; known: {', '.join(VEHICLES)}")
    valid = [f for f in _valid_fields(VEHICLES[vehicle_name]) if f != "name"]
    for key in vehicle_params:
        if key not in valid:
            raise SpecError(f"unknown key vehicle.{key}; valid: {', '.join(valid)}")
    try:
        vehicle = VEHICLES[vehicle_name](**vehicle_params)
    except (TypeError, ValueError) as err:
        raise SpecError(f"vehicle: {err}") from None
    run = cell.section("run")
    for key in run:
        if key not in RUN_KEYS:
            raise SpecError(f"unknown key run.{key}; valid: {', '.join(RUN_KEYS)}")
    dt = run.get("dt", 0.1)
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise SpecError(f"run.dt must be a positive number of seconds, got {dt!r}")
    max_steps = run.get("max_steps")
    if max_steps is not None and (not isinstance(max_steps, int) or max_steps <= 0):
        raise SpecError(f"run.max_steps must be a positive integer, got {max_steps!r}")
    return scenario, stages["planner"], stages["tracker"], sensor, vehicle, float(dt), max_steps


def _axes(table, where: str) -> dict:
    if not isinstance(table, dict):
        raise SpecError(f"{where} must be a table of dotted parameter = [values]")
    axes = {}
    for key, values in table.items():
        head = key.split(".")[0]
        if key != "scenario" and head not in SECTIONS:
            raise SpecError(f"unknown axis {key!r} in {where}; axes are 'scenario' or dotted keys of "
                            f"{', '.join(s for s in SECTIONS if s != 'scenario')}")
        if not isinstance(values, list) or not values:
            raise SpecError(f"{where}.{key!r} must be a non-empty list of values")
        axes[key] = values
    return axes


def parse_spec(raw: dict) -> GridSpec:
    """Validate a spec (a dict as read from TOML) and expand it into cells."""
    for key in raw:
        if key not in TOP_LEVEL:
            raise SpecError(f"unknown key {key!r}; valid: {', '.join(TOP_LEVEL)}")
    replicates = raw.get("replicates", 1)
    if not isinstance(replicates, int) or isinstance(replicates, bool) or replicates < 1:
        raise SpecError(f"replicates must be a positive integer, got {replicates!r}")
    seed = raw.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise SpecError(f"seed must be a non-negative integer, got {seed!r}")
    steps = raw.get("steps", False)
    if not isinstance(steps, bool):
        raise SpecError(f"steps must be true or false, got {steps!r}")
    base = dict(DEFAULTS)
    base.update(_flatten(raw.get("base", {})))
    top_axes = _axes(raw.get("axes", {}), "axes")
    subgrids = raw.get("subgrid", [{}])
    if not isinstance(subgrids, list) or not all(isinstance(g, dict) for g in subgrids):
        raise SpecError("subgrid must be a list of tables ([[subgrid]])")
    cells, seen = [], set()
    for i, sub in enumerate(subgrids):
        for key in sub:
            if key != "axes":
                raise SpecError(f"unknown key subgrid[{i}].{key}; valid: axes")
        axes = dict(top_axes)
        axes.update(_axes(sub.get("axes", {}), f"subgrid[{i}].axes"))
        names = list(axes)
        for combo in itertools.product(*(axes[n] for n in names)):
            params = dict(base)
            params.update(zip(names, combo))
            cell = Cell(tuple(sorted(params.items())))
            if cell.cell_id not in seen:
                seen.add(cell.cell_id)
                cells.append(cell)
    for cell in cells:  # every cell must build before anything runs
        build_stages(cell)
    return GridSpec(tuple(cells), replicates, seed, steps, raw)


def load_spec(path) -> GridSpec:
    """Read and validate a TOML grid spec."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise SpecError(f"spec file not found: {path}") from None
    except OSError as err:
        raise SpecError(f"cannot read spec file {path}: {err.strerror or err}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SpecError(f"malformed spec {path}: {err}") from None
    return parse_spec(raw)


def scenario_names() -> list[str]:
    return list(SCENARIOS)
