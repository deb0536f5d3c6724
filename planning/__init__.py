"""Planning under obstacle uncertainty: the probability of collision (eq. (12)) and the
planners built on it."""

from papf.planning.collision import collision_probability, collision_probability_gradient

__all__ = ["collision_probability", "collision_probability_gradient"]
