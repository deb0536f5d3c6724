"""How an episode ended: one label per episode."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from papf.core.angles import wrap_angle
from papf.core.validation import check_positive

OUTCOMES = ("reached", "collided", "stuck", "oscillating", "timeout")


@dataclass(frozen=True)
class OutcomeRules:
    """Parameters of the labels of an episode that did not reach the goal.

    collided : a true obstacle came within the scenario's ``collision_radius`` (the episode
        ends there)
    stuck : at the step limit, the distance to the goal shrank by less than
        ``stuck_progress_m`` over the last ``window_s`` seconds (the APF local minimum)
    oscillating : at the step limit, not stuck, but the heading command reversed its turn
        by more than ``flip_rad`` on at least ``flip_fraction`` of the steps of the window
    timeout : none of these
    """

    window_s: float = 20.0
    stuck_progress_m: float = 1.0
    flip_rad: float = 0.3
    flip_fraction: float = 0.2

    def __post_init__(self):
        check_positive(self.window_s, "window_s")
        check_positive(self.stuck_progress_m, "stuck_progress_m")
        check_positive(self.flip_rad, "flip_rad")
        if not 0 < self.flip_fraction <= 1:
            raise ValueError(f"flip_fraction must be in (0, 1], got {self.flip_fraction!r}")

    def classify(self, *, reached: bool, collided: bool, goal_distance: np.ndarray, command: np.ndarray,
                 dt: float) -> str:
        """The label, from the per-step distance to the goal and heading commands."""
        if collided:
            return "collided"
        if reached:
            return "reached"
        window = max(2, int(round(self.window_s / dt)))
        if len(goal_distance) > window and goal_distance[-window - 1] - goal_distance[-1] < self.stuck_progress_m:
            return "stuck"
        turns = wrap_angle(np.diff(command[np.isfinite(command)][-window:]))
        flips = (np.abs(turns[1:]) > self.flip_rad) & (np.abs(turns[:-1]) > self.flip_rad) & (
            np.sign(turns[1:]) != np.sign(turns[:-1]))
        if len(flips) and flips.mean() >= self.flip_fraction:
            return "oscillating"
        return "timeout"
