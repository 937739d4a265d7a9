"""Track the named objects through a video by colour, with the hand as the occluder.

Every frame is downscaled, the hand-and-arm region is found by skin colour, and each object is
associated with the colour blob that best continues its track.  An object touching the hand
region is marked ``held`` (occluded, not gone).  Appearances are learned from the first frame in
which the hand is out of sight (or smallest), so lighting and camera differences adapt.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from longvil.perception.objects import Appearance, appearances_for, learned
from longvil.perception.segment import (
    Blob,
    Image,
    Mask,
    blobs,
    color_mask,
    downscale,
    hand_region,
    skin_mask,
)

TRACK_MAX_SIDE = 480


@dataclass(frozen=True)
class Observation:
    frame: int
    cx: float
    cy: float
    area: float
    x0: int
    y0: int
    x1: int
    y1: int
    near_hand: bool

    @property
    def xy(self) -> tuple[float, float]:
        return self.cx, self.cy

    @property
    def bottom(self) -> float:
        return float(self.y1)


@dataclass
class Tracks:
    """Per-object observations (``None`` where the object was not seen) and the hand mask area."""

    objects: list[str]
    frames: list[int]
    obs: dict[str, list[Observation | None]]
    hand_area: list[float]
    hand_box: list[tuple[int, int, int, int] | None]
    appearances: dict[str, Appearance]
    scale: float  # image pixels of the downscaled frames per original pixel
    size: tuple[int, int]  # (width, height) of the downscaled frames
    table_val: float
    init_frame: int
    notes: list[str] = field(default_factory=list)

    def at(self, name: str, frame: int) -> Observation | None:
        i = self.index(frame)
        return self.obs[name][i]

    def index(self, frame: int) -> int:
        """Index of the tracked frame nearest to ``frame``."""
        j = int(np.searchsorted(self.frames, frame))
        if j <= 0:
            return 0
        if j >= len(self.frames):
            return len(self.frames) - 1
        return j if self.frames[j] - frame < frame - self.frames[j - 1] else j - 1

    def unit(self) -> float:
        """A length unit: the median learned object width in downscaled pixels."""
        widths = [math.sqrt(a.area) for a in self.appearances.values() if a.area > 0]
        return float(np.median(widths)) if widths else 10.0


def _prepare(rgb: Image, max_side: int) -> tuple[Image, Image]:
    import cv2

    small = downscale(rgb, max_side)
    hsv: Image = cv2.cvtColor(small, cv2.COLOR_RGB2HSV)
    return small, hsv


def _hand(hsv: Image) -> Mask:
    h, w = hsv.shape[:2]
    area = h * w
    return hand_region(skin_mask(hsv), min_area=max(40, area // 400), dilate=max(2, w // 120))


def _table_value(hsv: Image) -> float:
    return float(np.median(hsv[..., 2]))


def _group_by_color(apps: dict[str, Appearance]) -> dict[str, list[str]]:
    groups: dict[str, list[str]] = {}
    for name, a in apps.items():
        key = a.color if a.hue is None else f"h{round(a.hue)}"
        groups.setdefault(key, []).append(name)
    return groups


def _assign_initial(names: list[str], apps: dict[str, Appearance], cands: list[Blob]) -> dict[str, Blob]:
    """Assign same-coloured objects to blobs by shape cues (size rank and elongation)."""
    cands = sorted(cands, key=lambda b: -b.area)[: max(len(names) + 2, len(names))]
    if not cands:
        return {}
    best: tuple[float, dict[str, Blob]] | None = None
    k = min(len(names), len(cands))
    for chosen_names in itertools.combinations(names, k):
        for perm in itertools.permutations(cands, k):
            cost = 0.0
            for n, b in zip(chosen_names, perm, strict=True):
                a = apps[n]
                cost += abs(math.log(max(b.elongation, 1.0) / a.elongation))
            # relative sizes: a bigger prior should get a bigger blob
            for (n1, b1), (n2, b2) in itertools.combinations(zip(chosen_names, perm, strict=True), 2):
                prior = math.log(apps[n1].rel_size / apps[n2].rel_size)
                seen = math.log(b1.area / b2.area)
                cost += 0.7 * abs(prior - seen)
            cost -= 0.001 * sum(b.area for b in perm)  # prefer real objects over specks
            if best is None or cost < best[0]:
                best = (cost, dict(zip(chosen_names, perm, strict=True)))
    return best[1] if best else {}


def _touches(mask: Mask, b: Blob, pad: int) -> bool:
    h, w = mask.shape
    x0, y0 = max(0, b.x0 - pad), max(0, b.y0 - pad)
    x1, y1 = min(w, b.x1 + pad), min(h, b.y1 + pad)
    return bool(mask[y0:y1, x0:x1].any())


def _obs(frame: int, b: Blob, near: bool) -> Observation:
    return Observation(frame, b.cx, b.cy, b.area, b.x0, b.y0, b.x1, b.y1, near)


def track_objects(
    frames: Iterable[tuple[int, Image]],
    object_list: Sequence[str],
    original_size: tuple[int, int],
    max_side: int = TRACK_MAX_SIDE,
) -> Tracks:
    """Track ``object_list`` through ``(index, RGB frame)`` pairs (in order)."""
    apps = appearances_for(object_list)
    prepared: list[tuple[int, Image, Mask]] = []
    hand_area: list[float] = []
    hand_box: list[tuple[int, int, int, int] | None] = []
    for idx, rgb in frames:
        _, hsv = _prepare(rgb, max_side)
        hand = _hand(hsv)
        prepared.append((idx, hsv, hand))
        hand_area.append(float(hand.sum()))
        if hand.any():
            ys, xs = np.nonzero(hand)
            hand_box.append((int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max())))
        else:
            hand_box.append(None)
    if not prepared:
        raise ValueError("no frames to track")
    h, w = prepared[0][1].shape[:2]
    scale = w / original_size[0]
    # Learn appearances where the hand is least visible (ideally absent), early in the video.
    early = max(1, len(prepared) // 4)
    init_i = int(np.argmin(np.asarray(hand_area[:early]) + np.arange(early) * 1e-3))
    init_idx, init_hsv, init_hand = prepared[init_i]
    table_val = _table_value(init_hsv)
    min_area = max(6.0, w * h / 8000)
    groups = _group_by_color(apps)
    start: dict[str, Blob] = {}
    notes: list[str] = []
    for names in groups.values():
        cmask = color_mask(init_hsv, apps[names[0]], table_val) & ~init_hand
        found = _assign_initial(names, apps, blobs(cmask, init_hsv, min_area))
        for n in names:
            if n in found:
                b = found[n]
                apps[n] = learned(apps[n], b.hue if apps[n].hue is not None else None, b.sat, b.val, b.area)
                start[n] = b
            else:
                notes.append(f"{n}: not found in frame {init_idx}")
    regroup = _group_by_color(apps)  # learned hues may have moved
    obs: dict[str, list[Observation | None]] = {n: [] for n in object_list}
    last: dict[str, Blob | None] = {n: start.get(n) for n in object_list}
    unit = float(np.median([math.sqrt(b.area) for b in start.values()])) if start else 10.0
    pad = max(2, round(0.25 * unit))
    for _idx, hsv, hand in prepared:
        for names in regroup.values():
            a0 = apps[names[0]]
            cands = blobs(color_mask(hsv, a0, table_val), hsv, min_area * 0.5)
            assigned = _associate(names, cands, last, apps, unit)
            for n in names:
                b = assigned.get(n)
                if b is None:
                    obs[n].append(None)
                else:
                    obs[n].append(_obs(_idx, b, _touches(hand, b, pad)))
                    last[n] = b
    return Tracks(
        list(object_list),
        [p[0] for p in prepared],
        obs,
        hand_area,
        hand_box,
        apps,
        scale,
        (w, h),
        table_val,
        init_idx,
        notes,
    )


def _associate(
    names: list[str],
    cands: list[Blob],
    last: dict[str, Blob | None],
    apps: dict[str, Appearance],
    unit: float,
) -> dict[str, Blob]:
    """Match blobs to objects: continue each track with the nearest plausible blob."""
    if not cands:
        return {}
    costs: dict[tuple[str, int], float] = {}
    for n in names:
        prev = last[n]
        ref_area = apps[n].area or (prev.area if prev else 0.0)
        for j, b in enumerate(cands):
            if ref_area > 0 and not (0.12 * ref_area <= b.area <= 3.0 * ref_area):
                continue
            dist = 0.0 if prev is None else math.hypot(b.cx - prev.cx, b.cy - prev.cy) / unit
            size = abs(math.log(b.area / ref_area)) if ref_area > 0 else 0.0
            costs[(n, j)] = dist + 0.8 * size
    out: dict[str, Blob] = {}
    used: set[int] = set()
    for (n, j), _c in sorted(costs.items(), key=lambda kv: kv[1]):
        if n in out or j in used:
            continue
        out[n] = cands[j]
        used.add(j)
    return out


def positions(tracks: Tracks, name: str) -> npt.NDArray[np.float64]:
    """(N, 2) positions with NaN where unseen."""
    arr = np.full((len(tracks.frames), 2), np.nan)
    for i, o in enumerate(tracks.obs[name]):
        if o is not None:
            arr[i] = (o.cx, o.cy)
    return arr
