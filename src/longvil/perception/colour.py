"""Colour constancy: the video's colour cast and exposure, estimated from the scene itself.

A camera's white balance, the colour temperature of the room's lights and its exposure multiply
each colour channel by a gain (exactly so in the encoded values too, for a power-law camera
gamma: ``(g·x)^(1/γ) = g^(1/γ)·x^(1/γ)``).  The offline backend judges colours by hue ranges and
a skin colour, which such a gain moves: red ×1.2 / blue ×0.8 turns the sample's purple prism
blue-ish and its red cylinder skin-coloured.  So every analysed frame is first divided by the
cast estimated here (von Kries), and every colour is judged in that corrected space.

**What is estimated, from which pixels.**  The reference is the table: in the first analysed
frame (hand-free in LongVILBench, as the tracker assumes anyway) the table region's unclipped
pixels, of the brighter half (its lit top, not the shadows), without the chromatic outliers (the
objects standing on it: pixels whose chromaticity lies far from the table's median).  Their
per-channel median is the table's colour under this video's light; the correction makes it
neutral (the gains that equalise its channels, their mean kept, so brightness is untouched).
Tables and cloths are near-neutral (a white lab table, a pale grey or blue cloth), so what is
left of their own tint after the correction is small against the casts it removes.

**Fallback.**  Where the table gives too few pixels (it is hidden, or not found), grey-world
over the whole frame's unclipped pixels.  Either way a gain is limited to
:attr:`~longvil.perception.config.HandConfig.max_gain` (a stronger "cast" is a coloured table, not light), and a correction below
:attr:`~longvil.perception.config.HandConfig.min_correction` is not applied at all.

**Exposure** is reported as the reference's mean level (0–1); it is not corrected (the
thresholds that depend on brightness are relative to the table's level already).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from longvil.perception.config.hand import HandConfig

Image = npt.NDArray[np.uint8]
Mask = npt.NDArray[np.bool_]
#: 8-bit levels
LEVELS = 256


@dataclass(frozen=True)
class ColourCast:
    """A video's colour cast: per-channel gains that make the reference neutral."""

    gains: tuple[float, float, float]
    source: str
    reference_rgb: tuple[float, float, float]
    exposure: float
    pixels: int
    #: corrections whose largest gain departs from 1 by less are not applied
    min_correction: float = 0.0

    @staticmethod
    def none(source: str = "none") -> ColourCast:
        return ColourCast((1.0, 1.0, 1.0), source, (0.0, 0.0, 0.0), 0.0, 0)

    @property
    def applied(self) -> bool:
        departure = max(abs(g - 1.0) for g in self.gains)
        return departure > 0.0 and departure >= self.min_correction

    @property
    def cast(self) -> tuple[float, float, float]:
        """The cast itself (the inverse of the correction), as channel gains."""
        r, g, b = (1.0 / x for x in self.gains)
        return (r, g, b)

    @property
    def ceiling(self) -> float:
        """The highest level every channel can reach after the correction: ``255 × min(gain)``.

        A channel the camera clipped at 255 lost what lay above it, so a highlight (a white bowl
        under a warm cast, say) is clipped in the channel the cast raises and keeps its level in
        the others; the gain that lowers that channel would tint it the complementary colour
        (cyan, here).  Clipping every corrected channel at the level the clipped one reaches
        keeps such highlights neutral, as a raw converter clips at the white level after the
        white-balance multipliers."""
        return float(LEVELS - 1) * min(self.gains)

    def apply(self, rgb: Image) -> Image:
        """``rgb`` with the cast removed (the same array when no correction applies)."""
        if not self.applied:
            return rgb
        levels = np.arange(LEVELS, dtype=np.float32)
        lut = np.stack([np.clip(levels * g, 0, self.ceiling) for g in self.gains], axis=1)
        table = lut.astype(np.uint8).reshape(1, 256, 3)
        out = cv2.LUT(np.ascontiguousarray(rgb), table)
        return np.asarray(out, dtype=np.uint8)

    def describe(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "cast_rgb": [round(c, 3) for c in self.cast],
            "correction_gains": [round(g, 3) for g in self.gains],
            "applied": self.applied,
            "reference_rgb": [round(c, 1) for c in self.reference_rgb],
            "exposure": round(self.exposure, 3),
            "reference_pixels": self.pixels,
        }


def _gains(ref: npt.NDArray[np.float64], max_gain: float) -> tuple[float, float, float]:
    g = np.clip(float(ref.mean()) / np.maximum(ref, 1.0), 1.0 / max_gain, max_gain)
    return (float(g[0]), float(g[1]), float(g[2]))


def _usable(px: npt.NDArray[np.float64], config: HandConfig) -> npt.NDArray[np.bool_]:
    out: npt.NDArray[np.bool_] = (px.max(axis=1) < config.clipped_level) & (
        px.mean(axis=1) > config.dark_level
    )
    return out


def estimate_cast(rgb: Image, table: Mask | None, config: HandConfig | None = None) -> ColourCast:
    """The cast of a hand-free frame: white patch on the table, else grey world (see the
    module docstring; ``config``: the thresholds, the defaults where ``None``)."""
    cfg = config or HandConfig()
    h, w = rgb.shape[:2]
    need = max(cfg.min_reference_px, int(cfg.min_reference_share * h * w))
    if table is not None and table.any():
        px = rgb[table].astype(np.float64)
        px = px[_usable(px, cfg)]
        if len(px) >= need:
            lum = px.mean(axis=1)
            px = px[lum >= np.median(lum)]
            chroma = px / np.maximum(px.sum(axis=1, keepdims=True), 1.0)
            centre = np.median(chroma, axis=0)
            px = px[np.abs(chroma - centre).max(axis=1) <= cfg.chroma_outlier]
            if len(px) >= need // 2:  # half: the brighter half was kept
                ref = np.median(px, axis=0)
                return ColourCast(
                    _gains(ref, cfg.max_gain),
                    "table (white patch)",
                    (float(ref[0]), float(ref[1]), float(ref[2])),
                    float(ref.mean()) / 255.0,
                    len(px),
                    cfg.min_correction,
                )
    px = rgb.reshape(-1, 3).astype(np.float64)
    px = px[_usable(px, cfg)]
    if len(px) < need:
        return ColourCast.none("no usable reference (too dark or clipped)")
    ref = px.mean(axis=0)
    return ColourCast(
        _gains(ref, cfg.max_gain),
        "grey world",
        (float(ref[0]), float(ref[1]), float(ref[2])),
        float(ref.mean()) / 255.0,
        len(px),
        cfg.min_correction,
    )
