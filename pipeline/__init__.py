"""The closed loop of papf: estimate stage → planner → vehicle, and the scenarios it runs.

The names below are loaded when first used, so that importing one light module of the
package (the outcome labels, the table schema) does not load the loop, the planners and
their compiled kernels."""

from papf.core import numba_cache

numba_cache.configure()  # before any compiled module: numba's cache keyed by papf's sources

from importlib import import_module  # noqa: E402

_WHERE = {"Episode": "episode", "run_episode": "episode", "SCENARIOS": "scenarios", "ObstaclePrior": "scenarios",
          "Scenario": "scenarios", "get_scenario": "scenarios", "HolonomicVehicle": "vehicles",
          "UnicycleVehicle": "vehicles", "VehicleState": "vehicles"}

__all__ = sorted(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        return getattr(import_module(f"papf.pipeline.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'papf.pipeline' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
