"""The linear sum assignment of a small cost matrix, without importing :mod:`scipy.optimize`.

The detector pairs a handful of object names with a handful of candidate blobs per colour.
``scipy.optimize.linear_sum_assignment`` does that, but importing :mod:`scipy.optimize` costs the
command line about a second (it loads most of SciPy) — more than the pairing of a whole video.
:func:`linear_sum_assignment` is the same algorithm as SciPy's (the shortest augmenting path of
Crouse, "On implementing 2D rectangular assignment algorithms", IEEE TAES 2016, as in SciPy's
``rectangular_lsap.cpp``), step for step — the same search order and tie-breaking — so it returns
the same pairs, ties included (the tests compare the two on random and tied matrices).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt


def linear_sum_assignment(
    cost_matrix: npt.ArrayLike,
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """Rows and columns of a minimum-cost assignment (as ``scipy.optimize``'s, minimising).

    Raises :class:`ValueError` for a matrix that is not 2-D, holds NaN or −inf, or has no
    finite assignment."""
    cost = np.asarray(cost_matrix, dtype=np.float64)
    if cost.ndim != 2:
        raise ValueError(f"expected a matrix (2-D array), got a {cost.ndim}-D array")
    nr, nc = cost.shape
    if nr == 0 or nc == 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    transpose = nc < nr
    c = cost.T if transpose else cost
    if np.isnan(c).any() or np.isneginf(c).any():
        raise ValueError("matrix contains invalid numeric entries")
    rows, cols = c.shape
    m = c.tolist()
    u = [0.0] * rows
    v = [0.0] * cols
    col4row = [-1] * rows
    row4col = [-1] * cols
    path = [-1] * cols
    for cur in range(rows):
        found = _augmenting_path(m, u, v, path, row4col, cur)
        if found is None:
            raise ValueError("cost matrix is infeasible")
        sink, min_val, spc, sr, sc = found
        u[cur] += min_val
        for i in range(rows):
            if sr[i] and i != cur:
                u[i] += min_val - spc[col4row[i]]
        for j in range(cols):
            if sc[j]:
                v[j] -= min_val - spc[j]
        j = sink
        while True:
            i = path[j]
            row4col[j] = i
            col4row[i], j = j, col4row[i]
            if i == cur:
                break
    if transpose:
        order = sorted(range(rows), key=lambda r: col4row[r])  # argsort (stable)
        a = [col4row[r] for r in order]
        b = order
        return np.asarray(a, dtype=np.intp), np.asarray(b, dtype=np.intp)
    return np.arange(rows, dtype=np.intp), np.asarray(col4row, dtype=np.intp)


def _augmenting_path(
    m: list[list[float]],
    u: list[float],
    v: list[float],
    path: list[int],
    row4col: list[int],
    i: int,
) -> tuple[int, float, list[float], list[bool], list[bool]] | None:
    """The shortest augmenting path from row ``i``: (sink column, its cost, the shortest path
    costs, rows and columns visited), or None when there is none (infeasible)."""
    cols = len(v)
    min_val = 0.0
    # filled in reverse, so that a constant matrix gives the identity (as SciPy's)
    remaining = [cols - it - 1 for it in range(cols)]
    num_remaining = cols
    sr = [False] * len(u)
    sc = [False] * cols
    spc = [math.inf] * cols
    sink = -1
    while sink == -1:
        index = -1
        lowest = math.inf
        sr[i] = True
        row = m[i]
        for it in range(num_remaining):
            j = remaining[it]
            r = min_val + row[j] - u[i] - v[j]
            if r < spc[j]:
                path[j] = i
                spc[j] = r
            # among equal costs, prefer a column that ends the path
            if spc[j] < lowest or (spc[j] == lowest and row4col[j] == -1):
                lowest = spc[j]
                index = it
        min_val = lowest
        if min_val == math.inf:
            return None
        j = remaining[index]
        if row4col[j] == -1:
            sink = j
        else:
            i = row4col[j]
        sc[j] = True
        num_remaining -= 1
        remaining[index] = remaining[num_remaining]
    return sink, min_val, spc, sr, sc
