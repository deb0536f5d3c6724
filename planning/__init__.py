"""Planning under obstacle uncertainty: the probability of collision (eq. (12)) and the
planners built on it."""

from papf.core import numba_cache

numba_cache.configure()  # before any compiled module: numba's cache keyed by papf's sources

from papf.planning.collision import collision_probability, collision_probability_gradient  # noqa: E402

__all__ = ["collision_probability", "collision_probability_gradient"]
