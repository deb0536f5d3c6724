"""The least-cost assignment of a small rectangular cost matrix, compiled, for the
evaluation's loops over an episode's spans (one or two assignments a step).

:func:`least_cost_assignment` is the shortest-augmenting-path algorithm of Crouse,
"On implementing 2D rectangular assignment algorithms" (IEEE TAES 52(4), 2016), the one
``scipy.optimize.linear_sum_assignment`` implements, with the same order of rows, the same
choice among equally short paths (an unassigned column first) and the same output order,
so that ties are broken as SciPy breaks them (tests/test_assignment.py compares the two
on random and on tie-heavy integer matrices). Called from compiled code it costs no
Python call; from Python it is SciPy's equal.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def least_cost_assignment(cost):
    """(rows, cols) of the least total ``cost[rows, cols]`` assigning every row of the
    smaller side of ``cost`` (r, c), rows ascending, as SciPy returns them. The costs must be
    finite."""
    nr0, nc0 = cost.shape
    transpose = nc0 < nr0
    if transpose:
        C = cost.T.copy()
    else:
        C = cost.copy()
    nr, nc = C.shape
    rows = np.empty(nr, np.int64)
    cols = np.empty(nr, np.int64)
    if nr == 0:
        return rows, cols
    u = np.zeros(nr)
    v = np.zeros(nc)
    shortest = np.empty(nc)
    path = np.full(nc, -1, np.int64)
    col4row = np.full(nr, -1, np.int64)
    row4col = np.full(nc, -1, np.int64)
    in_rows = np.zeros(nr, np.bool_)
    in_cols = np.zeros(nc, np.bool_)
    remaining = np.empty(nc, np.int64)
    for current in range(nr):
        # the shortest augmenting path from row ``current`` (Dijkstra on reduced costs)
        min_value = 0.0
        left = nc
        for it in range(nc):
            remaining[it] = nc - it - 1
        in_rows[:] = False
        in_cols[:] = False
        shortest[:] = np.inf
        sink = -1
        i = current
        while sink == -1:
            index = -1
            lowest = np.inf
            in_rows[i] = True
            for it in range(left):
                j = remaining[it]
                r = min_value + C[i, j] - u[i] - v[j]
                if r < shortest[j]:
                    path[j] = i
                    shortest[j] = r
                if shortest[j] < lowest or (shortest[j] == lowest and row4col[j] == -1):
                    lowest = shortest[j]
                    index = it
            min_value = lowest
            j = remaining[index]
            if row4col[j] == -1:
                sink = j
            else:
                i = row4col[j]
            in_cols[j] = True
            left -= 1
            remaining[index] = remaining[left]
        # the dual update, then the augmentation along the path
        u[current] += min_value
        for i in range(nr):
            if in_rows[i] and i != current:
                u[i] += min_value - shortest[col4row[i]]
        for j in range(nc):
            if in_cols[j]:
                v[j] -= min_value - shortest[j]
        j = sink
        while True:
            i = path[j]
            row4col[j] = i
            j, col4row[i] = col4row[i], j
            if i == current:
                break
    if transpose:
        order = np.argsort(col4row)
        for k in range(nr):
            rows[k] = col4row[order[k]]
            cols[k] = order[k]
    else:
        for k in range(nr):
            rows[k] = k
            cols[k] = col4row[k]
    return rows, cols
