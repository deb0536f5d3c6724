"""Planners by name (a :class:`papf.core.registry.Registry`)."""

from __future__ import annotations

from functools import partial

from papf.core.registry import Registry
from papf.planning.guided import GuidedPAPF
from papf.planning.planners import ClassicAPF, ProbabilisticAPF, RiskSampling, VelocityAwarePAPF

PLANNERS = Registry("planner", {
    "papf": ProbabilisticAPF,
    "papf-exact": partial(ProbabilisticAPF, exact=True),
    "apf": ClassicAPF,
    "risk-sampling": RiskSampling,
    "papf-velocity": VelocityAwarePAPF,
    "papf-guided": GuidedPAPF,
})


def make_planner(name: str, **params):
    """The registered planner ``name`` built with ``params``."""
    return PLANNERS.build(name, **params)
