"""Per-frame segmentation: the occluder (hand, forearm, sleeve), colour masks of the named
objects, white objects against the table, and connected blobs with their shape measurements."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
import numpy.typing as npt

from longvil.perception.config.hand import HandConfig
from longvil.perception.objects import Appearance, hue_distance

Mask = npt.NDArray[np.bool_]
Image = npt.NDArray[np.uint8]

#: components are 8-connected (diagonal neighbours join)
CONNECTIVITY = 8
#: fewest pixels whose covariance (elongation, angle) and convex hull (solidity) are measured,
#: and the floors of the axes' variances (px²): numerical guards of a measurement, no tuning
MIN_COV_POINTS = 5
MIN_HULL_POINTS = 8
_VAR_MIN = 1e-6
_VAR_FLOOR = 0.25


def downscale(rgb: Image, max_side: int) -> Image:
    h, w = rgb.shape[:2]
    s = max_side / max(h, w)
    if s >= 1.0:
        return rgb
    out = cv2.resize(rgb, (round(w * s), round(h * s)), interpolation=cv2.INTER_AREA)
    return np.asarray(out, dtype=np.uint8)


def to_hsv(rgb: Image) -> Image:
    out = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    return np.asarray(out, dtype=np.uint8)


def skin_mask(hsv: Image, config: HandConfig | None = None) -> Mask:
    """The skin prior: an orange hue of moderate saturation (saturated oranges — a carrot, an
    orange cube, a walnut-stained drawer — lie above its saturation ceiling).  The adaptive
    hand model (:mod:`longvil.perception.hand_model`) starts from it."""
    c = config or HandConfig()
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    m: Mask = (
        (h >= c.skin_hue_min)
        & (h <= c.skin_hue_max)
        & (s >= c.skin_sat_min)
        & (s <= c.skin_sat_max)
        & (v >= c.skin_val_min)
    )
    return m


def sleeve_mask(hsv: Image, config: HandConfig | None = None) -> Mask:
    """A sleeve: dark and unsaturated."""
    c = config or HandConfig()
    m: Mask = (hsv[..., 2] <= c.sleeve_val_max) & (hsv[..., 1] <= c.sleeve_sat_max)
    return m


def _disk(radius: int) -> npt.NDArray[np.uint8]:
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    return np.asarray(k, dtype=np.uint8)


def dilate(mask: Mask, radius: int) -> Mask:
    if radius <= 0 or not mask.any():
        return mask
    out: Mask = cv2.dilate(mask.astype(np.uint8), _disk(radius)).astype(bool)
    return out


def erode(mask: Mask, radius: int) -> Mask:
    if radius <= 0 or not mask.any():
        return mask
    out: Mask = cv2.erode(mask.astype(np.uint8), _disk(radius)).astype(bool)
    return out


def open_mask(mask: Mask, radius: int = 1) -> Mask:
    out: Mask = cv2.morphologyEx(
        mask.astype(np.uint8), cv2.MORPH_OPEN, np.ones((2 * radius + 1,) * 2, np.uint8)
    ).astype(bool)
    return out


def large_components(mask: Mask, min_area: int) -> Mask:
    """Components of ``mask`` with at least ``min_area`` pixels."""
    if not mask.any():
        return mask
    n, lab, stats, _ = cv2.connectedComponentsWithStats(
        mask.astype(np.uint8),
        connectivity=CONNECTIVITY,
    )
    keep = np.zeros(n, dtype=bool)
    keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= min_area
    out: Mask = keep[lab]
    return out


def components_touching(mask: Mask, seed: Mask) -> Mask:
    """Components of ``mask`` that overlap ``seed``."""
    if not mask.any() or not seed.any():
        return np.zeros_like(mask)
    n, lab = cv2.connectedComponents(mask.astype(np.uint8), connectivity=CONNECTIVITY)
    hit = np.unique(lab[seed & mask])
    keep = np.zeros(n, dtype=bool)
    keep[hit[hit > 0]] = True
    out: Mask = keep[lab]
    return out


@dataclass(frozen=True)
class OccluderParams:
    """The occluder's sizes for one analysed frame size (pixels; the tracker's
    ``TrackingConfig.min_hand_area_*`` / ``occluder_dilate_*``) and the hand thresholds."""

    min_skin_area: int
    dilate_px: int
    config: HandConfig = field(default_factory=HandConfig)


@dataclass(frozen=True)
class OccluderParts:
    """The occluder of one frame: its skin part (large components), the skin with the sleeve
    connected to it (``core``), and the core dilated (``region``)."""

    skin: Mask
    core: Mask
    region: Mask


def hand_components(skin: Mask, hand: Mask, min_area: int, min_share: float) -> Mask:
    """Components of ``skin`` with at least ``min_area`` pixels, at least ``min_share`` of them
    in ``hand`` (the learned hand colour)."""
    if not skin.any():
        return skin
    n, lab, stats, _ = cv2.connectedComponentsWithStats(
        skin.astype(np.uint8),
        connectivity=CONNECTIVITY,
    )
    area = stats[:, cv2.CC_STAT_AREA].astype(np.float64)
    in_hand = np.bincount(lab[hand & skin], minlength=n).astype(np.float64)
    keep = (area >= min_area) & (in_hand >= min_share * area)
    keep[0] = False
    out: Mask = keep[lab]
    return out


def occluder_parts(
    hsv: Image,
    skin: Mask,
    background_skin: Mask,
    background_dark: Mask,
    params: OccluderParams,
    hand: Mask | None = None,
) -> OccluderParts:
    """The hand-and-arm region from a frame's ``skin`` mask (the skin prior's verdict) and,
    where the hand model is learned, ``hand`` (its verdict).

    Skin pixels that were not skin-coloured in the hand-free background form the hand and
    forearm (large components only — and with ``hand``, only components mostly of the learned
    hand colour: an orange object apart from the hand is no hand); dark unsaturated pixels
    connected to them (a sleeve) join them.  The region is dilated by ``dilate_px`` so that what
    touches it counts as touched."""
    c = params.config
    skin = open_mask(skin & ~background_skin, c.skin_open_px)
    if hand is None:
        skin = large_components(skin, params.min_skin_area)
    else:
        skin = hand_components(skin, hand, params.min_skin_area, c.min_hand_colour_share)
    if not skin.any():
        return OccluderParts(skin, skin, skin)
    dark = sleeve_mask(hsv, c) & ~background_dark
    near = dilate(skin, c.sleeve_reach_px)
    sleeve = components_touching(open_mask(dark, c.skin_open_px), near)
    core = skin | sleeve
    return OccluderParts(skin, core, dilate(core, params.dilate_px))


def occluder_mask(
    hsv: Image, background_skin: Mask, background_dark: Mask, params: OccluderParams
) -> tuple[Mask, Mask]:
    """The hand-and-arm region and its undilated core, judged by the skin prior alone (see
    :func:`occluder_parts`; the tracker uses the adaptive
    :class:`~longvil.perception.hand_model.Occluder`)."""
    p = occluder_parts(hsv, skin_mask(hsv, params.config), background_skin, background_dark, params)
    return p.region, p.core


def color_mask(hsv: Image, app: Appearance) -> Mask:
    """Pixels that can belong to a chromatic object of this appearance."""
    assert app.hue is not None
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    m: Mask = (
        (hue_distance(h, app.hue) <= app.hue_tol)
        & (s >= app.sat_min)
        & (v >= app.val_min)
        & (v <= app.val_max)
    )
    return m


def whiteness(hsv: Image, sat_weight: float) -> npt.NDArray[np.float32]:
    """High for bright, unsaturated pixels: value − ``sat_weight`` × saturation
    (``DetectConfig.whiteness_sat_weight``)."""
    v = hsv[..., 2].astype(np.float32)
    out: npt.NDArray[np.float32] = v - np.float32(sat_weight) * hsv[..., 1].astype(np.float32)
    return out


@dataclass(frozen=True)
class Blob:
    """A connected region: its mask (within its bounding box) and shape measurements."""

    x0: int
    y0: int
    mask: Mask  # (y1 - y0, x1 - x0)
    area: int
    cx: float
    cy: float
    elongation: float  # major / minor axis
    angle: float  # major axis angle from the image x axis, degrees in [0, 180)
    fill: float  # area / bounding-box area
    solidity: float  # area / convex-hull area

    @property
    def x1(self) -> int:
        return self.x0 + self.mask.shape[1]

    @property
    def y1(self) -> int:
        return self.y0 + self.mask.shape[0]

    @property
    def width(self) -> int:
        return self.mask.shape[1]

    @property
    def height(self) -> int:
        return self.mask.shape[0]

    @property
    def aspect(self) -> float:
        return self.width / max(1, self.height)

    def full_mask(self, shape: tuple[int, int]) -> Mask:
        out = np.zeros(shape, dtype=bool)
        out[self.y0 : self.y1, self.x0 : self.x1] = self.mask
        return out


def blob_of(mask: Mask, x0: int = 0, y0: int = 0) -> Blob | None:
    """Measure one region given as a full or cropped mask (offset ``x0, y0``)."""
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return None
    bx0, bx1, by0, by1 = int(xs.min()), int(xs.max()) + 1, int(ys.min()), int(ys.max()) + 1
    sub = mask[by0:by1, bx0:bx1]
    area = len(xs)
    cx, cy = float(xs.mean()), float(ys.mean())
    elong, angle = 1.0, 0.0
    if area >= MIN_COV_POINTS:
        cov = np.cov(np.stack([xs, ys]).astype(np.float64))
        ev, evec = np.linalg.eigh(cov)
        elong = float(np.sqrt(max(ev[1], _VAR_MIN) / max(ev[0], _VAR_FLOOR)))
        angle = float(np.degrees(np.arctan2(evec[1, 1], evec[0, 1])) % 180.0)
    solidity = 1.0
    if area >= MIN_HULL_POINTS:
        pts = np.stack([xs, ys], axis=1).astype(np.int32)
        hull = cv2.convexHull(pts)
        ha = float(cv2.contourArea(hull)) + 0.5 * float(cv2.arcLength(hull, True)) + 1.0
        solidity = float(min(1.0, area / ha))
    return Blob(
        x0 + bx0,
        y0 + by0,
        sub.copy(),
        area,
        x0 + cx,
        y0 + cy,
        elong,
        angle,
        area / float(sub.size),
        solidity,
    )


def blobs(mask: Mask, min_area: int) -> list[Blob]:
    """Connected components of ``mask`` of at least ``min_area`` pixels, measured."""
    if not mask.any():
        return []
    n, lab, stats, _ = cv2.connectedComponentsWithStats(
        mask.astype(np.uint8),
        connectivity=CONNECTIVITY,
    )
    out: list[Blob] = []
    for i in range(1, n):
        area = int(stats[i, cv2.CC_STAT_AREA])
        if area < min_area:
            continue
        x, y, w, h = (int(t) for t in stats[i, :4])
        b = blob_of(lab[y : y + h, x : x + w] == i, x, y)
        if b is not None:
            out.append(b)
    return out
