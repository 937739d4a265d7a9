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
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from longvil.errors import LongvilError
from longvil.video.hands import HandTracker, HandTracks
from longvil.video.keyframe_types import COMPLETIONS as COMPLETIONS
from longvil.video.keyframe_types import CONDITIONS as CONDITIONS
from longvil.video.keyframe_types import DEFAULT_DELTA_S as DEFAULT_DELTA_S
from longvil.video.keyframe_types import UPSTREAM_MAX_GAP_S as UPSTREAM_MAX_GAP_S
from longvil.video.keyframe_types import UPSTREAM_MEDIAN_FACTOR as UPSTREAM_MEDIAN_FACTOR
from longvil.video.keyframe_types import KeyframeParams as KeyframeParams
from longvil.video.keyframe_types import KeyframeResult as KeyframeResult

if TYPE_CHECKING:
    from longvil.video.io import VideoReader

log = logging.getLogger(__name__)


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
