"""Small geometry of silhouettes (footprints, candidates, the hand's tip) the tracker's rules
share: overlaps, growth into a colour, adjacency and matching from frame to frame."""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from longvil.perception.config.tracking import TrackingConfig
from longvil.perception.segment import Blob, Mask, blob_of
from longvil.perception.tracking.records import Candidate

#: pixel neighbourhood of a connected component (OpenCV's 8-connectivity)
CONNECTIVITY = 8
#: guard against division by zero (a scale or an aspect)
EPS = 1e-6


def overlap_fraction(b: Blob, mask: Mask) -> float:
    """The fraction of ``b``'s silhouette that ``mask`` covers."""
    sub = mask[b.y0 : b.y1, b.x0 : b.x1]
    return float((sub & b.mask).sum()) / max(1, b.area)


def grow(b: Blob, gmask: Mask, taken: Mask, cfg: TrackingConfig) -> Blob | None:
    """``b`` with the pixels of its colour connected to it that no other footprint holds (the
    learned colours see more of an object than its detection did: its shaded side) — none where
    that would more than ``grow_max_area_ratio`` its area.  Origin not recorded."""
    h, w = gmask.shape
    pad = max(cfg.grow_pad_min_px, b.width // cfg.grow_pad_share, b.height // cfg.grow_pad_share)
    x0, y0 = max(0, b.x0 - pad), max(0, b.y0 - pad)
    x1, y1 = min(w, b.x1 + pad), min(h, b.y1 + pad)
    own = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    own[b.y0 - y0 : b.y1 - y0, b.x0 - x0 : b.x1 - x0] = b.mask
    sub = (gmask[y0:y1, x0:x1] & ~(taken[y0:y1, x0:x1] & ~own)) | own
    _n, lab = cv2.connectedComponents(sub.astype(np.uint8), connectivity=CONNECTIVITY)
    hit = np.unique(lab[own])
    union = np.isin(lab, hit[hit > 0])
    out = blob_of(union, x0, y0)
    if out is None or out.area > cfg.grow_max_area_ratio * b.area:
        return None
    return out


def adjoins(c: Blob, b: Blob, pad_ratio: float) -> bool:
    """Does ``c``'s box reach within ``pad_ratio`` √area (of ``b``) of ``b``'s box?"""
    pad = pad_ratio * math.sqrt(max(1, b.area))
    return c.x0 <= b.x1 + pad and b.x0 - pad <= c.x1 and c.y0 <= b.y1 + pad and b.y0 - pad <= c.y1


def box_iou(a: Blob, b: Blob) -> float:
    """Intersection over union of two silhouettes' boxes."""
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    if w <= 0 or h <= 0:
        return 0.0
    inter = float(w * h)
    return inter / (a.width * a.height + b.width * b.height - inter)


def match_candidate(c: Blob, cands: Sequence[Candidate], cfg: TrackingConfig) -> Candidate | None:
    """The candidate of the last frame ``c`` is: the nearest whose centre lies within
    max(``match_min_px``, ``match_ratio`` √area) of ``c``'s.  Origin not recorded."""
    best, best_d = None, math.inf
    for k in cands:
        d = math.hypot(c.cx - k.blob.cx, c.cy - k.blob.cy)
        reach = max(cfg.match_min_px, cfg.match_ratio * math.sqrt(max(c.area, k.blob.area)))
        if d < best_d and d <= reach:
            best, best_d = k, d
    return best


def hand_tip(core: Mask, band_px: int) -> tuple[float, float]:
    """The hand's lowest point (the arm enters from the top of the picture): the mean of its
    lowest ``band_px`` rows; NaN where there is no hand."""
    if not core.any():
        return (math.nan, math.nan)
    rows = np.nonzero(core.any(axis=1))[0]
    y1 = int(rows.max())
    band = core[max(0, y1 - band_px) : y1 + 1]
    ys, xs = np.nonzero(band)
    return float(xs.mean()), float(ys.mean() + max(0, y1 - band_px))
