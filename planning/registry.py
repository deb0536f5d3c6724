"""Planners by name: a read-only mapping from registry name to a constructor."""

from __future__ import annotations

from functools import partial
from types import MappingProxyType

from planning.planners import ClassicAPF, ProbabilisticAPF, RiskSampling, VelocityAwarePAPF

PLANNERS = MappingProxyType({
    "papf": ProbabilisticAPF,
    "papf-exact": partial(ProbabilisticAPF, exact=True),
    "apf": ClassicAPF,
    "risk-sampling": RiskSampling,
    "papf-velocity": VelocityAwarePAPF,
})


def build(kind: str, registry, name: str, params: dict):
    """The stage ``name`` of ``registry`` built with ``params``; an unknown name or keyword
    argument is a ValueError that names the ``kind`` and lists the known names."""
    try:
        factory = registry[name]
    except KeyError:
        raise ValueError(f"unknown {kind} {name!r}; known: {', '.join(registry)}") from None
    try:
        return factory(**params)
    except TypeError as err:
        raise ValueError(f"{kind} {name!r}: {err}") from None


def make_planner(name: str, **params):
    """The registered planner ``name`` built with ``params``."""
    return build("planner", PLANNERS, name, params)
