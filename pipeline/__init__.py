"""The closed loop of papf: estimate stage → planner → vehicle, and the scenarios it runs."""

from pipeline.episode import Episode, run_episode
from pipeline.scenarios import SCENARIOS, ObstaclePrior, Scenario, get_scenario
from pipeline.vehicles import HolonomicVehicle, VehicleState

__all__ = ["Episode", "HolonomicVehicle", "ObstaclePrior", "SCENARIOS", "Scenario", "VehicleState",
           "get_scenario", "run_episode"]
