"""The colour-group label map by 256-entry tables gives, pixel for pixel, the map the direct
per-pixel arithmetic gives (the formula it replaced, kept here as the reference)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from longvil.perception.objects import hue_distance
from longvil.perception.tracking import Group, label_map


def _reference(hsv: npt.NDArray[np.uint8], groups: list[Group]) -> npt.NDArray[np.int8]:
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2].astype(np.float32)
    best = np.full(h.shape, np.inf, dtype=np.float32)
    lab = np.full(h.shape, -1, dtype=np.int8)
    for gi, g in enumerate(groups):
        d = hue_distance(h, g.hue) / np.float32(g.tol)
        ok = (d <= 1.0) & (s >= g.sat_min) & (v >= g.val_min) & (v <= g.val_max)
        if not ok.any():
            continue
        spread = np.float32(max(30.0, 0.35 * g.val))
        d = d + np.float32(0.6) * np.abs(v - np.float32(g.val)) / spread
        better = ok & (d < best)
        best[better] = d[better]
        lab[better] = gi
    return lab


def test_label_map_equals_the_per_pixel_formula() -> None:
    rng = np.random.default_rng(16)
    for _ in range(150):
        hsv = rng.integers(0, 256, (40, 56, 3), dtype=np.uint8)
        hsv[..., 0] %= 180
        groups = [
            Group(f"g{k}", [], float(rng.uniform(0, 180)), float(rng.uniform(3, 25)),
                  float(rng.uniform(20, 120)), float(rng.uniform(5, 80)),
                  float(rng.uniform(140, 255)), float(rng.uniform(0, 255)))
            for k in range(int(rng.integers(0, 6)))
        ]  # fmt: skip
        want = _reference(hsv, groups)
        got = label_map(hsv, groups)
        assert got.dtype == np.int8 and np.array_equal(got, want)
    # a strided view (a channel slice of a bigger array) is labelled the same
    big = rng.integers(0, 180, (30, 40, 4), dtype=np.uint8)
    view = big[..., :3]
    g = [Group("g", [], 90.0, 30.0, 10.0, 10.0, 250.0, 128.0)]
    assert np.array_equal(label_map(view, g), _reference(np.ascontiguousarray(view), g))
