"""The prior risk of an executed path: the probability, under an obstacle's prior N(μ, Σ),
that the obstacle lies within a radius of some point of the path.

This is the population rate of ``entered_danger_zone`` (radius R_s) and of ``collided``
(the collision radius) for a cell whose path does not depend on the drawn world (the
oracle with a planner that draws no random numbers): every replicate drives the same path,
only the truth is drawn, so the sampled rate over replicates estimates exactly this number.

The event is the one the episode tests: the truth within ``radius`` of one of the path's
*points* (the vehicle's positions at the sampling times), i.e. inside the union of disks
centred on them. For each horizontal line y = c the union meets the line in a union of
intervals; x | y is Gaussian, so the line's mass is a sum of Φ differences, and the
integral over y (against the marginal density of y) is a composite Simpson rule on a fine
grid. Obstacles are drawn independently, so the risk of the union over obstacles is
1 − Π(1 − P_i).
"""

from __future__ import annotations

import math

import numba
import numpy as np

# Simpson nodes over the y-extent of the disks' union within ±8 σ_y of the mean: the line
# mass has kinks at disk tops and bottoms (a square-root edge), so the rule converges
# like h^1.5; 1,001 nodes keep the error below 1e-6 on the paper's cases (tested against
# 20,001 nodes and against Monte Carlo), far inside the 1e-3 asked of it.
NODES = 1001
_SPAN_SIGMAS = 8.0
_BLOCK = 16  # path points per block of the line scan
_SORT_IN_PLACE = 16  # a line's chains sorted by insertion up to this many, else by argsort


@numba.njit(cache=True, error_model="numpy")
def _ndtr(z):
    return 0.5 * math.erfc(-z / math.sqrt(2.0))


@numba.njit(cache=True, error_model="numpy")
def _line_masses(px, py, radius, ys, cx, sx):
    """For each line y = ys[k]: the mass of N(cx[k], sx²) (x given y) over the union of the
    disks' chords on that line. Consecutive path points overlap, so chords are merged as
    the path runs, and the few chains left are sorted and merged."""
    n = px.size
    out = np.zeros(ys.size)
    lo = np.empty(n)
    hi = np.empty(n)
    r2 = radius * radius
    # the path in blocks of BLOCK consecutive points, each with its y-extent: a line that
    # meets no disk of a block skips it whole (no point of it would have met the line, so
    # the chain would have been broken there anyway: the same chords in the same order)
    blocks = (n + _BLOCK - 1) // _BLOCK
    block_low = np.empty(blocks)
    block_high = np.empty(blocks)
    for j in range(blocks):
        segment = py[j * _BLOCK:min(n, (j + 1) * _BLOCK)]
        block_low[j] = segment.min() - radius
        block_high[j] = segment.max() + radius
    for k in range(ys.size):
        y = ys[k]
        m = 0  # chains stored in lo, hi; the open one is (low, high) until it closes
        chain = open_chain = False
        low = high = 0.0
        for j in range(blocks):
            if y < block_low[j] or y > block_high[j]:
                open_chain = False
                continue
            for i in range(j * _BLOCK, min(n, (j + 1) * _BLOCK)):
                dy = y - py[i]
                h2 = r2 - dy * dy
                if h2 < 0.0:
                    open_chain = False
                    continue
                h = math.sqrt(h2)
                a, b = px[i] - h, px[i] + h
                if open_chain and a <= high and b >= low:
                    low = min(low, a)
                    high = max(high, b)
                else:
                    if chain:
                        lo[m], hi[m] = low, high
                        m += 1
                    low, high = a, b
                    chain = open_chain = True
        if not chain:
            continue
        lo[m], hi[m] = low, high
        m += 1
        mean = cx[k]
        if m == 1:  # one chain: nothing to sort or merge
            out[k] = _ndtr((hi[0] - mean) / sx) - _ndtr((lo[0] - mean) / sx)
            continue
        if m <= _SORT_IN_PLACE:  # a few chains: sorted by their low ends where they lie
            for j in range(1, m):
                a, b = lo[j], hi[j]
                i = j - 1
                while i >= 0 and lo[i] > a:
                    lo[i + 1], hi[i + 1] = lo[i], hi[i]
                    i -= 1
                lo[i + 1], hi[i + 1] = a, b
        else:
            order = np.argsort(lo[:m])
            lo[:m], hi[:m] = lo[:m][order], hi[:m][order]
        total = 0.0
        reach = -np.inf
        for j in range(m):
            a = lo[j]
            b = hi[j]
            start = a if a > reach else reach
            if b > start:
                total += _ndtr((b - mean) / sx) - _ndtr((start - mean) / sx)
                reach = b
        out[k] = total
    return out


def obstacle_path_probability(path: np.ndarray, mean, cov, radius: float, nodes: int = NODES) -> float:
    """P(x within ``radius`` of a point of ``path``) for x ~ N(mean, cov); ``path`` (k, 2)."""
    path = np.asarray(path, float)
    mean = np.asarray(mean, float)
    cov = np.asarray(cov, float)
    if path.ndim != 2 or path.shape[1] != 2 or not len(path):
        raise ValueError(f"path must be (k >= 1, 2) points, got shape {path.shape}")
    if not np.all(np.isfinite(path)):
        raise ValueError("path holds NaN or inf")
    if not (np.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a positive number, got {radius!r}")
    syy = cov[1, 1]
    if syy <= 0:
        raise ValueError("cov must be positive definite")
    sigma_y = math.sqrt(syy)
    slope = cov[0, 1] / syy
    sx2 = cov[0, 0] - cov[0, 1] * slope
    if sx2 <= 0:
        raise ValueError("cov must be positive definite")
    low = max(path[:, 1].min() - radius, mean[1] - _SPAN_SIGMAS * sigma_y)
    high = min(path[:, 1].max() + radius, mean[1] + _SPAN_SIGMAS * sigma_y)
    if high <= low:
        return 0.0
    nodes = nodes + (nodes % 2 == 0)  # Simpson needs an odd count
    ys = np.linspace(low, high, nodes)
    cx = mean[0] + slope * (ys - mean[1])
    # only the points whose disk reaches the band of lines (the others meet none of them)
    near = path[(path[:, 1] >= low - radius) & (path[:, 1] <= high + radius)]
    masses = _line_masses(np.ascontiguousarray(near[:, 0]), np.ascontiguousarray(near[:, 1]), float(radius),
                          ys, cx, math.sqrt(sx2))
    density = np.exp(-0.5 * ((ys - mean[1]) / sigma_y) ** 2) / (sigma_y * math.sqrt(2 * math.pi))
    h = (high - low) / (nodes - 1)
    weights = np.ones(nodes)
    weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
    return float(min(1.0, max(0.0, h / 3.0 * np.dot(weights, masses * density))))


def path_probability(path: np.ndarray, obstacles, radius: float) -> float:
    """P(some obstacle within ``radius`` of the path) under the obstacles' priors
    (:class:`papf.pipeline.scenarios.ObstaclePrior`, drawn independently); an obstacle with a
    fixed ``truth`` counts 1 or 0."""
    path = np.asarray(path, float)
    miss = 1.0
    for obstacle in obstacles:
        if obstacle.moving:
            raise ValueError("the prior risk of a path is defined for static obstacles only")
        if obstacle.truth is not None:
            gap = path - np.asarray(obstacle.truth)
            hit = float(np.min(np.hypot(gap[:, 0], gap[:, 1])) <= radius)
        else:
            hit = obstacle_path_probability(path, obstacle.mean, obstacle.cov, radius)
        miss *= 1.0 - hit
    return 1.0 - miss
