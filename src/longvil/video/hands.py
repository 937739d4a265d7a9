"""Hand tracks: where each hand is in every frame, from one of several trackers.

* ``mediapipe`` (:class:`~longvil.video.mediapipe_tracker.MediaPipeTracker`) — MediaPipe Hands in
  video mode, up to two hands; a hand's position is the mean of its 21 landmarks in pixels, its
  depth the mean landmark ``z``, tracks keyed by MediaPipe's handedness (``"Left"``/``"Right"``),
  as the upstream LongVIL code does.
* ``skin`` (:class:`~longvil.video.skin_tracker.SkinTracker`) — the largest skin-coloured blob with
  per-video adaptive colour thresholds; for rendered hands, and where MediaPipe sees nothing.
* ``auto`` (:class:`AutoTracker`) — MediaPipe, unless it finds a hand on fewer than 10% of a
  video's frames; then the skin tracker for that whole video.  The decision is per video, not per
  frame: mixing two trackers' notions of "the hand's position" inside one track would put jumps
  into the speed curve that look exactly like motion.

Every tracker returns a :class:`HandTracks`.  Positions are pixel coordinates of the original
frame (also when a tracker works on a downscaled copy), ``NaN`` where the hand was not found.
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING, Any

from longvil.errors import ConfigError
from longvil.video.hand_tracks import HandTrack, HandTracker, HandTracks, frames_with_any_hand

if TYPE_CHECKING:
    from longvil.video.io import VideoReader

log = logging.getLogger(__name__)

TRACKERS = ("auto", "mediapipe", "skin")

__all__ = [
    "TRACKERS",
    "AutoTracker",
    "HandTrack",
    "HandTracker",
    "HandTracks",
    "frames_with_any_hand",
    "get_tracker",
]


class AutoTracker:
    """MediaPipe where it finds hands, otherwise the skin tracker — decided per video.

    MediaPipe runs first.  When it finds a hand on at least ``confident_fraction`` of the frames,
    its tracks are the answer.  Otherwise (a rendered hand proxy, a gloved hand, a view MediaPipe
    only partly parses) the skin tracker also runs — a second decoding pass, only in that case —
    and wins when it sees a hand on clearly more frames (``skin_advantage`` times as many, and at
    least ``min_fraction`` of the video); MediaPipe's tracks stand when they cover at least
    ``min_fraction`` and the skin tracker does not do clearly better.  ``details["auto"]`` records
    what was decided and why.
    """

    name = "auto"

    def __init__(
        self,
        mediapipe: HandTracker | None = None,
        skin: HandTracker | None = None,
        *,
        min_fraction: float = 0.10,
        min_frames: int = 3,
        confident_fraction: float = 0.5,
        skin_advantage: float = 1.5,
    ) -> None:
        if mediapipe is None or skin is None:
            from longvil.video.mediapipe_tracker import MediaPipeTracker
            from longvil.video.skin_tracker import SkinTracker

            mediapipe = mediapipe or MediaPipeTracker()
            skin = skin or SkinTracker()
        self.mediapipe = mediapipe
        self.skin = skin
        self.min_fraction = min_fraction
        self.min_frames = min_frames
        self.confident_fraction = confident_fraction
        self.skin_advantage = skin_advantage

    def track(self, video: VideoReader, progress: bool = False) -> HandTracks:
        try:
            first = self.mediapipe.track(video, progress=progress)
        except ConfigError as exc:  # MediaPipe not installed: the skin tracker alone
            log.warning("%s; using the skin-colour tracker", exc)
            second = self.skin.track(video, progress=progress)
            second.details["auto"] = f"mediapipe unavailable ({exc})"
            return second
        n_mp = len(first.frames_with_hand)
        need = max(self.min_frames, math.ceil(self.min_fraction * first.frame_count))
        if n_mp >= self.confident_fraction * first.frame_count and n_mp >= need:
            first.details["auto"] = f"mediapipe found a hand on {n_mp}/{first.frame_count} frames"
            return first
        log.info(
            "MediaPipe found a hand on only %d/%d frames; trying the skin-colour tracker too",
            n_mp,
            first.frame_count,
        )
        second = self.skin.track(video, progress=progress)
        n_skin = len(second.frames_with_hand)
        if n_skin >= need and n_skin >= self.skin_advantage * n_mp:
            second.details["auto"] = (
                f"mediapipe found a hand on only {n_mp}/{first.frame_count} frames; "
                f"the skin tracker on {n_skin}"
            )
            return second
        if n_mp >= need:
            first.details["auto"] = (
                f"mediapipe found a hand on {n_mp}/{first.frame_count} frames "
                f"(the skin tracker on {n_skin})"
            )
            return first
        if n_skin > n_mp:
            second.details["auto"] = (
                f"mediapipe found a hand on only {n_mp}/{first.frame_count} frames; "
                f"the skin tracker on {n_skin}"
            )
            return second
        first.details["auto"] = (
            f"neither tracker found hands (mediapipe {n_mp}, skin {n_skin} frames)"
        )
        return first


_MEDIAPIPE_OPTIONS = {
    "max_side",
    "model_complexity",
    "min_detection_confidence",
    "min_tracking_confidence",
    "max_num_hands",
    "detect_every",
}
_SKIN_OPTIONS = {"max_side", "work_side", "min_area_fraction", "static_fraction"}


def get_tracker(name: str = "auto", **options: Any) -> HandTracker:
    """The tracker called ``name`` (``auto``, ``mediapipe`` or ``skin``) built with ``options``.

    Options a tracker does not take are a :class:`ConfigError`; for ``auto`` each option goes to
    the tracker(s) that take it (``max_side`` to both).  ``None`` values mean "default".
    """
    if name not in TRACKERS:
        raise ConfigError(f"unknown hand tracker {name!r}; valid trackers: {', '.join(TRACKERS)}")
    opts = {k: v for k, v in options.items() if v is not None}
    valid = {"mediapipe": _MEDIAPIPE_OPTIONS, "skin": _SKIN_OPTIONS}.get(
        name, _MEDIAPIPE_OPTIONS | _SKIN_OPTIONS
    )
    unknown = sorted(set(opts) - valid)
    if unknown:
        raise ConfigError(
            f"hand tracker {name!r} takes no option {', '.join(unknown)}; it takes {', '.join(sorted(valid))}"
        )
    from longvil.video.mediapipe_tracker import MediaPipeTracker
    from longvil.video.skin_tracker import SkinTracker

    mp_opts = {k: v for k, v in opts.items() if k in _MEDIAPIPE_OPTIONS}
    skin_opts = {k: v for k, v in opts.items() if k in _SKIN_OPTIONS}
    if name == "mediapipe":
        return MediaPipeTracker(**mp_opts)
    if name == "skin":
        return SkinTracker(**skin_opts)
    return AutoTracker(MediaPipeTracker(**mp_opts), SkinTracker(**skin_opts))
