"""Keyframes from hand motion, and keyframe completion (the first half of LongVIL's G_plan).

Per hand, independently (as upstream LongVIL does for both hands):

1. speed ``v_t = ||h_{t+1} - h_t||`` in pixels per frame, ``t = 0 .. N-2``; undefined (NaN) where
   either frame lacks the hand;
2. undefined speeds filled by linear interpolation (held constant before the first and after the
   last defined one);
3. Gaussian smoothing, sigma ``smoothing_sigma_s`` seconds (5 frames at 30 fps);
4. every local minimum of the smoothed speed (plateaus count once, at their middle);
5. greedy minimum separation: a minimum is kept when it lies at least ``min_separation_s`` seconds
   (15 frames at 30 fps) after the last kept one.

The keyframes are the union over hands plus the first and the last frame.

**Completion** adds frames where keyframes are far apart.  ``paper`` (the LongVIL paper's rule):
for adjacent keyframes ``i < j`` with ``j - i > Δ``, add the hand-visible frames nearest to
``floor(i + (j-i)/3)`` and ``floor(i + 2(j-i)/3)`` (ties go to the earlier frame); Δ is 100 frames
for clean and 50 for complex videos at 30 fps — kept in seconds (10/3 s and 5/3 s) so other frame
rates work, or set in frames or seconds.  ``upstream`` (the published code's ``AddFrames``): a
gap counts when it exceeds 1.8 × the median gap or 100 frames (at 30 fps; kept in seconds), and
the candidates are hand-visible frames strictly inside the gap.  ``none`` adds nothing.
"""

from __future__ import annotations

import itertools
import logging
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from longvil.errors import ConfigError, LongvilError
from longvil.video.hands import HandTracker, HandTracks

if TYPE_CHECKING:
    from longvil.video.io import VideoReader

log = logging.getLogger(__name__)

COMPLETIONS = ("paper", "upstream", "none")
CONDITIONS = ("clean", "complex")
# Δ of the paper: 100 frames (clean) and 50 frames (complex) of 30 fps video.
DEFAULT_DELTA_S = {"clean": 100 / 30, "complex": 50 / 30}
UPSTREAM_MEDIAN_FACTOR = 1.8
UPSTREAM_MAX_GAP_S = 100 / 30


@dataclass
class KeyframeParams:
    """Every duration is in seconds, so a 60 fps video behaves like a 30 fps one."""

    smoothing_sigma_s: float = 5 / 30
    min_separation_s: float = 0.5
    completion: str = "paper"  # "paper" | "upstream" | "none"
    delta_frames: int | None = None  # Δ in frames; wins over delta_s
    delta_s: float | None = None  # Δ in seconds; default by condition
    condition: str = "clean"  # "clean" | "complex": picks the default Δ
    upstream_median_factor: float = UPSTREAM_MEDIAN_FACTOR
    upstream_max_gap_s: float = UPSTREAM_MAX_GAP_S

    def validate(self) -> None:
        if self.completion not in COMPLETIONS:
            raise ConfigError(
                f"unknown completion {self.completion!r}; valid: {', '.join(COMPLETIONS)}"
            )
        if self.condition not in CONDITIONS:
            raise ConfigError(
                f"unknown condition {self.condition!r}; valid: {', '.join(CONDITIONS)}"
            )
        if not (math.isfinite(self.smoothing_sigma_s) and self.smoothing_sigma_s >= 0):
            raise ConfigError(f"smoothing sigma must be >= 0 seconds, not {self.smoothing_sigma_s}")
        if not (math.isfinite(self.min_separation_s) and self.min_separation_s >= 0):
            raise ConfigError(
                f"minimum separation must be >= 0 seconds, not {self.min_separation_s}"
            )
        if self.delta_frames is not None and self.delta_s is not None:
            raise ConfigError("give Δ in frames or in seconds, not both")
        if self.delta_frames is not None and self.delta_frames < 1:
            raise ConfigError(f"Δ must be at least 1 frame, not {self.delta_frames}")
        if self.delta_s is not None and not (math.isfinite(self.delta_s) and self.delta_s > 0):
            raise ConfigError(f"Δ must be a positive number of seconds, not {self.delta_s}")

    def sigma_frames(self, fps: float) -> float:
        return self.smoothing_sigma_s * fps

    def separation_frames(self, fps: float) -> int:
        return round(self.min_separation_s * fps)

    def delta_for(self, fps: float) -> int:
        """Δ in frames for a video of ``fps``."""
        if self.delta_frames is not None:
            return int(self.delta_frames)
        seconds = self.delta_s if self.delta_s is not None else DEFAULT_DELTA_S[self.condition]
        return max(1, round(seconds * fps))


@dataclass
class KeyframeResult:
    fps: float
    frame_count: int
    keyframes: list[int]  # before completion
    added: list[int]  # frames completion added
    final: list[int]  # sorted union
    frames_with_hand: list[int]
    tracks: HandTracks
    speed_raw: dict[str, NDArray[Any]]  # (N-1,), NaN where undefined
    speed_smooth: dict[
        str, NDArray[Any]
    ]  # (N-1,), NaN for a hand never tracked in two adjacent frames
    minima: dict[str, list[int]] = field(
        default_factory=dict
    )  # per hand, after the separation rule
    params: KeyframeParams = field(default_factory=KeyframeParams)
    delta_frames: int | None = None  # Δ used (None when completion is "none")
    warnings: list[str] = field(default_factory=list)
    # Thumbnails of frames kept from the tracking pass (contact sheet without decoding again).
    thumbnails: dict[int, NDArray[Any]] = field(default_factory=dict, repr=False)

    def to_json(self) -> dict[str, Any]:
        rng = self.tracks.hand_frame_range
        return {
            "fps": self.fps,
            "frame_count": self.frame_count,
            "width": self.tracks.width,
            "height": self.tracks.height,
            "tracker": self.tracks.tracker,
            "keyframes": self.keyframes,
            "completion": {
                "method": self.params.completion,
                "delta_frames": self.delta_frames,
                "added": self.added,
            },
            "completed_keyframes": self.final,
            "frames_with_hand": self.frames_with_hand,
            "hand_frame_range": list(rng) if rng else None,
            "minima_per_hand": self.minima,
            "params": asdict(self.params),
            "warnings": self.warnings,
            "tracks": self.tracks.to_json(),
        }


def hand_speed(positions: NDArray[Any]) -> NDArray[Any]:
    """``||p[t+1] - p[t]||`` for ``t = 0 .. N-2``; NaN where either position is missing."""
    p = np.asarray(positions, dtype=float)
    if len(p) < 2:
        return np.zeros(0)
    return np.asarray(np.linalg.norm(p[1:] - p[:-1], axis=1))


def fill_gaps(values: NDArray[Any]) -> NDArray[Any] | None:
    """NaNs replaced by linear interpolation (constant beyond the ends); None if all are NaN."""
    v = np.asarray(values, dtype=float).copy()
    ok = ~np.isnan(v)
    if not ok.any():
        return None
    if not ok.all():
        x = np.arange(len(v))
        v[~ok] = np.interp(x[~ok], x[ok], v[ok])
    return v


def smooth(values: NDArray[Any], sigma_frames: float, truncate: float = 4.0) -> NDArray[Any]:
    """Gaussian smoothing with mirror-reflected ends (``d c b a | a b c d | d c b a``).

    The same numbers as ``scipy.ndimage.gaussian_filter1d(values, sigma, mode="reflect")`` (the
    tests check it), without importing SciPy's ndimage, which would cost the command line more
    than all the arithmetic here.
    """
    v = np.asarray(values, dtype=float)
    if sigma_frames <= 0 or len(v) < 2:
        return v.copy()
    radius = int(truncate * sigma_frames + 0.5)
    x = np.arange(-radius, radius + 1, dtype=float)
    kernel = np.exp(-0.5 * (x / sigma_frames) ** 2)
    kernel /= kernel.sum()
    padded = _reflect_pad(v, radius)
    return np.asarray(np.convolve(padded, kernel[::-1], mode="valid"))


def _reflect_pad(v: NDArray[Any], radius: int) -> NDArray[Any]:
    # Repeated mirroring, as SciPy does, also when the pad is longer than the signal.
    period = np.concatenate([v, v[::-1]])
    idx = np.arange(-radius, len(v) + radius) % len(period)
    return np.asarray(period[idx])


def local_minima(values: NDArray[Any]) -> list[int]:
    """Indices of local minima: lower than both neighbours; a flat bottom counts once, at its
    middle (left-rounded); the two ends never count.  (``scipy.signal.find_peaks`` of the
    negated curve gives the same indices; the tests check it.)"""
    x = np.asarray(values, dtype=float)
    n = len(x)
    out: list[int] = []
    i = 1
    while i < n - 1:
        if x[i - 1] > x[i]:
            j = i
            while j + 1 < n and x[j + 1] == x[i]:
                j += 1
            if j + 1 < n and x[j + 1] > x[i]:
                out.append((i + j) // 2)
            i = j + 1
        else:
            i += 1
    return out


def separate(indices: list[int], min_gap: int) -> list[int]:
    """Greedy: keep an index when it is at least ``min_gap`` after the last one kept."""
    kept: list[int] = []
    for i in indices:
        if not kept or i - kept[-1] >= min_gap:
            kept.append(i)
    return kept


def nearest(candidates: NDArray[Any], target: float) -> int:
    """The candidate nearest ``target`` (ties: the earlier); ``candidates`` sorted, non-empty."""
    k = int(np.searchsorted(candidates, target))
    best = int(candidates[min(k, len(candidates) - 1)])
    if k > 0 and abs(int(candidates[k - 1]) - target) <= abs(best - target):
        best = int(candidates[k - 1])
    return best


def complete_paper(keyframes: list[int], hand_frames: list[int], delta: int) -> list[int]:
    """Frames the paper's completion adds (not already keyframes), sorted."""
    cands = np.asarray(sorted(hand_frames), dtype=int)
    if len(cands) == 0:
        return []
    have = set(keyframes)
    added: set[int] = set()
    for i, j in itertools.pairwise(keyframes):
        if j - i > delta:
            for target in (math.floor(i + (j - i) / 3), math.floor(i + 2 * (j - i) / 3)):
                k = nearest(cands, target)
                if k not in have:
                    added.add(k)
    return sorted(added)


def complete_upstream(
    keyframes: list[int], hand_frames: list[int], median_factor: float, max_gap: int
) -> list[int]:
    """Frames the published ``AddFrames`` tool adds (not already keyframes), sorted."""
    if len(keyframes) < 2:
        return []
    gaps = np.diff(keyframes)
    median = float(np.median(gaps))
    cands = np.asarray(sorted(hand_frames), dtype=int)
    have = set(keyframes)
    added: set[int] = set()
    for start, end in itertools.pairwise(keyframes):
        gap = end - start
        if gap > median * median_factor or gap > max_gap:
            inside = cands[(cands > start) & (cands < end)]
            if len(inside) == 0:
                continue
            for target in (start + gap // 3, start + 2 * gap // 3):
                k = nearest(inside, target)
                if k not in have:
                    added.add(k)
    return sorted(added)


def keyframes_from_tracks(
    tracks: HandTracks, params: KeyframeParams | None = None
) -> KeyframeResult:
    """Keyframes (and completion) from hand tracks; see the module docstring."""
    params = params or KeyframeParams()
    params.validate()
    n = int(tracks.frame_count)
    fps = float(tracks.fps)
    sigma = params.sigma_frames(fps)
    gap = params.separation_frames(fps)
    speed_raw: dict[str, NDArray[Any]] = {}
    speed_smooth: dict[str, NDArray[Any]] = {}
    minima: dict[str, list[int]] = {}
    union: set[int] = set()
    for label, hand in tracks.hands.items():
        raw = hand_speed(hand.positions[:n])
        speed_raw[label] = raw
        filled = fill_gaps(raw)
        if filled is None:
            speed_smooth[label] = np.full(len(raw), math.nan)
            continue
        sm = smooth(filled, sigma)
        speed_smooth[label] = sm
        kept = separate(local_minima(sm), gap)
        minima[label] = kept
        union.update(kept)
    keyframes = sorted(union | {0, max(n - 1, 0)})
    hand_frames = [int(i) for i in tracks.frames_with_hand if 0 <= i < n]
    warnings: list[str] = []
    if not hand_frames:
        warnings.append(
            f"no hand found in {n} frame(s) (tracker {tracks.tracker}); "
            "the keyframes are only the first and the last frame"
        )
    elif not minima:
        warnings.append(
            "no hand was tracked in two adjacent frames; the keyframes are only the first and the last frame"
        )
    delta: int | None = None
    added: list[int] = []
    if params.completion == "paper":
        delta = params.delta_for(fps)
        added = complete_paper(keyframes, hand_frames, delta)
    elif params.completion == "upstream":
        delta = max(1, round(params.upstream_max_gap_s * fps))
        added = complete_upstream(keyframes, hand_frames, params.upstream_median_factor, delta)
    final = sorted(set(keyframes) | set(added))
    return KeyframeResult(
        fps=fps,
        frame_count=n,
        keyframes=keyframes,
        added=added,
        final=final,
        frames_with_hand=hand_frames,
        tracks=tracks,
        speed_raw=speed_raw,
        speed_smooth=speed_smooth,
        minima=minima,
        params=params,
        delta_frames=delta,
        warnings=warnings,
    )


class ThumbnailStore:
    """Small copies of every frame of the tracking pass, up to a memory budget, so the contact
    sheet needs no second decoding pass (frames past the budget are read again on demand)."""

    def __init__(self, max_side: int = 320, budget_mb: float = 384.0) -> None:
        self.max_side = max_side
        self.budget = int(budget_mb * 2**20)
        self.used = 0
        self.frames: dict[int, NDArray[Any]] = {}

    def __call__(self, index: int, frame: NDArray[Any]) -> None:
        if self.used >= self.budget or index in self.frames:
            return
        from longvil.video.io import resize_max_side

        small = resize_max_side(frame, self.max_side, fast=True)
        if small is frame:
            small = frame.copy()
        self.frames[index] = small
        self.used += small.nbytes

    def keep_only(self, indices: list[int]) -> dict[int, NDArray[Any]]:
        return {i: self.frames[i] for i in indices if i in self.frames}


def extract_keyframes(
    video: str | Path | VideoReader,
    hands: str | HandTracker = "auto",
    params: KeyframeParams | None = None,
    progress: bool = False,
    *,
    tracker_options: dict[str, Any] | None = None,
    keep_thumbnails: bool = True,
) -> KeyframeResult:
    """Track hands through ``video`` (a path or an open reader) and compute its keyframes.

    ``hands`` is a tracker name for :func:`~longvil.video.hands.get_tracker` (with
    ``tracker_options``) or a tracker.  The video is decoded once; small copies of its frames are
    kept in ``result.thumbnails`` for the final keyframes (``keep_thumbnails``).
    """
    from longvil.video.hands import get_tracker
    from longvil.video.io import TappedVideo, open_video

    params = params or KeyframeParams()
    params.validate()
    tracker = get_tracker(hands, **(tracker_options or {})) if isinstance(hands, str) else hands
    if isinstance(video, (str, Path)):
        with open_video(video) as reader:
            return _extract(reader, tracker, params, progress, keep_thumbnails, TappedVideo)
    return _extract(video, tracker, params, progress, keep_thumbnails, TappedVideo)


def _extract(
    reader: VideoReader,
    tracker: HandTracker,
    params: KeyframeParams,
    progress: bool,
    keep_thumbnails: bool,
    tapped: Any,
) -> KeyframeResult:
    store = ThumbnailStore() if keep_thumbnails else None
    source = tapped(reader, store) if store is not None else reader
    tracks = tracker.track(source, progress=progress)
    result = keyframes_from_tracks(tracks, params)
    if store is not None:
        result.thumbnails = store.keep_only(result.final)
    for w in result.warnings:
        log.warning("%s: %s", reader.path, w)
    return result


def write_keyframe_outputs(
    result: KeyframeResult, video: VideoReader | str | Path, out_dir: str | Path
) -> dict[str, Path]:
    """Write ``keyframes.json``, ``keyframelist.json`` (upstream format: the final list),
    ``frames_with_hand.json``, ``speed_plot.png`` and ``contact_sheet.png`` into ``out_dir``,
    each atomically.  Returns their paths by name.  ``video`` (an open reader, or a path that is
    opened for the occasion) supplies the contact sheet's frames that ``result.thumbnails``
    lacks."""
    if isinstance(video, (str, Path)):
        from longvil.video.io import open_video

        with open_video(video) as reader:
            return write_keyframe_outputs(result, reader, out_dir)
    from longvil.io_utils import atomic_write_bytes, atomic_write_json
    from longvil.video.plots import contact_sheet_png, speed_plot_png

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LongvilError(
            f"{out}: cannot create the output folder ({exc.strerror or exc})"
        ) from None
    paths = {
        "keyframes": out / "keyframes.json",
        "keyframelist": out / "keyframelist.json",
        "frames_with_hand": out / "frames_with_hand.json",
        "speed_plot": out / "speed_plot.png",
        "contact_sheet": out / "contact_sheet.png",
    }
    doc = result.to_json()
    doc["video"] = str(video.path)
    missing = [i for i in result.final if i not in result.thumbnails]
    images = dict(result.thumbnails)
    if missing:
        images.update(zip(missing, video.frames(missing), strict=True))
    try:
        atomic_write_json(paths["keyframes"], doc)
        atomic_write_json(paths["keyframelist"], result.final, indent=4)
        atomic_write_json(paths["frames_with_hand"], result.frames_with_hand, indent=4)
        atomic_write_bytes(paths["speed_plot"], speed_plot_png(result, title=video.path.name))
        sheet = contact_sheet_png(result, images, title=video.path.name)
        atomic_write_bytes(paths["contact_sheet"], sheet)
    except OSError as exc:
        raise LongvilError(f"{out}: cannot write the outputs ({exc.strerror or exc})") from None
    return paths
