"""Episode metrics, from the per-step table of one episode."""

from __future__ import annotations

import math

import numba
import numpy as np
import pandas as pd

from papf.core.angles import wrap_angle
from papf.pipeline.assignment import least_cost_assignment
from papf.pipeline.path_risk import path_probability


def path_length(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.sum(np.hypot(np.diff(x), np.diff(y))))


def heading_variation(heading: np.ndarray) -> float:
    """Total turning Σ|Δχ| [rad]: a smooth path has little, a fluctuating one much."""
    heading = heading[np.isfinite(heading)]
    return float(np.sum(np.abs(wrap_angle(np.diff(heading))))) if heading.size > 1 else 0.0


def position_errors(steps: pd.DataFrame, n: int):
    """Per step and obstacle: the estimate error e = μ̂ − x_true (steps, n, 2) and the
    position covariance (steps, n, 2, 2), from a per-step table; NaN where no confirmed
    track follows it."""
    def block(prefix):  # (steps, n) from the columns prefix_1 … prefix_n
        return np.stack([steps[f"{prefix}_{i + 1}"].to_numpy(float) for i in range(n)], axis=1).reshape(len(steps), n)

    err = np.stack([block("est_x") - block("truth_x"), block("est_y") - block("truth_y")], axis=-1)
    sxx, sxy, syy = block("est_sxx"), block("est_sxy"), block("est_syy")
    cov = np.stack([np.stack([sxx, sxy], axis=-1), np.stack([sxy, syy], axis=-1)], axis=-2)
    return err, cov


def nees(err: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """Position NEES eᵀP⁻¹e (2 degrees of freedom) for every (step, obstacle); NaN where
    there is no estimate."""
    sxx, sxy, syy = cov[..., 0, 0], cov[..., 0, 1], cov[..., 1, 1]
    det = sxx * syy - sxy * sxy
    ex, ey = err[..., 0], err[..., 1]
    return (syy * ex * ex - 2 * sxy * ex * ey + sxx * ey * ey) / det


def episode_metrics(xy, command, p_any, truth, err, cov, dt: float, danger_radius: float, first_scan) -> dict:
    """The summary metrics of one episode from its per-step arrays: the vehicle's
    positions (steps, 2), heading commands (steps,), p_any (steps,), the true positions
    (steps, n, 2), the paired estimates' errors (steps, n, 2) and covariances
    (steps, n, 2, 2), NaN where no confirmed track follows an obstacle."""
    x, y = xy[:, 0], xy[:, 1]
    n = truth.shape[1]
    moving = p_any[:-1]  # the risk over the steps the vehicle moved through
    out = {
        "path_length_m": path_length(x, y),
        "max_p_any": float(np.max(p_any)),
        "mean_p_any": float(np.mean(moving)) if len(moving) else float(p_any[0]),
        "integrated_risk_s": float(np.sum(moving) * dt),
        "heading_variation_rad": heading_variation(command),
    }
    if n:
        clearance = np.hypot(truth[..., 0] - x[:, None], truth[..., 1] - y[:, None]).min(axis=1)
        out["min_clearance_m"] = float(clearance.min())
        # sampling periods with a true obstacle within R_s
        out["time_in_danger_s"] = float(np.count_nonzero(clearance <= danger_radius) * dt)
    else:
        out["min_clearance_m"] = float("inf")
        out["time_in_danger_s"] = 0.0
    out["entered_danger_zone"] = bool(out["min_clearance_m"] <= danger_radius)
    start = 0 if first_scan is None else first_scan
    err, cov = err[start:], cov[start:]
    values = nees(err, cov)
    have = np.isfinite(values)
    out["pos_rmse_m"] = float(np.sqrt(np.mean(np.sum(err[have] ** 2, axis=-1)))) if have.any() else float("nan")
    out["nees_mean"] = float(np.mean(values[have])) if have.any() else float("nan")
    return out


def safety_metrics(min_clearance: float, scenario) -> dict:
    """Graded safety, not only the flag: how deep a true obstacle came inside R_s
    (``violation_depth_m`` = max(0, R_s − minimum clearance)) and the clearance beyond the
    collision radius (``collision_clearance_m``, negative: a collision). How long it was
    inside, ``time_in_danger_s``, is among :func:`episode_metrics`."""
    return {"violation_depth_m": float(max(0.0, scenario.danger_radius - min_clearance)),
            "collision_clearance_m": float(min_clearance - scenario.collision_radius)}


def spl(reached: bool, path_length: float, start, goal, reference: float | None = None) -> float:
    """Success weighted by path length (Anderson et al. 2018), one episode's term:
    S ℓ / max(p, ℓ), p the path length and ℓ the ``reference`` length (default the
    straight start–goal distance; a NaN reference, no such path, gives NaN)."""
    straight = math.hypot(goal[0] - start[0], goal[1] - start[1]) if reference is None else float(reference)
    if not math.isfinite(straight):
        return float("nan")
    if not reached:
        return 0.0
    return float(straight / max(path_length, straight)) if straight > 0 else 1.0


NO_PRIOR_RISK = {"prior_danger_p": float("nan"), "prior_collision_p": float("nan")}


def prior_path_risk(path: np.ndarray, scenario) -> dict:
    """The probability under the scenario's prior that a true obstacle comes within R_s
    (``prior_danger_p``) and within the collision radius (``prior_collision_p``) of this
    episode's path, its (steps, 2) positions (:mod:`papf.pipeline.path_risk`); NaN for
    moving obstacles."""
    if any(o.moving for o in scenario.obstacles):
        return dict(NO_PRIOR_RISK)
    path = np.asarray(path, float)
    return {"prior_danger_p": path_probability(path, scenario.obstacles, scenario.danger_radius),
            "prior_collision_p": path_probability(path, scenario.obstacles, scenario.collision_radius)}


# Multi-object tracking metrics: cut-off distance c [m] and order p of OSPA and GOSPA
OSPA_CUTOFF = 5.0
OSPA_ORDER = 2


@numba.njit(cache=True)
def ospa_gospa_kernel(truth, means, c, order):
    """(OSPA, GOSPA) between ``truth`` (n, 2) and ``means`` (m, 2), compiled, from one least
    total Σ min(d, c)^p (:func:`papf.pipeline.assignment.least_cost_assignment`): both
    minimise the same cost (GOSPA with α = 2 counts a pair beyond c as a miss and a false
    track, c^p/2 each: the same cost), so one assignment gives both."""
    n, m = truth.shape[0], means.shape[0]
    if n == 0 and m == 0:
        return 0.0, 0.0
    if n == 0 or m == 0:
        return c, (c**order / 2 * (n + m)) ** (1.0 / order)
    cost = np.empty((n, m))
    for i in range(n):
        for q in range(m):
            cost[i, q] = min(np.hypot(truth[i, 0] - means[q, 0], truth[i, 1] - means[q, 1]), c) ** order
    rows, cols = least_cost_assignment(cost)
    total = 0.0
    for q in range(rows.shape[0]):
        total += cost[rows[q], cols[q]]
    return (((total + c**order * abs(n - m)) / max(n, m)) ** (1.0 / order),
            (total + c**order / 2 * abs(n - m)) ** (1.0 / order))


def ospa_and_gospa(truth: np.ndarray, means: np.ndarray, c: float = OSPA_CUTOFF, p: int = OSPA_ORDER):
    """(:func:`ospa`, :func:`gospa`) from one assignment (:func:`ospa_gospa_kernel`)."""
    truth = np.ascontiguousarray(np.asarray(truth, float).reshape(-1, 2))
    means = np.ascontiguousarray(np.asarray(means, float).reshape(-1, 2))
    ospa_value, gospa_value = ospa_gospa_kernel(truth, means, float(c), int(p))
    return float(ospa_value), float(gospa_value)


def ospa(truth: np.ndarray, means: np.ndarray, c: float = OSPA_CUTOFF, p: int = OSPA_ORDER) -> float:
    """OSPA distance (Schuhmacher, Vo & Vo 2008) between the true positions (n, 2) and the
    estimated ones (m, 2) [m]: ((min Σ min(d, c)^p + c^p |n − m|) / max(n, m))^(1/p);
    0 when both are empty, c when one is."""
    return ospa_and_gospa(truth, means, c, p)[0]


def gospa(truth: np.ndarray, means: np.ndarray, c: float = OSPA_CUTOFF, p: int = OSPA_ORDER) -> float:
    """GOSPA distance with α = 2 (Rahmathullah, García-Fernández & Svensson 2017) [m]:
    (min Σ min(d, c)^p + c^p/2 (missed + false))^(1/p), not normalised by the set sizes,
    so that a missed obstacle and a false track each cost c^p/2."""
    return ospa_and_gospa(truth, means, c, p)[1]


def track_breaks(paired_ids: np.ndarray) -> int:
    """Times an obstacle's paired track changed identity: ``paired_ids`` (steps, n), the id
    of the confirmed track paired with each obstacle at each step (−1: none); a gap in
    between does not count, a different id after it does."""
    breaks = 0
    for column in np.asarray(paired_ids).T:
        ids = column[column >= 0]
        breaks += int(np.count_nonzero(ids[1:] != ids[:-1]))
    return breaks
