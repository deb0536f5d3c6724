"""Vehicle models: a state and a heading command in, the next state out
(:class:`papf.core.vehicle.Vehicle`; ``VehicleState`` is importable from here too)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from papf.core.angles import wrap_scalar
from papf.core.registry import Registry
from papf.core.validation import check_positive
from papf.core.vehicle import Vehicle, VehicleState


@dataclass(frozen=True)
class HolonomicVehicle(Vehicle):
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
class UnicycleVehicle(Vehicle):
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
        error = wrap_scalar(float(heading_command) - state.heading)
        limit = self.max_turn_rate * dt
        chi = state.heading + max(-limit, min(limit, error))
        v = self.speed
        if self.max_acceleration is not None:
            dv = self.max_acceleration * dt
            v = state.speed + max(-dv, min(dv, self.speed - state.speed))
        return VehicleState(state.x + v * math.cos(chi) * dt, state.y + v * math.sin(chi) * dt,
                            wrap_scalar(chi), v)


VEHICLES = Registry("vehicle", {"holonomic": HolonomicVehicle, "unicycle": UnicycleVehicle})
