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


def make_planner(name: str, **params):
    """The registered planner ``name`` built with ``params``; unknown names and keyword
    arguments are a ValueError that lists the valid ones."""
    try:
        factory = PLANNERS[name]
    except KeyError:
        raise ValueError(f"unknown planner {name!r}; known: {', '.join(PLANNERS)}") from None
    try:
        return factory(**params)
    except TypeError as err:
        raise ValueError(f"planner {name!r}: {err}") from None
