"""What keyframe extraction is asked and what it answers: :class:`KeyframeParams` and
:class:`KeyframeResult` (the algorithm is :mod:`longvil.video.keyframes`; its pictures
:mod:`longvil.video.plots`, which reads these without importing the algorithm)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from numpy.typing import NDArray

from longvil.errors import ConfigError
from longvil.video.hand_tracks import HandTracks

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
