"""Per-frame segmentation: the hand (skin), the table, and colour masks of the named objects."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from longvil.perception.objects import Appearance, hue_distance

Mask = npt.NDArray[np.bool_]
Image = npt.NDArray[np.uint8]

#: Skin in OpenCV HSV: orange-ish hue, moderate saturation (saturated orange objects excluded).
SKIN_HUE = (1.0, 25.0)
SKIN_SAT = (28.0, 165.0)
SKIN_VAL_MIN = 45.0


@dataclass
class Frame:
    """One downscaled frame and its derived channels."""

    index: int
    rgb: Image
    hsv: Image
    skin: Mask
    hand: Mask  # the hand-and-arm region (largest skin blobs, dilated)


def downscale(rgb: Image, max_side: int) -> Image:
    h, w = rgb.shape[:2]
    s = max_side / max(h, w)
    if s >= 1.0:
        return rgb
    out: Image = cv2.resize(rgb, (round(w * s), round(h * s)), interpolation=cv2.INTER_AREA)
    return out


def skin_mask(hsv: Image) -> Mask:
    h = hsv[..., 0].astype(np.float32)
    s = hsv[..., 1].astype(np.float32)
    v = hsv[..., 2].astype(np.float32)
    m: Mask = (
        (h >= SKIN_HUE[0]) & (h <= SKIN_HUE[1]) & (s >= SKIN_SAT[0]) & (s <= SKIN_SAT[1]) & (v >= SKIN_VAL_MIN)
    )
    return m


def hand_region(skin: Mask, min_area: int, dilate: int) -> Mask:
    """The arm: skin components of at least ``min_area`` pixels, dilated by ``dilate`` pixels."""
    u8 = skin.astype(np.uint8)
    u8 = cv2.morphologyEx(u8, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(u8)
    keep = np.zeros(n, dtype=bool)
    keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= min_area
    region = keep[lab].astype(np.uint8)
    if dilate > 0 and region.any():
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * dilate + 1, 2 * dilate + 1))
        region = cv2.dilate(region, k)
    out: Mask = region.astype(bool)
    return out


def color_mask(hsv: Image, app: Appearance, table_val: float) -> Mask:
    """Pixels that can belong to an object of this appearance."""
    h = hsv[..., 0]
    s = hsv[..., 1].astype(np.float32)
    v = hsv[..., 2].astype(np.float32)
    if app.hue is not None:
        m: Mask = (hue_distance(h, app.hue) <= app.hue_tol) & (s >= app.sat_min) & (v >= app.val_min)
        return m
    if app.color == "black":
        return (v < 0.45 * table_val) & (s < 90)  # type: ignore[no-any-return]
    # white / grey / unknown: brighter than the table and unsaturated
    return (v > min(250.0, table_val + 18.0)) & (s < 45)  # type: ignore[no-any-return]


@dataclass(frozen=True)
class Blob:
    cx: float
    cy: float
    area: float
    x0: int
    y0: int
    x1: int
    y1: int
    elongation: float
    hue: float
    sat: float
    val: float

    @property
    def width(self) -> float:
        return float(self.x1 - self.x0)

    @property
    def height(self) -> float:
        return float(self.y1 - self.y0)


def blobs(mask: Mask, hsv: Image, min_area: float) -> list[Blob]:
    u8 = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, np.ones((2, 2), np.uint8))
    n, lab, stats, cents = cv2.connectedComponentsWithStats(u8)
    out: list[Blob] = []
    for i in range(1, n):
        area = float(stats[i, cv2.CC_STAT_AREA])
        if area < min_area:
            continue
        x, y, w, h = (int(t) for t in stats[i, :4])
        sel = lab[y : y + h, x : x + w] == i
        ys, xs = np.nonzero(sel)
        pts = np.stack([xs, ys], axis=1).astype(np.float32)
        elong = 1.0
        if len(pts) >= 5:
            cov = np.cov(pts.T)
            ev = np.linalg.eigvalsh(cov)
            elong = float(np.sqrt(max(ev[1], 1e-6) / max(ev[0], 1e-6)))
        patch = hsv[y : y + h, x : x + w][sel]
        hue = float(np.median(patch[:, 0]))
        if np.mean(np.abs(patch[:, 0].astype(np.float32) - 90)) > 60:  # hue wraps around red
            hue = float(np.median((patch[:, 0].astype(np.float32) + 90) % 180) - 90) % 180
        out.append(
            Blob(
                float(cents[i][0]),
                float(cents[i][1]),
                area,
                x,
                y,
                x + w,
                y + h,
                elong,
                hue,
                float(np.median(patch[:, 1])),
                float(np.median(patch[:, 2])),
            )
        )
    return out
