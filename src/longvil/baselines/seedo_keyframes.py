"""Keyframes as SeeDo selects them: the speed minima of **one** hand.

1. hand tracks (MediaPipe in the original; here ``--hands``, default ``auto`` = MediaPipe with
   the skin tracker only where MediaPipe finds no hand): a hand's position is the mean of its
   landmarks;
2. one hand is chosen (:data:`HAND_POLICIES`; default ``most-visible``);
3. its speed ``||p[t+1] - p[t]||``, undefined where either frame lacks the hand, filled by linear
   interpolation (constant beyond the ends);
4. Gaussian smoothing with σ in **frames** (5, as the original — not seconds);
5. every local minimum, then a greedy minimum gap (15 frames): a minimum is kept when it lies at
   least that far after the last kept one;
6. frame 0 is prepended (it is the frame the object list is asked on); the last frame is not
   appended.

The numerical steps are the ones LongVIL's own keyframes use (:mod:`longvil.video.keyframes`);
only the hand choice, the units and the end frames differ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from longvil.errors import ConfigError
from longvil.video.hands import HandTrack, HandTracks
from longvil.video.keyframes import fill_gaps, hand_speed, local_minima, separate, smooth

#: ``most-visible``: the hand detected in the most frames (default); ``vote``: the original's
#: rule — one vote each for the most detected frames, the widest speed range and the widest
#: position range; ``right`` / ``left``: that hand only (MediaPipe's handedness labels).
HAND_POLICIES = ("most-visible", "vote", "right", "left")


@dataclass
class SeeDoKeyframes:
    keyframes: list[int]  # frame 0, then the kept minima
    hand: str | None
    minima: list[int] = field(default_factory=list)  # every local minimum, before the gap rule
    speed_raw: NDArray[Any] = field(default_factory=lambda: np.zeros(0))
    speed_smooth: NDArray[Any] = field(default_factory=lambda: np.zeros(0))
    notes: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {
            "keyframes": self.keyframes,
            "hand": self.hand,
            "all_minima": self.minima,
            "notes": self.notes,
        }


def _range(values: NDArray[Any]) -> float:
    finite = values[np.isfinite(values)]
    return float(finite.max() - finite.min()) if finite.size else -math.inf


def choose_hand(tracks: HandTracks, policy: str) -> tuple[str | None, list[str]]:
    """The label of the hand to follow under ``policy`` (``None``: no usable hand) and notes."""
    if policy not in HAND_POLICIES:
        raise ConfigError(f"unknown hand policy {policy!r} (valid: {', '.join(HAND_POLICIES)})")
    seen = {k: h for k, h in tracks.hands.items() if h.detected.any()}
    if policy in ("right", "left"):
        label = next((k for k in tracks.hands if k.lower() == policy), None)
        if label is None or label not in seen:
            found = ", ".join(f"{k} ({int(h.detected.sum())} frames)" for k, h in seen.items())
            return None, [
                f"the {policy} hand was never detected (tracker {tracks.tracker}; "
                f"found: {found or 'no hand'}); only frame 0 is a keyframe"
            ]
        return label, []
    if not seen:
        return None, [f"no hand detected (tracker {tracks.tracker}); only frame 0 is a keyframe"]
    if len(seen) == 1 or policy == "most-visible":
        return max(seen, key=lambda k: (int(seen[k].detected.sum()), k)), []
    votes = dict.fromkeys(seen, 0)

    def winner(score: dict[str, float]) -> str:
        return max(score, key=lambda k: (score[k], k))

    votes[winner({k: float(h.detected.sum()) for k, h in seen.items()})] += 1
    votes[winner({k: _range(hand_speed(h.positions)) for k, h in seen.items()})] += 1
    votes[winner({k: _range(h.positions) for k, h in seen.items()})] += 1
    return winner({k: float(v) for k, v in votes.items()}), []


def seedo_keyframes(
    tracks: HandTracks,
    policy: str = "most-visible",
    sigma_frames: float = 5.0,
    min_gap_frames: int = 15,
) -> SeeDoKeyframes:
    """SeeDo's keyframes from hand tracks (see the module docstring)."""
    if not (math.isfinite(sigma_frames) and sigma_frames >= 0):
        raise ConfigError(f"the smoothing sigma must be >= 0 frames, not {sigma_frames}")
    if min_gap_frames < 0:
        raise ConfigError(f"the minimum gap must be >= 0 frames, not {min_gap_frames}")
    label, notes = choose_hand(tracks, policy)
    n = int(tracks.frame_count)
    if label is None:
        return SeeDoKeyframes([0], None, notes=notes)
    hand: HandTrack = tracks.hands[label]
    raw = hand_speed(hand.positions[:n])
    filled = fill_gaps(raw)
    if filled is None:
        notes.append(f"the {label} hand was never tracked in two adjacent frames")
        return SeeDoKeyframes([0], label, speed_raw=raw, notes=notes)
    sm = smooth(filled, sigma_frames)
    minima = local_minima(sm)
    kept = [m for m in separate(minima, int(min_gap_frames)) if m != 0]
    return SeeDoKeyframes([0, *kept], label, minima, raw, sm, notes)
