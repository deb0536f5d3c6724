"""The parameter columns of a runs row: what ran, not what the spec said.

Every stage a run built records its effective parameters (its constructor fields,
defaults included) as dotted columns: ``planner.eta_p``, ``tracker.confirm``,
``sensor.sigma_range``, ``vehicle.speed``, ``run.dt``, ``run.max_steps``. A spec key that
the run's stage does not take is NaN in its row (the classic APF's rows have no
``planner.eta_p``), and so are the sensor's keys when the tracker takes no measurements.
"""

from __future__ import annotations

import json
import math
from dataclasses import fields, is_dataclass

from papf.core.contracts import stage_name
from papf.core.tracker import traits as tracker_traits
from papf.pipeline.families import is_family

# The registry name goes in ``<section>.name``; the class's own ``name`` is not a parameter.
_NOT_PARAMETERS = ("name",)


def stage_params(stage) -> dict:
    """A stage's effective parameters: its ``params()`` if it defines one, else the init
    fields of a dataclass (any other object records none)."""
    own = getattr(stage, "params", None)
    if callable(own):
        values = dict(own())
    elif is_dataclass(stage):
        values = {f.name: getattr(stage, f.name) for f in fields(stage) if f.init}
    else:
        values = {}
    return {k: _cell_value(v) for k, v in values.items() if k not in _NOT_PARAMETERS}


def _cell_value(value):
    """A value a Parquet column can hold: numbers and strings as they are, booleans and
    lists as their TOML spelling, None as NaN, any other object by its repr."""
    if value is None:
        return math.nan
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str)):
        return value
    if isinstance(value, (tuple, list)):
        return json.dumps([_cell_value(v) for v in value])
    return repr(value)


def run_columns(cell, stages) -> dict:
    """The dotted parameter columns of one run of ``cell`` with the
    :class:`~papf.experiments.spec.Stages` built for it."""
    scenario, tracker = stages.scenario, stages.tracker
    columns = {"scenario": scenario.name}
    if is_family(scenario):  # its parameters
        columns.update({f"scenario.{k}": v for k, v in stage_params(scenario).items()})
    for section, stage in (("planner", stages.planner), ("tracker", tracker), ("vehicle", stages.vehicle)):
        columns[f"{section}.name"] = cell.get(f"{section}.name", stage_name(stage))
        columns.update({f"{section}.{k}": v for k, v in stage_params(stage).items()})
    if tracker_traits(tracker).needs_measurements:
        columns.update({f"sensor.{k}": v for k, v in stage_params(stages.sensor).items()})
    columns["run.dt"] = float(stages.dt)
    columns["run.max_steps"] = int(scenario.max_steps if stages.max_steps is None else stages.max_steps)
    return columns


def column_kinds(rows) -> dict[str, str]:
    """{column: "number" | "text"} over several rows of run columns: a column is a number
    if every value it has is one (NaN included)."""
    kinds: dict[str, str] = {}
    for row in rows:
        for name, value in row.items():
            numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
            if kinds.get(name) != "text":
                kinds[name] = "number" if numeric else "text"
    return kinds
