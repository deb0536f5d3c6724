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

import dataclasses
import hashlib
import itertools
import json
import math
import tomllib
import types
import typing
from dataclasses import MISSING, dataclass, fields
from functools import lru_cache
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

from papf.core.registry import keyword_parameters
from papf.core.tracker import traits as tracker_traits
from papf.experiments.columns import column_kinds, run_columns, stage_params
from papf.pipeline.families import FAMILIES, is_family, make_family
from papf.pipeline.scenarios import get_scenario
from papf.pipeline.vehicles import VEHICLES
from papf.planning.registry import PLANNERS, make_planner
from papf.tracking.registry import TRACKERS, make_tracker
from papf.tracking.sensors import RangeBearingSensor

# The shipped grid specs are package data: found through importlib.resources, so that an
# installed wheel has them as an editable install does.
GRIDS = resources.files("papf.experiments") / "grids"
DEFAULT_GRID = GRIDS / "default.toml"
TOP_LEVEL = ("replicates", "seed", "steps", "base", "axes", "subgrid")
SECTIONS = ("scenario", "planner", "tracker", "sensor", "vehicle", "run")
RUN_KEYS = ("dt", "max_steps")
DEFAULTS = {"scenario": "paper-case2", "planner.name": "papf", "tracker.name": "oracle",
            "vehicle.name": "holonomic", "run.dt": 0.1}
# Refused before any run, with the grid's size: a typo such as replicates = 1e9 would
# otherwise run for years (``papf grid run --max-runs`` raises it).
MAX_RUNS = 1_000_000
# An episode keeps per-step arrays of this length at most (1e6 steps at dt = 0.1 s is
# 28 hours of simulated time).
MAX_STEPS = 1_000_000
_INT64 = (-(2**63), 2**63 - 1)


class SpecError(ValueError):
    """A grid spec that cannot run; the message names the key and the valid choices."""


@dataclass(frozen=True)
class Cell:
    """One configuration of the grid: dotted parameter → value, in a fixed key order."""

    params: tuple[tuple[str, object], ...]
    index: int = -1  # position in the grid's order

    def get(self, key, default=None):
        return dict(self.params).get(key, default)

    @property
    def cell_id(self) -> str:
        """A short stable hash of the parameters."""
        return hashlib.sha1(_canonical(dict(self.params)).encode()).hexdigest()[:12]

    def section(self, name: str) -> dict:
        prefix = name + "."
        return {k[len(prefix):]: v for k, v in self.params if k.startswith(prefix)}

    def __eq__(self, other):
        return isinstance(other, Cell) and self.params == other.params

    def __hash__(self):
        return hash(self.params)


@dataclass(frozen=True)
class Subgrid:
    """The axes of one sub-grid (names in order, the last varying fastest)."""

    names: tuple[str, ...]
    values: tuple[tuple, ...]

    @property
    def size(self) -> int:
        return math.prod(len(v) for v in self.values)

    def contains(self, base: dict, params: dict) -> bool:
        """Whether the cell ``params`` is one of this sub-grid's cells."""
        keys = set(base) | set(self.names)
        if set(params) != keys:
            return False
        axes = dict(zip(self.names, self.values))
        for key, value in params.items():
            allowed = axes.get(key, (base.get(key),))
            if not any(_canonical(value) == _canonical(a) for a in allowed):
                return False
        return True


class Cells:
    """The cells of a grid, generated on demand (memory does not grow with the grid):
    iterate, ``len`` (counted once), or index (by iterating; for tests and small grids)."""

    def __init__(self, base: dict, subgrids: tuple[Subgrid, ...]):
        self._base, self._subgrids = base, subgrids
        self._len = None

    def __iter__(self):
        index = 0
        for j, sub in enumerate(self._subgrids):
            for combo in itertools.product(*sub.values):
                params = dict(self._base)
                params.update(zip(sub.names, combo))
                if any(earlier.contains(self._base, params) for earlier in self._subgrids[:j]):
                    continue  # already a cell of an earlier sub-grid
                yield Cell(tuple(sorted(params.items())), index)
                index += 1

    def __len__(self):
        if self._len is None:
            self._len = sum(1 for _ in self)
        return self._len

    def __getitem__(self, i):
        if i < 0:
            i += len(self)
        for cell in self:
            if cell.index == i:
                return cell
        raise IndexError(i)

    def __eq__(self, other):
        return isinstance(other, Cells) and self._base == other._base and self._subgrids == other._subgrids


@dataclass(frozen=True)
class GridSpec:
    """A validated grid: its cells, replicates, root seed and the raw spec (for the manifest)."""

    base: dict
    subgrids: tuple[Subgrid, ...]
    replicates: int
    seed: int
    steps: bool
    raw: dict
    warnings: tuple[str, ...] = ()
    # every parameter column a run of the grid writes, and the kind of its values
    # ("number" or "text"): the effective parameters of every stage (papf.experiments.columns)
    parameters: dict = None

    @property
    def cells(self) -> Cells:
        return Cells(self.base, self.subgrids)

    @property
    def spec_hash(self) -> str:
        return hashlib.sha256(_canonical(self.raw).encode()).hexdigest()[:16]

    @property
    def runs(self) -> int:
        return len(self.cells) * self.replicates


def _canonical(value) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


def _check_integers(value, where: str) -> None:
    """Every integer of the spec fits in 64 bits (Parquet columns and seeds are int64)."""
    if isinstance(value, bool):
        return
    if isinstance(value, int) and not _INT64[0] <= value <= _INT64[1]:
        raise SpecError(f"{where} = {value} does not fit in a 64-bit integer")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_integers(v, f"{where}.{k}" if where else str(k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_integers(v, f"{where}[{i}]")


def _flatten(base: dict) -> dict:
    """{"planner": {"name": "papf", "eta_p": 20}, "scenario": "x"} → dotted keys."""
    if not isinstance(base, dict):
        raise SpecError("base must be a table ([base])")
    flat = {}
    for key, value in base.items():
        if key not in SECTIONS:
            raise SpecError(f"unknown key base.{key}; valid: {', '.join(SECTIONS)}")
        if isinstance(value, dict):
            if key == "scenario":  # a family and its parameters: scenario = { family = "gap", width = 1.5 }
                if "family" not in value:
                    raise SpecError("base.scenario must be a scenario name, e.g. scenario = \"paper-case1\", or a "
                                    f"family table, e.g. scenario = {{ family = \"random-static\" }}; families: "
                                    f"{', '.join(FAMILIES)}")
                value = dict(value)
                flat["scenario"] = value.pop("family")
            for sub, v in value.items():
                flat[f"{key}.{sub}"] = v
        elif key == "scenario":
            flat["scenario"] = value
        else:
            raise SpecError(f"base.{key} must be a table, e.g. {key} = {{ name = ... }}")
    return flat


def _valid_fields(factory) -> list[str]:
    """The keyword parameters of a stage factory (a class, partial or function): a stage
    need not be a dataclass."""
    return list(keyword_parameters(factory))


@lru_cache(maxsize=None)
def _field_types(factory) -> dict:
    """Parameter → type hint (``object`` where there is none)."""
    target = getattr(factory, "func", factory)
    try:
        hints = typing.get_type_hints(target if dataclasses.is_dataclass(target) else
                                      getattr(target, "__init__", target))
    except (NameError, TypeError):
        hints = {}
    return {name: hints.get(name, object) for name in _valid_fields(factory)}


def _matches(value, hint) -> bool:
    """Whether a spec value (TOML: str, int, float, bool, list) can be a field of ``hint``."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return any(_matches(value, h) for h in typing.get_args(hint))
    if hint is type(None):
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, (list, tuple)):
            return False
        if len(args) == 2 and args[1] is Ellipsis:
            return all(_matches(v, args[0]) for v in value)
        return len(value) == len(args) and all(_matches(v, a) for v, a in zip(value, args))
    return isinstance(value, (str, int, float, bool))  # an object built from a name or number


def _describe(hint) -> str:
    names = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return " or ".join(_describe(h) for h in typing.get_args(hint) if h is not type(None))
    if typing.get_origin(hint) is tuple:
        return "a list " + str(list(typing.get_args(hint))).replace("<class '", "").replace("'>", "")
    return names.get(hint, getattr(hint, "__name__", str(hint)))


def _check_types(section: str, factory, params: dict) -> None:
    types_ = _field_types(factory)
    for key, value in params.items():
        hint = types_.get(key)
        if hint is not None and not _matches(value, hint):
            raise SpecError(f"{section}.{key} must be {_describe(hint)}, got {value!r}")


def _name(value, key: str):
    if not isinstance(value, str):
        raise SpecError(f"{key} must be a name (a string), got {value!r}")
    return value


@dataclass(frozen=True)
class Stages:
    """What one cell runs: its scenario, the stages built for it, the sampling period
    ``dt`` [s] and the step limit (None: the scenario's)."""

    scenario: object
    planner: object
    tracker: object
    sensor: object
    vehicle: object
    dt: float
    max_steps: int | None

    def episode_arguments(self) -> dict:
        """The keywords of :func:`papf.pipeline.episode.run_episode` besides scenario, planner and seed."""
        return {"tracker": self.tracker, "sensor": self.sensor, "vehicle": self.vehicle, "dt": self.dt,
                "max_steps": self.max_steps}


def build_stages(cell: Cell) -> Stages:
    """The :class:`Stages` of one cell; a SpecError names the offending key. A scenario
    family's cell gets the family (its world is drawn per replicate by the runner)."""
    name = _name(cell.get("scenario"), "scenario")
    family_params = cell.section("scenario")
    try:
        if name in FAMILIES:
            scenario = make_family(name, **family_params)
        elif family_params:
            raise SpecError(f"scenario.{next(iter(family_params))}: scenario {name!r} is a named scenario; "
                            f"parameters belong to a family ({', '.join(FAMILIES)})")
        else:
            scenario = get_scenario(name)
    except SpecError:
        raise
    except ValueError as err:
        raise SpecError(f"scenario: {err}") from None
    stages = {}
    for section, registry, make in (("planner", PLANNERS, make_planner), ("tracker", TRACKERS, make_tracker)):
        params = cell.section(section)
        name = _name(params.pop("name", None), f"{section}.name")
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
        _check_types(section, registry[name], params)
        try:
            stages[section] = make(name, **params)
        except ValueError as err:
            raise SpecError(f"{section}: {err}") from None
    sensor_params = cell.section("sensor")
    valid = _valid_fields(RangeBearingSensor)
    for key in sensor_params:
        if key not in valid:
            raise SpecError(f"unknown key sensor.{key}; valid: {', '.join(valid)}")
    _check_types("sensor", RangeBearingSensor, sensor_params)
    try:
        sensor = RangeBearingSensor(**sensor_params)
    except (TypeError, ValueError) as err:
        raise SpecError(f"sensor: {err}") from None
    vehicle_params = cell.section("vehicle")
    vehicle_name = _name(vehicle_params.pop("name", "holonomic"), "vehicle.name")
    if vehicle_name not in VEHICLES:
        raise SpecError(f"vehicle.name: unknown vehicle {vehicle_name!r}; known: {', '.join(VEHICLES)}")
    valid = [f for f in _valid_fields(VEHICLES[vehicle_name]) if f != "name"]
    for key in vehicle_params:
        if key not in valid:
            raise SpecError(f"unknown key vehicle.{key}; valid: {', '.join(valid)}")
    _check_types("vehicle", VEHICLES[vehicle_name], vehicle_params)
    try:
        vehicle = VEHICLES[vehicle_name](**vehicle_params)
    except (TypeError, ValueError) as err:
        raise SpecError(f"vehicle: {err}") from None
    run = cell.section("run")
    for key in run:
        if key not in RUN_KEYS:
            raise SpecError(f"unknown key run.{key}; valid: {', '.join(RUN_KEYS)}")
    dt = run.get("dt", 0.1)
    if isinstance(dt, bool) or not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise SpecError(f"run.dt must be a positive number of seconds, got {dt!r}")
    max_steps = run.get("max_steps")
    if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(max_steps, int)
                                  or not 0 < max_steps <= MAX_STEPS):
        raise SpecError(f"run.max_steps must be a positive integer of at most {MAX_STEPS:,}, got {max_steps!r}")
    return Stages(scenario, stages["planner"], stages["tracker"], sensor, vehicle, float(dt), max_steps)


def _axes(table, where: str) -> dict:
    if not isinstance(table, dict):
        raise SpecError(f"{where} must be a table of dotted parameter = [values]")
    axes = {}
    for key, values in table.items():
        head, _, rest = key.partition(".")
        if key != "scenario" and head not in SECTIONS:
            raise SpecError(f"unknown axis {key!r} in {where}; axes are 'scenario', a family's 'scenario.<parameter>' "
                            f"or dotted keys of {', '.join(s for s in SECTIONS if s != 'scenario')}")
        if key != "scenario" and not rest:
            raise SpecError(f"axis {key!r} in {where} names a section, not a parameter: it would change "
                            f"nothing; did you mean '{key}.name'?")
        if not isinstance(values, list) or not values:
            raise SpecError(f"{where}.{key!r} must be a non-empty list of values")
        canon = [_canonical(v) for v in values]
        if len(set(canon)) != len(canon):
            raise SpecError(f"{where}.{key!r} repeats a value: {values!r}")
        axes[key] = tuple(values)
    return axes


NAME_KEYS = ("scenario", "planner.name", "tracker.name", "vehicle.name")


def _probes(base: dict, sub: Subgrid):
    """The cells that validation builds: every combination of the name axes (scenario,
    planner, tracker, vehicle: they decide which keys a cell's stages take), and with
    each, every value of every other axis in turn (the rest at their first value). That
    is the sum of the other axes' lengths per name combination, not their product."""
    axes = dict(zip(sub.names, sub.values))
    names = [n for n in sub.names if n in NAME_KEYS]
    others = [n for n in sub.names if n not in NAME_KEYS]
    first = dict(base)
    first.update({n: v[0] for n, v in axes.items()})
    for combo in itertools.product(*(axes[n] for n in names)):
        probe = dict(first)
        probe.update(zip(names, combo))
        yield probe, None
        for name in others:
            for value in axes[name][1:]:
                yield {**probe, name: value}, name


def _validate(base: dict, subgrids: tuple[Subgrid, ...]) -> list[str]:
    """Build the probe cells of every sub-grid (:func:`_probes`); refuse axes that change
    nothing; warn of trackers whose model cannot represent the scenario."""
    warnings = []
    takes = {}  # axis key → whether some cell's stage takes it
    columns = []  # the run columns of every probe: every name combination, every value
    for sub in subgrids:
        for params, _ in _probes(base, sub):
            cell = Cell(tuple(sorted(params.items())))
            stages = build_stages(cell)
            columns.append(run_columns(cell, stages))
            scenario, tracker = stages.scenario, stages.tracker
            planner_fields = set(_valid_fields(PLANNERS[params["planner.name"]]))
            tracker_fields = set(_valid_fields(TRACKERS[params["tracker.name"]]))
            measures = tracker_traits(tracker).needs_measurements
            for name in sub.names:
                section, _, key = name.partition(".")
                used = (section == "planner" and key in planner_fields | {"name"}
                        or section == "tracker" and key in tracker_fields | {"name"}
                        or section == "sensor" and measures
                        or section in ("scenario", "vehicle", "run"))
                takes[name] = takes.get(name, False) or used
            moving = scenario.moving if is_family(scenario) else any(o.moving for o in scenario.obstacles)
            if moving and stage_params(tracker).get("model") == "static":
                warnings.append(f"tracker.model = 'static' on scenario {scenario.name!r}, whose obstacles "
                                "move: the filter cannot follow them (model = 'constant-velocity', or leave "
                                "it out to follow the scenario)")
    idle = [name for name, used in takes.items() if not used]
    if idle:
        raise SpecError(f"axis {idle[0]!r} changes nothing: no stage of its cells takes it "
                        "(a planner or tracker without that parameter, or sensor keys with only the oracle)")
    return sorted(set(warnings)), column_kinds(columns)


def _factory_defaults(registry, name: str) -> tuple[tuple[str, object], ...]:
    """(field, default) of a registered stage's constructor, the registry's own keywords
    (``papf-exact``'s ``exact = True``) applied."""
    factory = registry[name]
    target = getattr(factory, "func", factory)
    if not dataclasses.is_dataclass(target):  # any callable: the defaults of its signature
        return tuple(sorted((p.name, None if p.default is p.empty else p.default)
                            for p in keyword_parameters(factory).values() if p.name != "name"))
    defaults = {}
    for f in fields(target):
        if not f.init or f.name == "name":
            continue
        if f.default is not MISSING:
            defaults[f.name] = f.default
        elif f.default_factory is not MISSING:
            defaults[f.name] = repr(f.default_factory())
        else:
            defaults[f.name] = None
    defaults.update(getattr(factory, "keywords", None) or {})
    return tuple(sorted(defaults.items()))


@lru_cache(maxsize=None)
def _template(scenario: str, planner: str, tracker: str, vehicle: str) -> tuple:
    """The (key, default) pairs that make up the configuration of a cell with these names:
    every field of its planner, tracker and vehicle, the sensor's only when the tracker
    takes measurements, and the run's."""
    keys = []
    for section, registry, name in (("planner", PLANNERS, planner), ("tracker", TRACKERS, tracker),
                                    ("vehicle", VEHICLES, vehicle)):
        keys += [(f"{section}.{k}", v) for k, v in _factory_defaults(registry, name)]
    target = getattr(TRACKERS[tracker], "func", TRACKERS[tracker])
    if tracker_traits(target).needs_measurements:
        keys += [(f"sensor.{f.name}", f.default) for f in fields(RangeBearingSensor) if f.init]
    if scenario in FAMILIES:  # a family's parameters make its worlds
        keys += [(f"scenario.{k}", v) for k, v in _factory_defaults(FAMILIES, scenario)]
    keys += [("run.dt", 0.1), ("run.max_steps", None)]
    return tuple(keys)


def configuration(params: dict) -> tuple:
    """What a cell runs, as a hashable key: its names, and every parameter its stages take
    whose value is not the default. Keys that no stage of the cell takes are left out, so
    two cells that differ only in those (or in spelling a default) run the same configuration."""
    names = (params.get("scenario"), params.get("planner.name"), params.get("tracker.name"),
             params.get("vehicle.name", "holonomic"))
    defaults = _template_defaults(*names)
    values = []
    for key, value in params.items():
        if key in defaults and value != defaults[key]:
            values.append((key, tuple(value) if isinstance(value, list) else value))
    return names + tuple(sorted(values))


@lru_cache(maxsize=None)
def _template_defaults(*names) -> dict:
    return {key: (list(v) if isinstance(v, tuple) else v) for key, v in _template(*names)}


def _refuse_duplicates(base: dict, subgrids: tuple[Subgrid, ...]) -> None:
    """Refuse a grid two of whose cells run the same configuration (:func:`configuration`):
    their runs would share seeds and be counted as independent. The message names the
    cells and what tells them apart. Within one sub-grid this is read off its axes (an
    axis that some name combination does not take, with two values or more); across
    sub-grids every cell's configuration is compared."""
    for sub in subgrids:
        axes = dict(zip(sub.names, sub.values))
        name_axes = [n for n in sub.names if n in NAME_KEYS]
        for combo in itertools.product(*(axes[n] for n in name_axes)):
            params = {**base, **dict(zip(name_axes, combo))}
            names = (params.get("scenario"), params.get("planner.name"), params.get("tracker.name"),
                     params.get("vehicle.name", "holonomic"))
            taken = _template_defaults(*names)
            where = ", ".join(f"{n} = {v!r}" for n, v in zip(name_axes, combo))
            for key, values in axes.items():
                if key in NAME_KEYS or len(values) < 2:
                    continue
                if key not in taken:
                    raise SpecError(f"the cells with {where or 'the base names'} and {key} = {values[0]!r} / "
                                    f"{values[1]!r} run the same configuration: no stage of theirs takes {key}; "
                                    "move that axis into a [[subgrid]] with the stages that take it")
                plain = [tuple(v) if isinstance(v, list) else v for v in values]
                if len(set(plain)) < len(plain):
                    raise SpecError(f"{key} = {values!r} has two equal values (such as 20 and 20.0): "
                                    "their cells would run the same configuration")
    if len(subgrids) < 2:
        return
    seen: dict = {}
    for cell in Cells(base, subgrids):
        key = configuration(dict(cell.params))
        first = seen.setdefault(key, cell)
        if first is not cell:
            a, b = dict(first.params), dict(cell.params)
            differ = sorted(k for k in set(a) | set(b) if _canonical(a.get(k)) != _canonical(b.get(k)))
            taken = _template_defaults(*key[:4])
            idle = [k for k in differ if k not in taken]
            why = (f"no stage of theirs takes {', '.join(idle)}; move that axis into a [[subgrid]] with the "
                   "stages that take it" if idle else "their values are equal (or the default)")
            what = ", ".join(f"{k} = {a.get(k)!r} / {b.get(k)!r}" for k in differ)
            raise SpecError(f"cells {first.index} and {cell.index} run the same configuration ({what}): {why}")


def parse_spec(raw: dict, *, max_runs: int = MAX_RUNS) -> GridSpec:
    """Validate a spec (a dict as read from TOML) and describe its cells (generated on
    demand). Refused before any run: unknown keys, wrong types, bad values, axes that
    change nothing, and grids of more than ``max_runs`` runs."""
    if not isinstance(raw, dict):
        raise SpecError("a grid spec must be a table")
    for key in raw:
        if key not in TOP_LEVEL:
            raise SpecError(f"unknown key {key!r}; valid: {', '.join(TOP_LEVEL)}")
    _check_integers(raw, "")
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
    subgrid_tables = raw.get("subgrid", [{}])
    if not isinstance(subgrid_tables, list) or not all(isinstance(g, dict) for g in subgrid_tables):
        raise SpecError("subgrid must be a list of tables ([[subgrid]])")
    subgrids = []
    for i, table in enumerate(subgrid_tables):
        for key in table:
            if key != "axes":
                raise SpecError(f"unknown key subgrid[{i}].{key}; valid: axes")
        axes = dict(top_axes)
        axes.update(_axes(table.get("axes", {}), f"subgrid[{i}].axes"))
        subgrids.append(Subgrid(tuple(axes), tuple(axes.values())))
    subgrids = tuple(subgrids)
    upper = sum(sub.size for sub in subgrids) * replicates
    if upper > max_runs:
        raise SpecError(f"the grid has {upper:,} runs (cells x replicates), more than the limit of {max_runs:,}; "
                        "split it, or raise the limit with --max-runs")
    warnings, parameters = _validate(base, subgrids)
    _refuse_duplicates(base, subgrids)
    return GridSpec(base, subgrids, replicates, seed, steps, raw, tuple(warnings), parameters)


def builtin_grids() -> list[str]:
    """The names of the shipped grid specs (``papf grid run NAME`` runs one)."""
    return sorted(entry.name[:-5] for entry in GRIDS.iterdir() if entry.name.endswith(".toml"))


def load_spec(path, *, max_runs: int = MAX_RUNS) -> GridSpec:
    """Read and validate a TOML grid spec: a file, or the name of a shipped one
    (:func:`builtin_grids`) when no file of that name exists."""
    if isinstance(path, str) and not Path(path).is_file() and path in builtin_grids():
        path = GRIDS / f"{path}.toml"
    path = path if isinstance(path, Traversable) else Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise SpecError(f"spec file not found: {path}") from None
    except OSError as err:
        raise SpecError(f"cannot read spec file {path}: {err.strerror or err}") from None
    except UnicodeDecodeError:
        raise SpecError(f"spec file {path} is not text (UTF-8)") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SpecError(f"malformed spec {path}: {err}") from None
    return parse_spec(raw, max_runs=max_runs)

