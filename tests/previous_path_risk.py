"""The line scan of ``papf.pipeline.path_risk`` before it skipped blocks of the path (every
path point tested on every line), kept as the benchmark's peer for the prior path risk
(``benchmarks/collision_probability.py``); the same chords in the same order, so the
same values."""

from __future__ import annotations

import math

import numba
import numpy as np

from papf.pipeline.path_risk import _ndtr


@numba.njit(cache=True, error_model="numpy")
def line_masses_every_point(px, py, radius, ys, cx, sx):
    n = px.size
    out = np.zeros(ys.size)
    lo = np.empty(n)
    hi = np.empty(n)
    r2 = radius * radius
    for k in range(ys.size):
        y = ys[k]
        m = 0
        open_chain = False
        for i in range(n):
            dy = y - py[i]
            h2 = r2 - dy * dy
            if h2 < 0.0:
                open_chain = False
                continue
            h = math.sqrt(h2)
            a, b = px[i] - h, px[i] + h
            if open_chain and a <= hi[m - 1] and b >= lo[m - 1]:
                lo[m - 1] = min(lo[m - 1], a)
                hi[m - 1] = max(hi[m - 1], b)
            else:
                lo[m] = a
                hi[m] = b
                m += 1
                open_chain = True
        if m == 0:
            continue
        order = np.argsort(lo[:m])
        mean = cx[k]
        total = 0.0
        reach = -np.inf
        for j in range(m):
            a = lo[order[j]]
            b = hi[order[j]]
            start = a if a > reach else reach
            if b > start:
                total += _ndtr((b - mean) / sx) - _ndtr((start - mean) / sx)
                reach = b
        out[k] = total
    return out
