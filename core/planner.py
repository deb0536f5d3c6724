"""The planner's contract: estimates and the goal in, a heading command out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from papf.core.contracts import declared, stage_name


@dataclass(frozen=True)
class Command:
    """A planner's output for one step.

    heading : commanded course χ [rad], eq. (19)
    force : (2,) total force F_total, eq. (18)
    probabilities : (n,) p_i the planner computed, or None if it computed none
    """

    heading: float
    force: np.ndarray
    probabilities: np.ndarray | None = None


@runtime_checkable
class Planner(Protocol):
    """Turns the vehicle's position and heading, the goal and the obstacle estimates into a
    heading command. ``means`` (n, 2) [m], ``covs`` (n, 2, 2) [m²]; n may be 0.

    Capabilities (class attributes; these defaults hold for a planner that does not set
    them):

    uses_velocity : the loop also hands ``command`` the estimates' ``velocities`` (n, 2),
        ``velocity_covs`` (n, 2, 2), position–velocity ``cross_covs`` (n, 2, 2) and the
        vehicle's current speed ``own_speed``, as keywords
    safety_radius : the R_s [m] its ``Command.probabilities`` are computed with; when it is
        the scenario's danger radius the loop logs those p_i instead of computing them again
    keeps_state : it remembers between steps (a route, say); the loop calls its
        ``reset()`` at the start of every episode
    """

    name: str
    uses_velocity: bool = False
    safety_radius: float | None = None
    keeps_state: bool = False

    def command(self, position: np.ndarray, heading: float, goal: np.ndarray,
                means: np.ndarray, covs: np.ndarray, rng: np.random.Generator) -> Command: ...


@dataclass(frozen=True)
class PlannerTraits:
    """What the loop knows of a planner (:func:`traits`)."""

    name: str
    uses_velocity: bool
    safety_radius: float | None
    keeps_state: bool = False


def traits(planner) -> PlannerTraits:
    """The planner's name and declared capabilities."""
    caps = declared(planner, Planner)
    return PlannerTraits(stage_name(planner), bool(caps["uses_velocity"]), caps["safety_radius"],
                         bool(caps["keeps_state"]))
