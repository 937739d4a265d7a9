"""SeeDo's keyframes against an independent reference (SciPy's filter and peak finder), and the
hand policies."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from longvil.baselines.seedo_keyframes import choose_hand, seedo_keyframes
from longvil.errors import ConfigError
from longvil.video.hands import HandTrack, HandTracks


def tracks_of(hands: dict[str, np.ndarray], n: int) -> HandTracks:
    made = {k: HandTrack(k, p) for k, p in hands.items()}
    seen = sorted({i for h in made.values() for i in h.detected_frames()})
    return HandTracks("test", 30.0, n, 640, 360, made, seen)


def reference(positions: np.ndarray, sigma: float, gap: int) -> list[int]:
    """SeeDo's selection written with SciPy: interpolate the speed, gaussian_filter, find_peaks
    of the negated curve, greedy gap, frame 0 first."""
    from scipy.ndimage import gaussian_filter1d
    from scipy.signal import find_peaks

    speed = np.linalg.norm(positions[1:] - positions[:-1], axis=1)
    ok = ~np.isnan(speed)
    x = np.arange(len(speed))
    speed[~ok] = np.interp(x[~ok], x[ok], speed[ok])
    valleys, _ = find_peaks(-gaussian_filter1d(speed, sigma, mode="reflect"))
    kept: list[int] = []
    for v in valleys:
        if not kept or v - kept[-1] >= gap:
            kept.append(int(v))
    return [0, *kept]


def wander(n: int, seed: int, holes: float) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    pos = np.stack([200 + 80 * np.sin(t / 9.0) + rng.normal(0, 3, n),
                    150 + 50 * np.cos(t / 13.0) + rng.normal(0, 3, n)], axis=1)  # fmt: skip
    pos[rng.random(n) < holes] = np.nan
    pos[0] = pos[1] = (200.0, 150.0)  # keep a defined speed at the start
    return pos


@settings(max_examples=40, deadline=None)
@given(st.integers(60, 400), st.integers(0, 10_000), st.floats(0.0, 0.4),
       st.sampled_from([2.0, 5.0, 8.0]), st.sampled_from([5, 15, 26]))  # fmt: skip
def test_matches_the_scipy_reference(
    n: int, seed: int, holes: float, sigma: float, gap: int
) -> None:
    pos = wander(n, seed, holes)
    kf = seedo_keyframes(tracks_of({"Left": pos}, n), "most-visible", sigma, gap)
    assert kf.keyframes == reference(pos, sigma, gap)
    assert kf.hand == "Left"


def test_only_frame_0_without_a_hand() -> None:
    n = 50
    empty = np.full((n, 2), math.nan)
    kf = seedo_keyframes(tracks_of({"Right": empty}, n))
    assert kf.keyframes == [0] and kf.hand is None and "no hand" in kf.notes[0]


def test_hand_policies() -> None:
    n = 120
    busy = wander(n, 1, 0.0)  # the working hand: wide motion, seen in 90 frames
    busy[90:] = np.nan
    idle = np.full((n, 2), 300.0) + np.random.default_rng(0).normal(0, 1, (n, 2))
    idle[110:] = np.nan  # the resting hand: seen longer (110 frames), hardly moving
    tracks = tracks_of({"Left": busy, "Right": idle}, n)
    assert choose_hand(tracks, "most-visible")[0] == "Right"
    # the original's vote: most frames (Right), widest speed range and widest position range
    # (both Left): the working hand wins two of three
    assert choose_hand(tracks, "vote")[0] == "Left"
    assert choose_hand(tracks, "right")[0] == "Right"
    assert choose_hand(tracks, "left")[0] == "Left"
    label, notes = choose_hand(tracks_of({"Left": busy}, n), "right")
    assert label is None and "right hand was never detected" in notes[0]
    assert seedo_keyframes(tracks_of({"Left": busy}, n), "right").keyframes == [0]
    with pytest.raises(ConfigError, match="unknown hand policy"):
        choose_hand(tracks, "both")


def test_most_visible_prefers_the_hand_seen_longest() -> None:
    n = 90
    a = wander(n, 2, 0.0)
    b = wander(n, 3, 0.0)
    b[:60] = np.nan
    tracks = tracks_of({"Left": b, "Right": a}, n)
    assert choose_hand(tracks, "most-visible")[0] == "Right"
    assert seedo_keyframes(tracks).keyframes == reference(a, 5.0, 15)
