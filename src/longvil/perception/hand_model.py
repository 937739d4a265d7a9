"""The hand model: which pixels of a frame are the demonstrator's hand, learned from this video.

A fixed skin range is one lamp or one orange object away from failing: a saturated orange
block, a carrot or a warm-lit red cylinder falls inside it, and the tracker takes part of the
object for the hand (its footprint cut short, its place moved).  So the hand's colour is
learned from the video itself, in the colour-corrected space (:mod:`.colour`):

1. **Seed.**  The fixed skin range (:func:`~longvil.perception.segment.skin_mask`,
   ``HandConfig.skin_*``) is the prior: until the model is learned (and where it cannot be) it
   decides alone, exactly as before.
2. **Samples.**  From a handful of analysed frames (``learn_frames``, ``learn_spacing_s``
   apart) where the prior's hand region is well in view, the pixels of that region that
   *moved* — differ from the first, hand-free frame (``motion_level``) — are the hand's.  No
   extra decoding and no MediaPipe pass: the frames are the tracker's own.
3. **Model.**  A 2-D histogram of the samples over (hue, saturation); its highest-density
   region holding ``coverage`` of them, grown by ``grow_bins`` for shading the learned frames
   did not show, and never beyond the prior, is the hand's colour.
4. **Objects are not hand.**  The named objects' pixels in the first frame (their detected
   silhouettes — the appearance models' own samples) make a second histogram; a colour bin
   where the objects are denser than the hand (``object_ratio``) is excluded.  So a red or
   orange object is never "hand" because of its hue, even where it sits inside the prior.

The verdict per pixel is one table lookup (``cv2.calcBackProject`` over hue × saturation) and a
brightness floor: as cheap as the fixed range.  What was learned (source ``motion`` or
``prior``, sample count, the model's centre, the bins excluded for objects) is recorded in
``trace.json`` next to the colour cast (``evidence.tracking.hand_model``).

Why motion and not MediaPipe's landmarks: with this backend there is no MediaPipe pass at all
(its keyframes come from this tracker's own dwells, one decode of the video), so no landmarks
exist to learn from.  A learner from landmarks would only serve runs that ask for MediaPipe
keyframes besides, a second path for a configuration nobody runs by default.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from longvil.perception.config.hand import HandConfig
from longvil.perception.segment import (
    Image,
    Mask,
    OccluderParams,
    OccluderParts,
    dilate,
    occluder_parts,
    skin_mask,
    sleeve_mask,
)

#: OpenCV's 8-bit hue and saturation ranges (hue 0–179, saturation 0–255)
HUE_LEVELS = 180
SAT_LEVELS = 256
Table = npt.NDArray[np.float32]


def _prior_table(config: HandConfig) -> Table:
    """The skin prior's hue × saturation table (255 where skin), full resolution."""
    h = np.arange(HUE_LEVELS, dtype=np.float64)[:, None]
    s = np.arange(SAT_LEVELS, dtype=np.float64)[None, :]
    inside = (
        (h >= config.skin_hue_min)
        & (h <= config.skin_hue_max)
        & (s >= config.skin_sat_min)
        & (s <= config.skin_sat_max)
    )
    return np.where(inside, 255.0, 0.0).astype(np.float32)


def _coarse_hist(px: npt.NDArray[np.uint8], config: HandConfig) -> npt.NDArray[np.float64]:
    """Counts of ``px`` (N×3 HSV) over (hue bin, saturation bin)."""
    nh = -(-HUE_LEVELS // config.hue_bin)
    ns = -(-SAT_LEVELS // config.sat_bin)
    hb = px[:, 0].astype(np.int64) // config.hue_bin
    sb = px[:, 1].astype(np.int64) // config.sat_bin
    counts = np.bincount(hb * ns + sb, minlength=nh * ns)
    return counts.reshape(nh, ns).astype(np.float64)


def _to_full(coarse: npt.NDArray[np.bool_], config: HandConfig) -> npt.NDArray[np.bool_]:
    full = np.repeat(np.repeat(coarse, config.hue_bin, axis=0), config.sat_bin, axis=1)
    out: npt.NDArray[np.bool_] = full[:HUE_LEVELS, :SAT_LEVELS]
    return out


@dataclass(frozen=True)
class HandModel:
    """A hand colour model: a hue × saturation table and a brightness floor."""

    table: Table  # (180, 256), 255 where a colour is hand
    val_min: float
    source: str  # "prior" (the fixed skin range) or "motion" (learned from the moving hand)
    samples: int = 0
    frames: tuple[int, ...] = ()
    centre_hsv: tuple[float, float, float] | None = None
    excluded_bins: int = 0
    object_pixels: int = 0

    @staticmethod
    def prior(config: HandConfig | None = None, samples: int = 0) -> HandModel:
        c = config or HandConfig()
        return HandModel(_prior_table(c), c.skin_val_min, "prior", samples)

    def mask(self, hsv: Image) -> Mask:
        """The pixels of ``hsv`` (OpenCV HSV) this model calls hand."""
        bp = cv2.calcBackProject(
            [np.ascontiguousarray(hsv)], [0, 1], self.table, [0, HUE_LEVELS, 0, SAT_LEVELS], 1
        )
        out: Mask = (np.asarray(bp) > 0) & (hsv[..., 2] >= self.val_min)
        return out

    def share_of(self, hsv_px: npt.NDArray[np.uint8]) -> float:
        """The share of ``hsv_px`` (N×3) this model calls hand."""
        if len(hsv_px) == 0:
            return 0.0
        hit = self.table[hsv_px[:, 0], hsv_px[:, 1]] > 0
        return float(np.mean(hit & (hsv_px[:, 2] >= self.val_min)))

    def describe(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "samples": self.samples,
            "frames": list(self.frames),
            "centre_hsv": None
            if self.centre_hsv is None
            else [round(c, 1) for c in self.centre_hsv],
            "hand_colours": int(np.count_nonzero(self.table)),
            "excluded_bins": self.excluded_bins,
            "object_pixels": self.object_pixels,
        }


def learn_hand_model(
    hand_px: npt.NDArray[np.uint8],
    object_px: npt.NDArray[np.uint8] | None,
    config: HandConfig | None = None,
    frames: tuple[int, ...] = (),
) -> HandModel:
    """The hand model of ``hand_px`` (N×3 HSV samples of the hand) against ``object_px`` (the
    named objects' pixels): see the module docstring.  Too few samples: the prior."""
    c = config or HandConfig()
    n = len(hand_px)
    if n < c.min_samples:
        return HandModel.prior(c, n)
    hist = _coarse_hist(hand_px, c)
    order = np.argsort(hist, axis=None)[::-1]
    mass = np.cumsum(hist.ravel()[order])
    keep_n = int(np.searchsorted(mass, c.coverage * mass[-1])) + 1
    region = np.zeros(hist.size, dtype=bool)
    region[order[:keep_n]] = True
    region = region.reshape(hist.shape)
    if c.grow_bins > 0:
        k = np.ones((2 * c.grow_bins + 1,) * 2, np.uint8)
        region = cv2.dilate(region.astype(np.uint8), k).astype(bool)
    excluded = np.zeros_like(region)
    m = 0 if object_px is None else len(object_px)
    if object_px is not None and m > 0:
        obj = _coarse_hist(object_px, c) / m
        excluded = region & (obj > 0) & (obj > c.object_ratio * hist / n)
    accept = _to_full(region & ~excluded, c) & (_prior_table(c) > 0)
    centre = np.median(hand_px.astype(np.float64), axis=0)
    return HandModel(
        np.where(accept, 255.0, 0.0).astype(np.float32),
        c.skin_val_min,
        "motion",
        n,
        frames,
        (float(centre[0]), float(centre[1]), float(centre[2])),
        int(excluded.sum()),
        m,
    )


@dataclass
class Occluder:
    """The hand-and-arm occluder of a video's analysed frames, with its hand model learned on
    the way (see the module docstring).  Made from the first (hand-free) frame."""

    first_rgb: Image
    background_skin: Mask
    background_dark: Mask
    params: OccluderParams
    fps: float
    model: HandModel
    learning: bool = True
    object_px: npt.NDArray[np.uint8] | None = None
    _prior: HandModel = field(default_factory=HandModel.prior)
    _both: Table | None = None
    _samples: list[npt.NDArray[np.uint8]] = field(default_factory=list)
    _frames: list[int] = field(default_factory=list)

    @staticmethod
    def start(
        rgb: Image, hsv: Image, fps: float, params: OccluderParams, background_margin_px: int
    ) -> Occluder:
        """From the first frame: its skin- and sleeve-coloured pixels, dilated by
        ``background_margin_px``, are background; ``params`` the sizes and thresholds."""
        c = params.config
        return Occluder(
            rgb.copy(),
            dilate(skin_mask(hsv, c), background_margin_px),
            dilate(sleeve_mask(hsv, c), background_margin_px),
            params,
            fps,
            HandModel.prior(c),
            learning=c.adapt,
            _prior=HandModel.prior(c),
        )

    @property
    def config(self) -> HandConfig:
        return self.params.config

    def add_objects(self, hsv: Image, masks: list[Mask]) -> None:
        """The named objects' pixels (their silhouettes in ``hsv``): colours never hand."""
        if not masks:
            return
        px = [hsv[m] for m in masks if m.any()]
        if px:
            self.object_px = np.concatenate(px).astype(np.uint8)

    def parts(self, hsv: Image) -> OccluderParts:
        if self.model.source == "prior":
            skin, hand = self.model.mask(hsv), None
        else:
            # one lookup for both verdicts: 255 the learned hand colour, 1 the prior's only
            if self._both is None:
                self._both = np.where(
                    self.model.table > 0, 255.0, np.where(self._prior.table > 0, 1.0, 0.0)
                ).astype(np.float32)
            bp = np.asarray(
                cv2.calcBackProject(
                    [np.ascontiguousarray(hsv)],
                    [0, 1],
                    self._both,
                    [0, HUE_LEVELS, 0, SAT_LEVELS],
                    1,
                )
            )
            bright = hsv[..., 2] >= self.model.val_min
            skin, hand = (bp > 0) & bright, bp == 255
        return occluder_parts(
            hsv, skin, self.background_skin, self.background_dark, self.params, hand
        )

    def observe(self, frame: int, rgb: Image, hsv: Image) -> OccluderParts:
        """The occluder of one analysed frame (in order), learning from it while learning."""
        p = self.parts(hsv)
        if self.learning:
            self._learn(frame, rgb, hsv, p)
        return p

    def _learn(self, frame: int, rgb: Image, hsv: Image, p: OccluderParts) -> None:
        c = self.config
        if self._frames and (frame - self._frames[-1]) < c.learn_spacing_s * self.fps:
            return
        if int(p.skin.sum()) < c.learn_min_area_factor * self.params.min_skin_area:
            return
        diff = cv2.absdiff(rgb, self.first_rgb)
        moved = np.asarray(diff).max(axis=2) > c.motion_level
        self._samples.append(hsv[p.skin & moved])
        self._frames.append(frame)
        if len(self._frames) >= c.learn_frames:
            self.learning = False
            self.model = learn_hand_model(
                np.concatenate(self._samples), self.object_px, c, tuple(self._frames)
            )
            self._samples.clear()

    def describe(self) -> dict[str, Any]:
        out = self.model.describe()
        if self.model.source == "prior" and self._frames:
            out["samples"] = int(sum(len(s) for s in self._samples))
            out["frames"] = list(self._frames)
        return out


__all__ = ["HandModel", "Occluder", "learn_hand_model"]
