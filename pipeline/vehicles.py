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
