"""The closed loop of papf: estimate stage → planner → vehicle, and the scenarios it runs."""

from papf.pipeline.episode import Episode, run_episode
from papf.pipeline.scenarios import SCENARIOS, ObstaclePrior, Scenario, get_scenario
from papf.pipeline.vehicles import HolonomicVehicle, UnicycleVehicle, VehicleState

__all__ = ["Episode", "HolonomicVehicle", "ObstaclePrior", "SCENARIOS", "Scenario", "UnicycleVehicle", "VehicleState",
           "get_scenario", "run_episode"]
