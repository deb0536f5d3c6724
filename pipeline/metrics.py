"""Episode metrics, from the per-step table of one episode."""

from __future__ import annotations

import numpy as np
import pandas as pd


def union_probability(p: np.ndarray) -> np.ndarray:
    """P(any obstacle in the danger zone) = 1 − Π(1 − p_i) for independent obstacles
    (the risk of eq. (7)); p is (steps, n), the result (steps,)."""
    if p.shape[-1] == 0:
        return np.zeros(p.shape[:-1])
    with np.errstate(divide="ignore"):  # p = 1 exactly gives log(0) = −inf, and 1 as it should
        return -np.expm1(np.sum(np.log1p(-np.minimum(p, 1.0)), axis=-1))


def wrap_angle(angle):
    """Angles wrapped to (−π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(angle), 2 * np.pi)


def path_length(x: np.ndarray, y: np.ndarray) -> float:
    return float(np.sum(np.hypot(np.diff(x), np.diff(y))))


def heading_variation(heading: np.ndarray) -> float:
    """Total turning Σ|Δχ| [rad]: a smooth path has little, a fluctuating one much."""
    heading = heading[np.isfinite(heading)]
    return float(np.sum(np.abs(wrap_angle(np.diff(heading))))) if heading.size > 1 else 0.0


def position_errors(steps: pd.DataFrame, n: int):
    """Per step and obstacle: the estimate error e = μ̂ − x_true (steps, n, 2) and the
    position covariance (steps, n, 2, 2); NaN where no confirmed track follows it."""
    def block(prefix):  # (steps, n) from the columns prefix_1 … prefix_n, in one pass
        return steps[[f"{prefix}_{i + 1}" for i in range(n)]].to_numpy(float).reshape(len(steps), n)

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


def episode_metrics(steps: pd.DataFrame, n: int, dt: float, danger_radius: float, first_scan) -> dict:
    """The summary metrics of one episode from its per-step table."""
    x, y = steps["x"].to_numpy(), steps["y"].to_numpy()
    p_any = steps["p_any"].to_numpy()
    moving = p_any[:-1]  # the risk over the steps the vehicle moved through
    out = {
        "path_length_m": path_length(x, y),
        "max_p_any": float(np.max(p_any)),
        "mean_p_any": float(np.mean(moving)) if len(moving) else float(p_any[0]),
        "integrated_risk_s": float(np.sum(moving) * dt),
        "heading_variation_rad": heading_variation(steps["heading_command"].to_numpy()),
    }
    if n:
        tx = np.stack([steps[f"truth_x_{i + 1}"] for i in range(n)], axis=1)
        ty = np.stack([steps[f"truth_y_{i + 1}"] for i in range(n)], axis=1)
        clearance = np.hypot(tx - x[:, None], ty - y[:, None]).min(axis=1)
        out["min_clearance_m"] = float(clearance.min())
    else:
        out["min_clearance_m"] = float("inf")
    out["entered_danger_zone"] = bool(out["min_clearance_m"] <= danger_radius)
    err, cov = position_errors(steps, n)
    start = 0 if first_scan is None else first_scan
    err, cov = err[start:], cov[start:]
    values = nees(err, cov)
    have = np.isfinite(values)
    out["pos_rmse_m"] = float(np.sqrt(np.mean(np.sum(err[have] ** 2, axis=-1)))) if have.any() else float("nan")
    out["nees_mean"] = float(np.mean(values[have])) if have.any() else float("nan")
    return out
