"""Colour groups: the named objects of one colour share one group, and every pixel of a frame
is labelled with the group whose learned hue and brightness ranges admit it and lie nearest."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from longvil.perception.config.tracking import TrackingConfig
from longvil.perception.objects import Appearance, hue_distance
from longvil.perception.segment import Image
from longvil.perception.tracking.records import Group

#: OpenCV's 8-bit hue runs over half-degrees, 0-179
HUE_RANGE = 180
#: the values of an 8-bit channel (the label map's lookup tables have one entry each)
LEVELS = 256


def colour_groups(apps: dict[str, Appearance]) -> dict[str, Group]:
    """One :class:`Group` per colour of the chromatic objects: the members' mean hue, a
    tolerance wide enough for every member, and the union of their saturation and brightness
    ranges."""
    out: dict[str, Group] = {}
    for name, a in apps.items():
        if a.hue is None:
            continue
        out.setdefault(
            a.color, Group(a.color, [], a.hue, a.hue_tol, 255, 255, 0, 0)
        ).members.append(name)
    for g in out.values():
        ms = [apps[n] for n in g.members]
        hs = np.array([m.hue for m in ms if m.hue is not None], dtype=np.float64)
        ang = np.radians(hs * 2.0)
        g.hue = float(
            (np.degrees(np.arctan2(np.sin(ang).mean(), np.cos(ang).mean())) / 2.0) % HUE_RANGE
        )
        g.tol = max(m.hue_tol for m in ms) + float(
            max((hue_distance(h, g.hue) for h in hs), default=0.0)
        )
        g.sat_min = min(m.sat_min for m in ms)
        g.val_min = min(m.val_min for m in ms)
        g.val_max = max(m.val_max for m in ms)
        vals = [m.val for m in ms if m.val > 0]
        g.val = float(np.median(vals)) if vals else 0.5 * (g.val_min + g.val_max)
    return out


def label_map(
    hsv: Image, groups: Sequence[Group], config: TrackingConfig | None = None
) -> npt.NDArray[np.int8]:
    """Each pixel's colour group (index into ``groups``) or −1: the nearest group in hue and
    brightness among those whose ranges admit it (``config``: the weights; the defaults where
    ``None``)."""
    cfg = config if config is not None else TrackingConfig()
    lab = np.full(hsv.shape[:2], -1, dtype=np.int8)
    if not groups:
        return lab
    h, s, v = (np.asarray(c, dtype=np.uint8) for c in cv2.split(np.ascontiguousarray(hsv)))
    # Every term depends on one 8-bit channel: it is worked out once per channel value (a
    # 256-entry table, with exactly the per-pixel arithmetic) and looked up per pixel — and
    # only for the pixels saturated enough for some group (the table and the hand are not).
    levels = np.arange(LEVELS, dtype=np.uint8)
    vf = levels.astype(np.float32)
    sat_ok = np.zeros(LEVELS, dtype=bool)
    for g in groups:
        sat_ok |= levels >= g.sat_min
    idx = np.flatnonzero(_lookup(s, sat_ok))
    if not idx.size:
        return lab
    hc, sc, vc = h.ravel()[idx], s.ravel()[idx], v.ravel()[idx]
    best = np.full(idx.size, np.inf, dtype=np.float32)
    out = np.full(idx.size, -1, dtype=np.int8)
    for gi, g in enumerate(groups):
        hue_d = hue_distance(levels, g.hue) / np.float32(g.tol)
        admit = (hue_d <= 1.0)[hc] & (levels >= g.sat_min)[sc]
        admit &= ((vf >= g.val_min) & (vf <= g.val_max))[vc]
        if not admit.any():
            continue
        spread = np.float32(
            max(cfg.label_value_spread_min, cfg.label_value_spread_fraction * g.val)
        )
        d = (
            hue_d[hc]
            + (np.float32(cfg.label_value_weight) * np.abs(vf - np.float32(g.val)) / spread)[vc]
        )
        better = admit & (d < best)
        best[better] = d[better]
        out[better] = gi
    lab.ravel()[idx] = out
    return lab


def _lookup(channel: Image, table: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """``table[channel]`` for an 8-bit channel and a 256-entry table (bool or float32), by
    OpenCV's table lookup (several times faster than NumPy's indexing)."""
    if table.dtype == np.bool_:
        return np.asarray(cv2.LUT(channel, table.astype(np.uint8)), dtype=np.uint8).view(np.bool_)
    return np.asarray(cv2.LUT(channel, table), dtype=table.dtype)
