"""The detector's assignment gives SciPy's pairs exactly: random, tied, rectangular, infinite."""

from __future__ import annotations

import numpy as np
import pytest

from longvil.perception.assignment import linear_sum_assignment

scipy_optimize = pytest.importorskip("scipy.optimize")


def _matrices() -> list[np.ndarray]:
    rng = np.random.default_rng(16)
    out: list[np.ndarray] = []
    for _ in range(300):
        r, c = int(rng.integers(1, 7)), int(rng.integers(1, 9))
        kind = int(rng.integers(0, 4))
        if kind == 0:
            m = rng.random((r, c))
        elif kind == 1:  # small integers: many ties
            m = rng.integers(0, 3, (r, c)).astype(float)
        elif kind == 2:  # constant
            m = np.full((r, c), float(rng.integers(0, 5)))
        else:  # some impossible pairs, the rest feasible
            m = rng.random((r, c)) * 10
            mask = rng.random((r, c)) < 0.3
            m[mask] = np.inf
        out.append(m)
    return out


def test_same_pairs_as_scipy() -> None:
    checked = 0
    for m in _matrices():
        try:
            want = scipy_optimize.linear_sum_assignment(m)
        except ValueError:
            with pytest.raises(ValueError):
                linear_sum_assignment(m)
            continue
        got = linear_sum_assignment(m)
        assert got[0].tolist() == want[0].tolist(), m
        assert got[1].tolist() == want[1].tolist(), m
        checked += 1
    assert checked > 250


def test_bad_matrices() -> None:
    assert [a.tolist() for a in linear_sum_assignment(np.zeros((0, 3)))] == [[], []]
    with pytest.raises(ValueError, match="invalid"):
        linear_sum_assignment([[np.nan, 1.0]])
    with pytest.raises(ValueError, match="infeasible"):
        linear_sum_assignment([[np.inf, np.inf], [1.0, 2.0]])
    with pytest.raises(ValueError, match="2-D"):
        linear_sum_assignment([1.0, 2.0])
