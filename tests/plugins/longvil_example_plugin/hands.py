"""A hand tracker (``longvil.hand_trackers``): a factory ``(**options) -> HandTracker`` — here
the class itself, whose keyword arguments are its options.  The "hand" is the centroid of the
darkest pixels of each (downscaled) frame, found where they are dark enough."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from longvil.video.hands import HandTrack, HandTracks, frames_with_any_hand
from longvil.video.io import VideoReader


class DarkestBlobTracker:
    name = "example-tracker"

    def __init__(self, *, max_side: int | None = None, darkest_fraction: float = 0.01) -> None:
        self.step = max(1, (max_side or 640) // 160)
        self.darkest_fraction = darkest_fraction

    def track(self, video: VideoReader, progress: bool = False) -> HandTracks:
        positions: list[tuple[float, float]] = []
        for frame in video:
            grey = np.asarray(frame, dtype=np.float32)[:: self.step, :: self.step].mean(axis=2)
            cut = float(np.quantile(grey, self.darkest_fraction))
            ys, xs = np.nonzero(grey <= cut)
            if cut > 200 or len(xs) == 0:  # nothing dark: no hand in this frame
                positions.append((math.nan, math.nan))
            else:
                positions.append((float(xs.mean()) * self.step, float(ys.mean()) * self.step))
        n = len(positions)
        hand = HandTrack("dark", np.array(positions, dtype=float).reshape(-1, 2))
        hands = {"dark": hand}
        details: dict[str, Any] = {"darkest_fraction": self.darkest_fraction}
        return HandTracks(
            tracker=self.name, fps=video.fps, frame_count=n, width=video.width,
            height=video.height, hands=hands, frames_with_hand=frames_with_any_hand(hands, n),
            details=details,
        )  # fmt: skip
