"""Keyframes from the vision backend's own hand track: the one observation pass.

The scene analysis already follows the hand (the occluder's lowest point, per analysed frame) to
track the objects it moves.  Its **dwells** — the minima of the hand's smoothed speed, below the
speed's 40th percentile, while it is in view (:func:`longvil.perception.hand.dwells`) — are the
moments the hand stood still: where it grasped, where it let go.  They are this backend's
keyframes, with the first and the last frame, completed by the paper's rule over the frames
where the hand was seen (:func:`longvil.video.keyframes.complete_paper`).  So the video is
decoded once, for the analysis, and no MediaPipe pass runs.

The same hand track, spread over every video frame (linear between analysed frames where the
hand was seen at both), gives ``keyframes.json`` and the speed plot in the format of
``longvil keyframes``; the analysis' thumbnails give the contact sheet and the run's keyframe
strip.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from longvil.agent.frames import Keyframes
from longvil.agent.roles import Evidence, KeyframeRequest, KeyframeSelection, Scene
from longvil.perception import hand
from longvil.perception.analysis import THUMBNAIL_MAX_SIDE, SceneAnalysis
from longvil.perception.config.hand import HandConfig

#: ``Keyframes.source`` of keyframes from the hand track
SOURCE = "vision:hand-track"


def hand_track_keyframes(
    a: SceneAnalysis,
    scene: Scene,
    request: KeyframeRequest,
    config: HandConfig | None = None,
) -> KeyframeSelection:
    """The keyframes of ``a``'s hand track (see the module docstring; ``config``: the
    thresholds, the defaults where ``None``)."""
    from longvil.video.keyframes import KeyframeParams, complete_paper

    cfg = config or HandConfig()
    tr = a.tracking
    n = max(1, int(tr.frame_count))
    fps = float(tr.fps)
    dwell_idx = hand.dwells(tr.hand_tip, tr.frames, fps, config=cfg)
    dwell_frames = sorted({int(tr.frames[i]) for i in dwell_idx})
    initial = sorted({0, n - 1, *(f for f in dwell_frames if 0 <= f < n)})
    seen = np.flatnonzero(~np.isnan(tr.hand_tip[:, 0]))
    hand_frames = [int(tr.frames[i]) for i in seen]
    params = KeyframeParams(
        smoothing_sigma_s=cfg.dwell_sigma_s,
        completion="paper" if request.completion else "none",
        delta_frames=request.delta_frames,
        condition=request.condition,
    )
    params.validate()
    delta = params.delta_for(fps) if request.completion else None
    added = complete_paper(initial, hand_frames, delta) if delta is not None else []
    final = sorted({*initial, *added})
    kf = Keyframes(
        fps=fps,
        frame_count=n,
        initial=initial,
        added=added,
        final=final,
        completion="paper" if request.completion else "none",
        source=SOURCE,
        params={
            "condition": request.condition,
            "delta_frames": request.delta_frames,
            "dwells": len(dwell_frames),
            "analysed_frames": len(tr.frames),
        },
    )
    images = _images(a, scene, final)
    summary = (
        f"{len(initial)} keyframes from the hand track ({len(dwell_frames)} dwells in "
        f"{len(tr.frames)} analysed frames, with the first and the last frame), "
        f"{len(added)} added by completion" + (f" (Δ {delta} frames)" if delta is not None else "")
    )
    evidence = Evidence(
        summary=summary,
        data={
            "source": SOURCE,
            "dwells": dwell_frames,
            "keyframes": initial,
            "added": added,
            "delta_frames": delta,
            "frames_with_hand": len(hand_frames),
        },
    )
    video = Path(scene.video) if scene.video else None
    write = None
    if video is not None and video.exists():

        def write(out_dir: Path) -> dict[str, Path]:
            from longvil.video.keyframes import write_keyframe_outputs

            result = keyframe_result(a, kf, dwell_frames, params, delta, cfg)
            result.thumbnails = dict(images)
            return write_keyframe_outputs(result, video, out_dir)

    return KeyframeSelection(kf, evidence, images, write)


def _images(a: SceneAnalysis, scene: Scene, frames: list[int]) -> dict[int, npt.NDArray[np.uint8]]:
    """Small copies of ``frames``: the analysis' thumbnails, and the few frames it did not
    analyse (the last frame, between two analysed ones) read once from the video."""
    from longvil.video.io import resize_max_side

    out: dict[int, npt.NDArray[np.uint8]] = {}
    for f in frames:
        thumb = a.thumbnails.get(f)
        if thumb is None:
            full = np.asarray(scene.frames.read(f), dtype=np.uint8)
            thumb = resize_max_side(full, THUMBNAIL_MAX_SIDE, fast=True)
        out[f] = thumb
    return out


def per_frame_positions(a: SceneAnalysis) -> npt.NDArray[np.float64]:
    """The hand's position (original-frame pixels) at every video frame, ``(N, 2)``: at the
    analysed frames as tracked, linear between two analysed frames that both saw the hand, NaN
    elsewhere."""
    tr = a.tracking
    n = max(1, int(tr.frame_count))
    pos = np.full((n, 2), math.nan)
    tips = np.asarray(tr.hand_tip, dtype=float) / (tr.scale or 1.0)
    frames = [int(f) for f in tr.frames]
    for k, f in enumerate(frames):
        if 0 <= f < n and not math.isnan(tips[k, 0]):
            pos[f] = tips[k]
        if k + 1 < len(frames):
            g = frames[k + 1]
            if g - f > 1 and not (math.isnan(tips[k, 0]) or math.isnan(tips[k + 1, 0])):
                t = (np.arange(f + 1, min(g, n)) - f) / (g - f)
                pos[f + 1 : min(g, n)] = tips[k] + t[:, None] * (tips[k + 1] - tips[k])
    return pos


def keyframe_result(
    a: SceneAnalysis,
    kf: Keyframes,
    dwell_frames: list[int],
    params: Any,
    delta: int | None,
    config: HandConfig | None = None,
) -> Any:
    """A :class:`~longvil.video.keyframes.KeyframeResult` of the hand track (for
    ``keyframes.json``, the speed plot and the contact sheet)."""
    from longvil.video.hands import HandTrack, HandTracks
    from longvil.video.keyframes import KeyframeResult, fill_gaps, hand_speed, smooth

    tr = a.tracking
    pos = per_frame_positions(a)
    n = len(pos)
    track = HandTrack("hand", pos)
    with_hand = track.detected_frames()
    scale = tr.scale or 1.0
    tracks = HandTracks(
        tracker="vision hand track",
        fps=float(tr.fps),
        frame_count=n,
        width=round(tr.size[0] / scale),
        height=round(tr.size[1] / scale),
        hands={"hand": track},
        frames_with_hand=with_hand,
        details={"analysed_frames": len(tr.frames), "source": SOURCE},
    )
    raw = hand_speed(pos)
    filled = fill_gaps(raw)
    sm = (
        smooth(filled, (config or HandConfig()).dwell_sigma_s * float(tr.fps))
        if filled is not None
        else np.full(len(raw), math.nan)
    )
    return KeyframeResult(
        fps=float(tr.fps),
        frame_count=n,
        keyframes=list(kf.initial),
        added=list(kf.added),
        final=list(kf.final),
        frames_with_hand=with_hand,
        tracks=tracks,
        speed_raw={"hand": raw},
        speed_smooth={"hand": sm},
        minima={"hand": [f for f in dwell_frames if 0 <= f < max(n - 1, 1)]},
        params=params,
        delta_frames=delta,
    )
