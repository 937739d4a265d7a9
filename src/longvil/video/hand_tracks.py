"""Hand tracks, the value every hand tracker returns: :class:`HandTrack` (one hand over a
video), :class:`HandTracks` (all hands, as one tracker saw them) and the :class:`HandTracker`
protocol.  The trackers (:mod:`longvil.video.mediapipe_tracker`, :mod:`longvil.video.skin_tracker`)
and the choice between them (:mod:`longvil.video.hands`) all build on this module."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from longvil.video.io import VideoReader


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


def _floats_json(a: NDArray[Any] | None, digits: int) -> list[float | None] | None:
    if a is None:
        return None
    return [None if math.isnan(v) else round(v, digits) for v in a.tolist()]


def _floats_from_json(v: list[float | None] | None) -> NDArray[Any] | None:
    if v is None:
        return None
    return np.array([math.nan if x is None else x for x in v], dtype=float)
