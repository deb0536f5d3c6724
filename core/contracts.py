"""Reading a stage's declared capabilities: the one place that does.

Each role's Protocol (:mod:`papf.core.planner`, :mod:`papf.core.tracker`,
:mod:`papf.core.sensor`, :mod:`papf.core.vehicle`) declares its capabilities as typed
class attributes with defaults. A stage that subclasses its Protocol inherits them; one
written without it (as the README's examples are) has the defaults for what it does not
set. :func:`declared` reads them once per stage, so the episode loop reads plain fields
and never probes a stage.
"""

from __future__ import annotations

import typing


def capabilities(protocol) -> dict[str, object]:
    """The capabilities a Protocol declares: its annotated attributes that have a default
    (an attribute without one, such as ``name``, is required, not a capability)."""
    hints = typing.get_type_hints(protocol)
    return {name: getattr(protocol, name) for name in hints if name in vars(protocol)}


def declared(stage, protocol) -> dict[str, object]:
    """``stage``'s value of each capability of ``protocol``, the Protocol's default where
    the stage does not set it."""
    return {name: getattr(stage, name, default) for name, default in capabilities(protocol).items()}


def stage_name(stage) -> str:
    """A stage's ``name``, else its class name (the runs table's planner/tracker/vehicle)."""
    return getattr(stage, "name", type(stage).__name__)
