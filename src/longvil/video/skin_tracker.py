"""A skin-colour hand tracker: the largest skin-coloured blob, its hand end.

It finds hands MediaPipe cannot — the rendered hand-and-forearm proxy of synthetic LongVILBench
videos above all — and serves as ``auto``'s fallback.  Per video, in two steps over one decoding
pass (frames are kept at a working size of at most 320 pixels):

1. **Colour model, adapted to the video.**  Colours are compared as chromaticity
   (``r = R/(R+G+B)``, ``g = G/(R+G+B)``), which does not change when a light gets brighter or
   dimmer or a surface turns away from it.  A fixed *skin locus* (warm, neither orange nor
   pink-purple) seeds a Gaussian model, fitted to the pixels that both fall in a looser locus and
   differ from the video's static background (its per-pixel median) — the moving hand.  Trimmed
   refits make the model this video's hand colour under this video's light (a cast, a texture),
   and the gate is "within 3.5 standard deviations of it, inside the loose locus".
2. **Blob and hand point, per frame.**  Skin pixels that are skin in almost every frame (a wooden
   table) count only where the frame differs from the background.  After a morphological clean-up
   the largest connected blob (at least 0.1% of the frame) is the hand.  When it is elongated and
   touches the image border — a forearm entering from the far side of the table — the position is
   the centroid of its *distal end* (the part farther than ``d_max - 1.5 w`` from where it enters,
   ``w`` the blob's mean width): that is the hand that grasps, whereas the whole blob's centroid
   would be dragged along by the forearm.  A compact blob's position is its centroid.

The track is labelled ``"hand"`` (colour says nothing about handedness); there is no depth.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from longvil.errors import ConfigError, VideoError
from longvil.video.hand_tracks import HandTrack, HandTracks, frames_with_any_hand
from longvil.video.io import VideoReader, resize_max_side

log = logging.getLogger(__name__)

LABEL = "hand"
_MIN_FRAMES_FOR_BACKGROUND = 10  # fewer frames cannot tell a static surface from a resting hand
_SAMPLES = 40  # frames used for the colour model and the noise level
_BACKGROUND_WINDOW_S = 3.0  # a frame's background: the median of the frames within this of it
_BACKGROUND_SAMPLES = 15  # ... taking this many of them
_BACKGROUND_CACHE = 128  # backgrounds kept (one per half second of video)
_MIN_MODEL_PIXELS = 60
_MAHALANOBIS2 = 3.5**2
_MIN_STD = 0.012  # chromaticity; keeps the fitted gate from collapsing on a flat-shaded render


@dataclass(frozen=True)
class _Locus:
    """A box-like region of chromaticity space, with a floor on brightness."""

    min_sum: float
    min_r_minus_g: float
    g_low: float
    g_high: float
    min_b: float
    max_r: float

    def contains(self, r: NDArray[Any], g: NDArray[Any], s: NDArray[Any]) -> NDArray[Any]:
        b = 1.0 - r - g
        return np.asarray(
            (s >= self.min_sum)
            & (r - g >= self.min_r_minus_g)
            & (g >= self.g_low)
            & (g <= self.g_high)
            & (b >= self.min_b)
            & (r <= self.max_r)
        )


# Human skin from pale to dark under white-ish light, shaded or not; excludes orange, yellow,
# red, purple, neutral greys and whites.
SKIN_LOCUS = _Locus(
    min_sum=100, min_r_minus_g=0.035, g_low=0.26, g_high=0.37, min_b=0.10, max_r=0.62
)
# Where a hand may wander under coloured light; only ever used together with the fitted model.
LOOSE_LOCUS = _Locus(
    min_sum=60, min_r_minus_g=0.015, g_low=0.22, g_high=0.40, min_b=0.06, max_r=0.70
)


class SkinTracker:
    """The hand as the largest skin-coloured blob; see the module docstring."""

    name = "skin"

    def __init__(
        self,
        *,
        work_side: int = 320,
        max_side: int | None = None,
        min_area_fraction: float = 0.001,
        static_fraction: float = 0.85,
        memory_limit_mb: float = 768.0,
    ) -> None:
        side = min(work_side, max_side) if max_side else work_side
        if side < 32:
            raise ConfigError(
                f"the skin tracker needs a working size of at least 32 pixels, not {side}"
            )
        if not 0.0 < min_area_fraction < 0.5:
            raise ConfigError(f"min_area_fraction must lie in (0, 0.5), not {min_area_fraction}")
        if not 0.0 < static_fraction <= 1.0:
            raise ConfigError(f"static_fraction must lie in (0, 1], not {static_fraction}")
        self.side = int(side)
        self.min_area_fraction = float(min_area_fraction)
        self.static_fraction = float(static_fraction)
        self.memory_limit_mb = float(memory_limit_mb)

    def track(self, video: VideoReader, progress: bool = False) -> HandTracks:
        from longvil.progress import progress_bar

        side = self._side_for(video)
        small: list[NDArray[Any]] = []
        sizes: list[tuple[int, int]] = []
        for frame in progress_bar(
            video,
            total=video.frame_count,
            desc="tracking hands (skin)",
            unit="frame",
            enabled=progress,
            mininterval=0.5,
            dynamic_ncols=True,
        ):
            sizes.append((frame.shape[1], frame.shape[0]))
            small.append(np.ascontiguousarray(resize_max_side(frame, side)))
        n = len(small)
        if n == 0:
            raise VideoError(f"{video.path}: no frame could be decoded")
        h, w = small[0].shape[:2]
        full_w, full_h = sizes[0]
        seg = _Segmenter(small, video.fps, self.min_area_fraction, self.static_fraction)
        steps = progress_bar(
            range(n),
            desc="finding the hand (skin)",
            unit="frame",
            enabled=progress,
            mininterval=0.5,
        )
        blobs = [seg.locate(i) for i in steps]
        del small
        entry = _entry_side(blobs, w, h)
        positions = np.full((n, 2), math.nan)
        areas = np.full(n, math.nan)
        sx, sy = full_w / w, full_h / h
        for i, blob in enumerate(blobs):
            if blob is not None:
                x, y = _hand_point(blob, entry, w, h)
                positions[i] = ((x + 0.5) * sx - 0.5, (y + 0.5) * sy - 0.5)
                areas[i] = blob.xs.size / (w * h)
        track = HandTrack(LABEL, positions=positions, depth=None, confidence=None)
        hands = {LABEL: track}
        details: dict[str, Any] = {
            "work_size": [w, h],
            "min_area_fraction": self.min_area_fraction,
            "static_fraction": self.static_fraction,
            "arm_enters_from": entry,
            **seg.describe(),
        }
        if np.isfinite(areas).any():
            details["median_blob_fraction"] = round(float(np.nanmedian(areas)), 5)
        return HandTracks(
            tracker=self.name,
            fps=video.fps,
            frame_count=n,
            width=video.width,
            height=video.height,
            hands=hands,
            frames_with_hand=frames_with_any_hand(hands, n),
            details=details,
        )

    def _side_for(self, video: VideoReader) -> int:
        """The working size, reduced when all frames at ``self.side`` would not fit the memory limit."""
        longest = max(video.width, video.height)
        side = min(self.side, longest)
        aspect = min(video.width, video.height) / longest
        per_frame = 3.0 * side * side * aspect
        need_mb = video.frame_count * per_frame / 2**20
        if need_mb > self.memory_limit_mb:
            side = max(64, int(side * math.sqrt(self.memory_limit_mb / need_mb)))
            log.info("%s: long video; the skin tracker works at %d pixels", video.path, side)
        return side


def _chromaticity(rgb: NDArray[Any]) -> tuple[NDArray[Any], NDArray[Any], NDArray[Any]]:
    f = rgb.astype(np.float32)
    s = f.sum(axis=2)
    inv = 1.0 / np.maximum(s, 1.0)
    return f[:, :, 0] * inv, f[:, :, 1] * inv, s


class _Segmenter:
    """The per-video colour model and backgrounds, and the per-frame blob search.

    The background of frame ``t`` is the per-pixel median of frames within ``±window`` of it
    (a slowly drifting camera stays aligned with it; a hand that moves on does not enter it),
    scaled by the frame's overall brightness relative to it (a light that dims or brightens).
    """

    def __init__(
        self,
        frames: list[NDArray[Any]],
        fps: float,
        min_area_fraction: float,
        static_fraction: float,
    ) -> None:
        self.frames = frames
        n = len(frames)
        h, w = frames[0].shape[:2]
        self.min_area = max(12, round(min_area_fraction * h * w))
        self.use_background = n >= _MIN_FRAMES_FOR_BACKGROUND
        self.window = max(5, round(_BACKGROUND_WINDOW_S * fps))
        self.block = max(1, round(fps / 2))
        self._backgrounds: dict[int, NDArray[Any]] = {}
        picks = np.unique(np.linspace(0, n - 1, min(n, _SAMPLES)).round().astype(int))
        self.fg_threshold = 0
        if self.use_background:
            diffs = [self._raw_difference(int(i)) for i in picks]
            self.fg_threshold = int(max(25.0, 3.0 * float(np.median(np.stack(diffs)))))
        self.mean: NDArray[Any] | None = None
        self.inv_cov: NDArray[Any] | None = None
        self.std: NDArray[Any] | None = None
        self._fit_model([int(i) for i in picks])
        self.static: NDArray[Any] | None = None
        if self.use_background:
            freq = np.mean([self.gate(frames[i]) for i in picks], axis=0)
            self.static = freq >= static_fraction
        self._open = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
        self._close = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "background": f"median of ±{self.window} frames" if self.use_background else None,
            "fg_threshold": self.fg_threshold,
        }
        if self.mean is not None and self.std is not None:
            out["skin_model"] = {
                "r_g_mean": [round(float(v), 4) for v in self.mean],
                "r_g_std": [round(float(v), 4) for v in self.std],
            }
        else:
            out["skin_model"] = "fixed skin locus"
        if self.static is not None:
            out["static_skin_fraction"] = round(float(self.static.mean()), 4)
        return out

    def _background(self, index: int) -> NDArray[Any]:
        b = index // self.block
        bg = self._backgrounds.get(b)
        if bg is None:
            n = len(self.frames)
            centre = min(n - 1, b * self.block + self.block // 2)
            lo, hi = max(0, centre - self.window), min(n, centre + self.window + 1)
            step = max(1, (hi - lo) // _BACKGROUND_SAMPLES)
            stack = np.stack(self.frames[lo:hi:step])
            k = (len(stack) - 1) // 2  # the lower median: one partition, no averaging
            bg = np.partition(stack, k, axis=0)[k]
            if len(self._backgrounds) >= _BACKGROUND_CACHE:
                self._backgrounds.pop(next(iter(self._backgrounds)))
            self._backgrounds[b] = bg
        return bg

    def _raw_difference(self, index: int) -> NDArray[Any]:
        """Largest per-channel difference from the background, after matching its brightness."""
        frame = self.frames[index].astype(np.float32)
        bg = self._background(index).astype(np.float32)
        sub = (slice(None, None, 4), slice(None, None, 4))
        ratio = frame[sub].reshape(-1, 3) / np.maximum(bg[sub].reshape(-1, 3), 8.0)
        gain = np.clip(np.median(ratio, axis=0), 0.25, 4.0)
        return np.asarray(np.abs(frame - bg * gain[None, None, :]).max(axis=2))

    def moving(self, index: int) -> NDArray[Any]:
        return np.asarray(self._raw_difference(index) > self.fg_threshold)

    def _fit_model(self, picks: list[int]) -> None:
        rs: list[NDArray[Any]] = []
        gs: list[NDArray[Any]] = []
        seeds: list[NDArray[Any]] = []
        for i in picks:
            r, g, s = _chromaticity(self.frames[i])
            cand = LOOSE_LOCUS.contains(r, g, s)
            if not self.use_background:
                return  # nothing tells the hand from the scene: keep the fixed locus
            cand &= self.moving(i)
            rs.append(r[cand])
            gs.append(g[cand])
            seeds.append(SKIN_LOCUS.contains(r[cand], g[cand], s[cand]))
        r_all = np.concatenate(rs)
        g_all = np.concatenate(gs)
        seed = np.concatenate(seeds)
        if r_all.size > 200_000:  # plenty for two means and a 2x2 covariance
            keep = np.random.default_rng(0).choice(r_all.size, 200_000, replace=False)
            r_all, g_all, seed = r_all[keep], g_all[keep], seed[keep]
        pts = np.stack([r_all, g_all], axis=1).astype(np.float64)
        start = pts[seed] if seed.sum() >= _MIN_MODEL_PIXELS else pts
        if len(start) < _MIN_MODEL_PIXELS:
            return  # nothing moves in skin-ish colours: use the fixed locus
        mean, cov = _robust_gaussian(start)
        for _ in range(3):
            d2 = _mahalanobis2(pts, mean, np.linalg.inv(cov))
            inl = pts[d2 <= _MAHALANOBIS2]
            if len(inl) < _MIN_MODEL_PIXELS:
                break
            mean, cov = _moments(inl)
        self.mean = mean
        self.inv_cov = np.linalg.inv(cov)
        self.std = np.sqrt(np.diag(cov))

    def gate(self, frame: NDArray[Any]) -> NDArray[Any]:
        """Skin-coloured pixels of ``frame`` under this video's model."""
        r, g, s = _chromaticity(frame)
        if self.mean is None or self.inv_cov is None:
            return SKIN_LOCUS.contains(r, g, s)
        dr = r - np.float32(self.mean[0])
        dg = g - np.float32(self.mean[1])
        a, b, c = (
            np.float32(v) for v in (self.inv_cov[0, 0], self.inv_cov[0, 1], self.inv_cov[1, 1])
        )
        d2 = a * dr * dr + 2 * b * dr * dg + c * dg * dg
        return np.asarray((d2 <= _MAHALANOBIS2) & LOOSE_LOCUS.contains(r, g, s))

    def locate(self, index: int) -> _Blob | None:
        """The largest skin blob of frame ``index`` (working-size pixels), or None."""
        mask = self.gate(self.frames[index])
        if self.static is not None:
            mask &= ~self.static | self.moving(index)
        m = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, self._open)
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, self._close)
        count, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
        if count <= 1:
            return None
        k = int(np.argmax(stats[1:, cv2.CC_STAT_AREA])) + 1
        if int(stats[k, cv2.CC_STAT_AREA]) < self.min_area:
            return None
        x0, y0 = int(stats[k, cv2.CC_STAT_LEFT]), int(stats[k, cv2.CC_STAT_TOP])
        bw, bh = int(stats[k, cv2.CC_STAT_WIDTH]), int(stats[k, cv2.CC_STAT_HEIGHT])
        ys, xs = np.nonzero(labels[y0 : y0 + bh, x0 : x0 + bw] == k)
        return _Blob((xs + x0).astype(np.int16), (ys + y0).astype(np.int16))


_ELONGATION = 2.0  # length / width above which a blob is an arm, not a hand alone


@dataclass
class _Blob:
    """The pixels of one blob (working-size coordinates)."""

    xs: NDArray[Any]
    ys: NDArray[Any]

    def extent(self) -> tuple[float, float]:
        """Length along the principal axis, and mean width (area / length)."""
        if self.xs.size < 3:
            return 1.0, 1.0
        fx = self.xs.astype(np.float64)
        fy = self.ys.astype(np.float64)
        axis = np.linalg.eigh(np.cov(np.stack([fx, fy])))[1][:, -1]
        t = fx * axis[0] + fy * axis[1]
        length = float(t.max() - t.min()) + 1.0
        return length, self.xs.size / length

    def border_gaps(self, w: int, h: int) -> dict[str, int]:
        return {
            "top": int(self.ys.min()),
            "bottom": int(h - 1 - self.ys.max()),
            "left": int(self.xs.min()),
            "right": int(w - 1 - self.xs.max()),
        }


def _entry_side(blobs: list[_Blob | None], w: int, h: int) -> str | None:
    """The image border the arm comes in from: the one elongated blobs come nearest to, by
    majority over the video (None when no blob is elongated)."""
    votes: dict[str, int] = {}
    for blob in blobs:
        if blob is None:
            continue
        length, width = blob.extent()
        if length < _ELONGATION * width:
            continue
        gaps = blob.border_gaps(w, h)
        side = min(gaps, key=lambda k: gaps[k])
        votes[side] = votes.get(side, 0) + 1
    if not votes:
        return None
    return max(votes, key=lambda k: votes[k])


def _hand_point(blob: _Blob, entry: str | None, w: int, h: int) -> tuple[float, float]:
    """The centroid of the blob's distal end: the pixels farther than ``d_max - 1.5 w`` from where
    it enters (its extreme towards the entry border), ``w`` its mean width.  For a compact blob
    (a hand alone) that is every pixel, so the point moves continuously from "hand at the end of
    an arm" to "hand alone".  Without an entry side (no arm in the video): the centroid."""
    fx = blob.xs.astype(np.float64)
    fy = blob.ys.astype(np.float64)
    if entry is None:
        return float(fx.mean()), float(fy.mean())
    _, width = blob.extent()
    depth = {"top": fy, "bottom": (h - 1) - fy, "left": fx, "right": (w - 1) - fx}[entry]
    near = depth <= depth.min() + max(1.0, 0.5 * width)
    ex, ey = fx[near].mean(), fy[near].mean()
    d = np.hypot(fx - ex, fy - ey)
    tip = d >= d.max() - 1.5 * width
    return float(fx[tip].mean()), float(fy[tip].mean())


def _moments(pts: NDArray[Any]) -> tuple[NDArray[Any], NDArray[Any]]:
    mean = pts.mean(axis=0)
    cov = np.cov(pts, rowvar=False) if len(pts) > 2 else np.zeros((2, 2))
    return mean, np.asarray(cov) + np.eye(2) * _MIN_STD**2


def _robust_gaussian(pts: NDArray[Any]) -> tuple[NDArray[Any], NDArray[Any]]:
    """Median centre and MAD-based spread: a start the trimmed refits cannot be dragged off by
    a minority of other moving colours."""
    med = np.median(pts, axis=0)
    mad = np.median(np.abs(pts - med), axis=0) * 1.4826
    return med, np.diag(mad**2) + np.eye(2) * _MIN_STD**2


def _mahalanobis2(pts: NDArray[Any], mean: NDArray[Any], inv_cov: NDArray[Any]) -> NDArray[Any]:
    d = pts - mean
    return np.asarray(np.einsum("ij,jk,ik->i", d, inv_cov, d))
