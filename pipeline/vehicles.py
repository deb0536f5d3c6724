"""Vehicle models: a state and a heading command in, the next state out."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from planning.validation import check_positive


@dataclass(frozen=True)
class VehicleState:
    """Position [m], heading χ [rad] and speed [m/s]."""

    x: float
    y: float
    heading: float
    speed: float


@runtime_checkable
class Vehicle(Protocol):
    """Advances the state by one sampling period under a heading command."""

    name: str

    def step(self, state: VehicleState, heading_command: float, dt: float) -> VehicleState: ...


@dataclass(frozen=True)
class HolonomicVehicle:
    """The paper's kinematic model, eq. (5): x += u cos χ T, y += u sin χ T, with the
    commanded heading taken at once and constant speed u."""

    speed: float = 1.0
    name: str = "holonomic"

    def __post_init__(self):
        check_positive(self.speed, "speed")

    def step(self, state, heading_command, dt):
        chi = float(heading_command)
        return VehicleState(
            state.x + self.speed * math.cos(chi) * dt,
            state.y + self.speed * math.sin(chi) * dt,
            chi,
            self.speed,
        )


@dataclass(frozen=True)
class UnicycleVehicle:
    """A unicycle that tracks the commanded heading within its limits.

    Each step the heading turns towards the command by at most ``max_turn_rate`` · T, and
    the speed moves towards ``speed`` by at most ``max_acceleration`` · T (instantly if
    None); then x += v cos χ T, y += v sin χ T. A fast vehicle with a small turn rate
    cannot follow a sharp avoidance path: the paper's remark.

    Parameters
    ----------
    speed : cruise speed u [m/s]
    max_turn_rate : [rad/s]
    max_acceleration : [m/s²], or None
    """

    speed: float = 1.0
    max_turn_rate: float = 0.5
    max_acceleration: float | None = None
    name: str = "unicycle"

    def __post_init__(self):
        check_positive(self.speed, "speed")
        check_positive(self.max_turn_rate, "max_turn_rate")
        if self.max_acceleration is not None:
            check_positive(self.max_acceleration, "max_acceleration")

    def step(self, state, heading_command, dt):
        error = math.remainder(float(heading_command) - state.heading, 2 * math.pi)
        limit = self.max_turn_rate * dt
        chi = state.heading + max(-limit, min(limit, error))
        v = self.speed
        if self.max_acceleration is not None:
            dv = self.max_acceleration * dt
            v = state.speed + max(-dv, min(dv, self.speed - state.speed))
        return VehicleState(state.x + v * math.cos(chi) * dt, state.y + v * math.sin(chi) * dt,
                            math.remainder(chi, 2 * math.pi), v)
