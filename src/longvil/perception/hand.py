"""The hand's motion over the analysed frames: where it dwelt, where it stood still, and when it
pulled or pushed the drawer's tray.

Everything here reads the hand's lowest point per analysed frame (``tips``, (N, 2) analysed
pixels, NaN where no hand was seen) and the video frame numbers of those analysed frames; it
knows nothing of objects, so the tracker and the event rules can both use it.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
import numpy.typing as npt

from longvil.perception.config.hand import HandConfig

Tips = npt.NDArray[np.float64]
#: a speed minimum needs a neighbour on each side
_MIN_POINTS = 3

#: the default stop radius (:attr:`HandConfig.stop_radius_share`), for callers that are not
#: given the configuration yet
STOP_RADIUS = HandConfig().stop_radius_share


def _step(frames: Sequence[int]) -> int:
    return max(1, frames[1] - frames[0]) if len(frames) > 1 else 1


def dwells(
    tips: Tips,
    frames: Sequence[int],
    fps: float,
    min_gap_s: float | None = None,
    config: HandConfig | None = None,
) -> list[int]:
    """Analysed-frame indices where the hand stood still: minima of its speed smoothed over
    :attr:`~HandConfig.dwell_sigma_s`, below the speed's
    :attr:`~HandConfig.dwell_speed_percentile`, while it is in view, at least ``min_gap_s``
    apart (:attr:`~HandConfig.dwell_min_gap_s` where ``None``)."""
    cfg = config or HandConfig()
    gap_s = cfg.dwell_min_gap_s if min_gap_s is None else min_gap_s
    n = len(tips)
    if n < _MIN_POINTS:
        return []
    from longvil.video.keyframes import fill_gaps, smooth

    fx, fy = fill_gaps(tips[:, 0]), fill_gaps(tips[:, 1])
    if fx is None or fy is None:
        return []
    step = _step(frames)
    speed = np.r_[0.0, np.hypot(np.diff(fx), np.diff(fy))]
    sm = smooth(speed, max(1.0, cfg.dwell_sigma_s * fps / step))
    seen = ~np.isnan(tips[:, 0])
    out: list[int] = []
    gap = max(1, round(gap_s * fps / step))
    low = np.percentile(sm[seen], cfg.dwell_speed_percentile)
    for i in range(1, n - 1):
        if not seen[i]:
            continue
        if sm[i] <= sm[i - 1] and sm[i] <= sm[i + 1] and sm[i] < low:
            if out and i - out[-1] < gap:
                if sm[i] < sm[out[-1]]:
                    out[-1] = i
                continue
            out.append(i)
    return out


def stops(
    tips: Tips,
    frames: Sequence[int],
    fps: float,
    long_side: int,
    min_s: float,
    config: HandConfig | None = None,
) -> list[tuple[int, int]]:
    """Runs of analysed frames (first, last index), at least ``min_s`` seconds long, where the
    hand was in view and its lowest point stayed within
    :attr:`~HandConfig.stop_radius_share` of the long side of their mean."""
    radius = (config or HandConfig()).stop_radius_share * long_side
    out: list[tuple[int, int]] = []
    i, n = 0, len(tips)
    while i < n:
        if math.isnan(tips[i, 0]):
            i += 1
            continue
        j = i
        while j + 1 < n and not math.isnan(tips[j + 1, 0]):
            w = tips[i : j + 2]
            if np.max(np.hypot(*(w - w.mean(axis=0)).T)) > radius:
                break
            j += 1
        if (frames[j] - frames[i]) / fps >= min_s:
            out.append((i, j))
        i = j + 1
    return out


def tray_pull(
    tips: Tips,
    frames: Sequence[int],
    dwell_idx: Sequence[int],
    columns: tuple[float, float],
    op: Literal["open", "close"],
    travel_px: float,
    start: int,
    end: int,
    config: HandConfig | None = None,
) -> tuple[int, int] | None:
    """When the hand opened (closed) the drawer between video frames ``start`` and ``end``: the
    first two consecutive dwells over the drawer's ``columns`` (x range), the second nearer the
    camera (further from it) by the tray's travel, within :attr:`~HandConfig.pull_tolerance`.
    Returns their video frames, or None when the hand shows no such pull."""
    tolerance = (config or HandConfig()).pull_tolerance
    if travel_px <= 0:
        return None
    x0, x1 = columns
    inside = [i for i in dwell_idx if start <= frames[i] <= end]
    sign = 1.0 if op == "open" else -1.0
    for a, b in itertools.pairwise(inside):
        (xa, ya), (xb, yb) = tips[a], tips[b]
        if not (x0 <= xa <= x1 and x0 <= xb <= x1):
            continue
        if abs(sign * (yb - ya) - travel_px) <= tolerance * travel_px:
            return frames[a], frames[b]
    return None
