"""What the episode loop records each step: raw values, nothing computed from them."""

from __future__ import annotations

import numpy as np


class Recording:
    """Preallocated per-step arrays of one episode (``size`` steps at most, ``n`` true
    obstacles), the estimates whenever they change, and how the loop ended. The tables
    and the summary are made from it by :mod:`papf.pipeline.evaluation`."""

    def __init__(self, size: int, n: int, dt: float):
        self.n, self.dt = n, dt
        self.t = np.full(size, np.nan)
        self.xy = np.full((size, 2), np.nan)
        self.heading = np.full(size, np.nan)
        self.command = np.full(size, np.nan)
        self.force = np.full((size, 2), np.nan)
        self.truth = np.full((size, n, 2), np.nan)
        self.detections = np.full(size, np.nan)
        self.p: list[np.ndarray] = []  # per step, p_i of every estimate handed to the planner
        self.spans: list[tuple[int, object]] = []  # (first step, EstimateSet) whenever the estimates change
        self.rows = 0
        # how the loop ended, set by the loop
        self.reached = self.collided = False
        self.first_scan: int | None = None
        self.deterministic = False
        self.final_state = None

    def record(self, k, t, state, cmd, p, estimates, truth, scan) -> None:
        self.t[k] = t
        xy = self.xy
        xy[k, 0] = state.x
        xy[k, 1] = state.y
        self.heading[k] = state.heading
        if cmd is not None:
            self.command[k] = cmd.heading
            self.force[k] = cmd.force
        self.truth[k] = truth
        if scan is not None:
            self.detections[k] = len(scan.z)
            self.first_scan = k if self.first_scan is None else self.first_scan
        if not self.spans or estimates is not self.spans[-1][1]:
            self.spans.append((k, estimates))
        self.p.append(p)
        self.rows = k + 1
