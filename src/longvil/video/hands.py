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

import inspect
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from longvil.errors import ConfigError
from longvil.registry import Registry
from longvil.signatures import protocol_problems

if TYPE_CHECKING:
    from longvil.video.io import VideoReader

log = logging.getLogger(__name__)


@dataclass
class HandTrack:
    """One hand over a video: ``positions`` ``(N, 2)`` pixel ``x, y``, ``NaN`` where undetected."""

    label: str
    positions: NDArray[Any]
    depth: NDArray[Any] | None = None  # (N,), NaN where undetected; None when the tracker has none
    confidence: NDArray[Any] | None = None  # (N,) tracker score in [0, 1], NaN where undetected

    @property
    def detected(self) -> NDArray[Any]:
        """Boolean ``(N,)``: was the hand found in that frame."""
        return np.asarray(~np.isnan(self.positions[:, 0]))

    def detected_frames(self) -> list[int]:
        return [int(i) for i in np.flatnonzero(self.detected)]

    def to_json(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "detected_frames": int(self.detected.sum()),
            "positions": [
                None if math.isnan(x) else [round(x, 2), round(y, 2)]
                for x, y in self.positions.tolist()
            ],
            "depth": _floats_json(self.depth, 5),
            "confidence": _floats_json(self.confidence, 3),
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> HandTrack:
        pos = np.array(
            [[math.nan, math.nan] if p is None else p for p in data["positions"]], dtype=float
        )
        return cls(
            label=str(data["label"]),
            positions=pos.reshape(-1, 2),
            depth=_floats_from_json(data.get("depth")),
            confidence=_floats_from_json(data.get("confidence")),
        )


@dataclass
class HandTracks:
    """All hands of one video, as one tracker saw them."""

    tracker: str
    fps: float
    frame_count: int
    width: int
    height: int
    hands: dict[str, HandTrack]
    frames_with_hand: list[int]
    details: dict[str, Any] = field(default_factory=dict)  # tracker options, auto's decision, ...

    @property
    def hand_frame_range(self) -> tuple[int, int] | None:
        """First and last frame with a hand, or None."""
        if not self.frames_with_hand:
            return None
        return self.frames_with_hand[0], self.frames_with_hand[-1]

    def to_json(self) -> dict[str, Any]:
        return {
            "tracker": self.tracker,
            "fps": self.fps,
            "frame_count": self.frame_count,
            "width": self.width,
            "height": self.height,
            "details": self.details,
            "frames_with_hand": self.frames_with_hand,
            "hands": {k: h.to_json() for k, h in self.hands.items()},
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> HandTracks:
        return cls(
            tracker=str(data["tracker"]),
            fps=float(data["fps"]),
            frame_count=int(data["frame_count"]),
            width=int(data["width"]),
            height=int(data["height"]),
            hands={k: HandTrack.from_json(v) for k, v in data["hands"].items()},
            frames_with_hand=[int(i) for i in data["frames_with_hand"]],
            details=dict(data.get("details") or {}),
        )


@runtime_checkable
class HandTracker(Protocol):
    """Turns a video into :class:`HandTracks` in one sequential pass over its frames."""

    name: str

    def track(self, video: VideoReader, progress: bool = False) -> HandTracks: ...


def frames_with_any_hand(hands: dict[str, HandTrack], frame_count: int) -> list[int]:
    any_hand = np.zeros(frame_count, dtype=bool)
    for h in hands.values():
        any_hand |= h.detected[:frame_count]
    return [int(i) for i in np.flatnonzero(any_hand)]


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
        # the two trackers by name (the registry imports them; they build on this module)
        self.mediapipe = mediapipe or HAND_TRACKERS.get("mediapipe")()
        self.skin = skin or HAND_TRACKERS.get("skin")()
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


TrackerFactory = Callable[..., HandTracker]


def tracker_options(factory: Callable[..., object]) -> frozenset[str] | None:
    """The options (keyword arguments) a tracker factory takes; ``None``: any (``**options``)."""
    declared = getattr(factory, "accepted_options", None)
    if callable(declared):
        return frozenset(declared())
    params = inspect.signature(factory).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        return None
    keyword = (inspect.Parameter.KEYWORD_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    return frozenset(p.name for p in params if p.kind in keyword and p.name != "self")


class _AutoFactory:
    """``auto``: each option goes to the tracker(s) that take it (``max_side`` to both)."""

    def accepted_options(self) -> frozenset[str]:
        return _options_of("mediapipe") | _options_of("skin")

    def __call__(self, **options: Any) -> HandTracker:
        def only(name: str) -> dict[str, Any]:
            return {k: v for k, v in options.items() if k in _options_of(name)}

        return AutoTracker(
            HAND_TRACKERS.get("mediapipe")(**only("mediapipe")),
            HAND_TRACKERS.get("skin")(**only("skin")),
        )


def _check_factory(name: str, entry: object) -> TrackerFactory:
    if not callable(entry):
        raise ConfigError(
            f"hand tracker {name!r} is not callable (a {type(entry).__name__}); register a "
            "factory (options) -> HandTracker"
        )
    return entry


#: the hand trackers by name (``--hands``); packages add theirs through the
#: ``longvil.hand_trackers`` entry-point group — the target is a factory ``(**options) ->
#: HandTracker`` (docs/extending.md)
HAND_TRACKERS: Registry[TrackerFactory] = Registry(
    "hand tracker", "longvil.hand_trackers", check=_check_factory
)
HAND_TRACKERS.register("auto", _AutoFactory())
HAND_TRACKERS.register("mediapipe", "longvil.video.mediapipe_tracker:MediaPipeTracker")
HAND_TRACKERS.register("skin", "longvil.video.skin_tracker:SkinTracker")


def _options_of(name: str) -> frozenset[str]:
    return tracker_options(HAND_TRACKERS.get(name)) or frozenset()


def tracker_names() -> list[str]:
    """Every hand tracker's name, plug-ins included."""
    return HAND_TRACKERS.names()


def get_tracker(name: str = "auto", **options: Any) -> HandTracker:
    """The tracker called ``name`` (``auto``, ``mediapipe``, ``skin`` or a plug-in's) built with
    ``options``.

    Options a tracker does not take are a :class:`ConfigError`; for ``auto`` each option goes to
    the tracker(s) that take it (``max_side`` to both).  ``None`` values mean "default".
    """
    factory = HAND_TRACKERS.get(name)
    opts = {k: v for k, v in options.items() if v is not None}
    valid = tracker_options(factory)
    unknown = sorted(set(opts) - valid) if valid is not None else []
    if unknown:
        raise ConfigError(
            f"hand tracker {name!r} takes no option {', '.join(unknown)}; it takes "
            f"{', '.join(sorted(valid or ())) or 'none'}"
        )
    tracker = factory(**opts)
    problems = protocol_problems(tracker, HandTracker, ("track",), types_too=False)
    if problems or not isinstance(getattr(tracker, "name", None), str):
        why = "; ".join(problems) or "no name"
        raise ConfigError(f"hand tracker {name!r} made no HandTracker ({why})")
    return tracker


def _floats_json(a: NDArray[Any] | None, digits: int) -> list[float | None] | None:
    if a is None:
        return None
    return [None if math.isnan(v) else round(v, digits) for v in a.tolist()]


def _floats_from_json(v: list[float | None] | None) -> NDArray[Any] | None:
    if v is None:
        return None
    return np.array([math.nan if x is None else x for x in v], dtype=float)
