"""The vehicle's contract: a state and a heading command in, the next state out."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from papf.core.contracts import declared, stage_name


@dataclass(frozen=True)
class VehicleState:
    """Position [m], heading χ [rad] and speed [m/s]."""

    x: float
    y: float
    heading: float
    speed: float


@runtime_checkable
class Vehicle(Protocol):
    """Advances the state by one sampling period under a heading command.

    Capabilities (these defaults hold for a vehicle that does not set them):

    speed : the speed it starts at [m/s] (eq. (5)'s u = 1 m/s)
    """

    name: str
    speed: float = 1.0

    def step(self, state: VehicleState, heading_command: float, dt: float) -> VehicleState: ...


@dataclass(frozen=True)
class VehicleTraits:
    name: str
    speed: float


def traits(vehicle) -> VehicleTraits:
    return VehicleTraits(stage_name(vehicle), declared(vehicle, Vehicle)["speed"])
