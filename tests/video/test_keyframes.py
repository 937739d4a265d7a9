"""Keyframe extraction and completion on hand tracks with known motion (no video decoding)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from longvil.errors import ConfigError
from longvil.video.hands import HandTrack, HandTracks, frames_with_any_hand
from longvil.video.keyframes import (
    KeyframeParams,
    complete_paper,
    complete_upstream,
    fill_gaps,
    hand_speed,
    keyframes_from_tracks,
    local_minima,
    nearest,
    separate,
)
from tests.video.synthetic import blob_motion, interior_dwells, standard_motion


def tracks_of(fps: float = 30.0, **hands: np.ndarray) -> HandTracks:
    n = len(next(iter(hands.values())))
    ht = {k: HandTrack(k, positions=np.asarray(v, dtype=float)) for k, v in hands.items()}
    return HandTracks("test", fps, n, 640, 360, ht, frames_with_any_hand(ht, n))


def test_speed_is_the_step_length_and_nan_where_a_hand_is_missing() -> None:
    p = np.array([[0, 0], [3, 4], [np.nan, np.nan], [6, 8], [6, 8]], dtype=float)
    v = hand_speed(p)
    assert v[0] == 5.0 and math.isnan(v[1]) and math.isnan(v[2]) and v[3] == 0.0
    assert len(hand_speed(p[:1])) == 0


def test_gaps_are_interpolated_and_held_at_the_ends() -> None:
    v = np.array([np.nan, 2.0, np.nan, np.nan, 8.0, np.nan])
    assert fill_gaps(v).tolist() == [2.0, 2.0, 4.0, 6.0, 8.0, 8.0]  # type: ignore[union-attr]
    assert fill_gaps(np.array([np.nan, np.nan])) is None


def test_minima_plateau_and_separation() -> None:
    assert local_minima(np.array([3, 1, 3, 2, 2, 2, 5, 0.5, 4.0])) == [1, 4, 7]
    assert separate([3, 10, 18, 19, 40], 15) == [3, 18, 40]
    assert separate([], 15) == []


def test_nearest_breaks_ties_towards_the_earlier_frame() -> None:
    c = np.array([10, 20, 30])
    assert (
        nearest(c, 15) == 10
        and nearest(c, 16) == 20
        and nearest(c, 0) == 10
        and nearest(c, 99) == 30
    )


def test_dwells_of_a_known_motion_are_the_keyframes() -> None:
    m = standard_motion()
    res = keyframes_from_tracks(tracks_of(Right=m.positions), KeyframeParams(completion="none"))
    n = len(m.positions)
    inner = [k for k in res.keyframes if k not in (0, n - 1)]
    assert len(inner) == len(interior_dwells(m))
    for k, (a, b) in zip(inner, interior_dwells(m), strict=True):
        assert abs(k - (a + b) // 2) <= 1
    assert res.keyframes[0] == 0 and res.keyframes[-1] == n - 1
    assert res.final == res.keyframes and res.added == []


def test_parameters_are_in_seconds_so_frame_rate_does_not_matter() -> None:
    m = standard_motion()
    t30 = np.arange(len(m.positions)) / 30.0
    t60 = np.arange(2 * len(m.positions) - 1) / 60.0
    p60 = np.stack([np.interp(t60, t30, m.positions[:, k]) for k in (0, 1)], axis=1)
    k30 = keyframes_from_tracks(tracks_of(30.0, Left=m.positions)).keyframes
    k60 = keyframes_from_tracks(tracks_of(60.0, Left=p60)).keyframes
    assert len(k30) == len(k60)
    assert all(abs(a / 30 - b / 60) <= 1.5 / 30 for a, b in zip(k30, k60, strict=True))


def test_union_of_both_hands_with_minimum_separation_per_hand() -> None:
    a = blob_motion([(0, 0), (100, 0), (200, 0)], [20, 20], [3, 30, 3])
    b = blob_motion([(0, 0), (0, 100), (0, 200), (0, 300)], [12, 12, 12], [3, 5, 5, 3])
    n = min(len(a.positions), len(b.positions))
    res = keyframes_from_tracks(
        tracks_of(Left=a.positions[:n], Right=b.positions[:n]), KeyframeParams(completion="none")
    )
    assert set(res.minima) == {"Left", "Right"}
    for mins in res.minima.values():
        assert all(j - i >= 15 for i, j in itertools.pairwise(mins))
    assert set(res.keyframes) == {0, n - 1} | set(res.minima["Left"]) | set(res.minima["Right"])


def test_no_hand_gives_first_and_last_frame_with_a_warning() -> None:
    p = np.full((50, 2), np.nan)
    res = keyframes_from_tracks(tracks_of(Left=p, Right=p))
    assert res.keyframes == [0, 49] and res.final == [0, 49] and res.added == []
    assert res.frames_with_hand == [] and res.warnings and "no hand" in res.warnings[0]


@pytest.mark.parametrize("n, expected", [(1, [0]), (2, [0, 1]), (3, [0, 2])])
def test_very_short_tracks(n: int, expected: list[int]) -> None:
    res = keyframes_from_tracks(tracks_of(Left=np.zeros((n, 2))))
    assert res.keyframes == expected


def test_paper_completion_adds_the_hand_frames_nearest_the_thirds() -> None:
    # keyframes 0 and 300, hand seen on 40..59 and 230..250 only
    hand = list(range(40, 60)) + list(range(230, 251))
    assert complete_paper([0, 300], hand, 100) == [59, 230]  # thirds at 100 and 200
    assert complete_paper([0, 300], list(range(301)), 100) == [100, 200]
    assert complete_paper([0, 100, 200], list(range(201)), 100) == []  # gaps of exactly Δ: none
    assert complete_paper([0, 101], list(range(102)), 100) == [33, 67]
    assert complete_paper([0, 300], [], 100) == []


def test_delta_defaults_by_condition_and_units() -> None:
    assert KeyframeParams().delta_for(30) == 100
    assert KeyframeParams(condition="complex").delta_for(30) == 50
    assert KeyframeParams().delta_for(60) == 200
    assert KeyframeParams(delta_s=2.0).delta_for(30) == 60
    assert KeyframeParams(delta_frames=70).delta_for(60) == 70


def test_completion_is_recorded_and_respects_condition() -> None:
    m = blob_motion([(0, 0), (300, 0), (0, 200)], [30, 30], [3, 80, 3])  # one dwell, long gaps
    clean = keyframes_from_tracks(tracks_of(Left=m.positions))
    complex_ = keyframes_from_tracks(
        tracks_of(Left=m.positions), KeyframeParams(condition="complex")
    )
    assert clean.keyframes == complex_.keyframes
    gaps = np.diff(clean.keyframes)
    assert gaps.max() <= 100 and clean.added == []  # clean: no gap above 100 frames
    assert complex_.delta_frames == 50 and len(complex_.added) == 2 * int((gaps > 50).sum())
    assert set(complex_.final) == set(complex_.keyframes) | set(complex_.added)
    assert (
        keyframes_from_tracks(
            tracks_of(Left=m.positions), KeyframeParams(completion="none")
        ).delta_frames
        is None
    )


def test_upstream_completion_uses_median_gap_and_inside_candidates() -> None:
    kf = [0, 20, 40, 60, 200]  # median gap 20: 140 > 36 and > 100
    assert complete_upstream(kf, list(range(201)), 1.8, 100) == [106, 153]
    assert complete_upstream(kf, [5, 250], 1.8, 100) == []  # no hand frame strictly inside
    assert complete_upstream([0], [0], 1.8, 100) == []
    # gap 50 > 1.8 x median(10, 10, 50) = 18
    assert complete_upstream([0, 10, 20, 70], list(range(71)), 1.8, 100) == [36, 53]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"completion": "sometimes"},
        {"condition": "dusk"},
        {"delta_frames": 0},
        {"delta_s": -1.0},
        {"delta_s": 1.0, "delta_frames": 30},
        {"smoothing_sigma_s": float("nan")},
        {"min_separation_s": -0.1},
    ],
)
def test_bad_parameters_are_config_errors(kwargs: dict[str, object]) -> None:
    with pytest.raises(ConfigError):
        keyframes_from_tracks(tracks_of(Left=np.zeros((5, 2))), KeyframeParams(**kwargs))  # type: ignore[arg-type]


def test_result_json_has_the_contract_fields() -> None:
    m = standard_motion()
    res = keyframes_from_tracks(tracks_of(Left=m.positions), KeyframeParams(condition="complex"))
    doc = res.to_json()
    for key in (
        "fps",
        "frame_count",
        "keyframes",
        "completed_keyframes",
        "frames_with_hand",
        "tracks",
    ):
        assert key in doc
    assert doc["completed_keyframes"] == res.final and doc["completion"]["added"] == res.added
    back = HandTracks.from_json(doc["tracks"])
    assert np.allclose(back.hands["Left"].positions, np.round(m.positions, 2), equal_nan=True)


@st.composite
def random_tracks(draw: st.DrawFn) -> HandTracks:
    n = draw(st.integers(1, 240))
    hands = {}
    for label in draw(
        st.lists(st.sampled_from(["Left", "Right"]), min_size=1, max_size=2, unique=True)
    ):
        steps = draw(st.lists(st.floats(-30, 30), min_size=2 * n, max_size=2 * n))
        p = np.cumsum(np.asarray(steps).reshape(n, 2), axis=0)
        missing = draw(st.lists(st.integers(0, n - 1), max_size=n))
        p[missing] = np.nan
        hands[label] = p
    fps = draw(st.sampled_from([15.0, 24.0, 30.0, 60.0]))
    return tracks_of(fps, **hands)


@settings(max_examples=150, deadline=None)
@given(
    tracks=random_tracks(),
    completion=st.sampled_from(["paper", "upstream", "none"]),
    cond=st.sampled_from(["clean", "complex"]),
)
def test_keyframe_invariants(tracks: HandTracks, completion: str, cond: str) -> None:
    res = keyframes_from_tracks(tracks, KeyframeParams(completion=completion, condition=cond))
    n = tracks.frame_count
    assert res.keyframes == sorted(set(res.keyframes))
    assert res.keyframes[0] == 0 and res.keyframes[-1] == n - 1
    assert all(0 <= k < n for k in res.final)
    assert res.final == sorted(set(res.keyframes) | set(res.added))
    assert not set(res.added) & set(res.keyframes)
    assert set(res.added) <= set(res.frames_with_hand)
    assert len(res.added) <= 2 * max(len(res.keyframes) - 1, 0)
    gap = KeyframeParams().separation_frames(tracks.fps)
    for mins in res.minima.values():
        assert all(j - i >= gap for i, j in itertools.pairwise(mins))
    if completion == "none":
        assert res.added == [] and res.final == res.keyframes


@settings(max_examples=200, deadline=None)
@given(
    values=st.lists(st.floats(0, 100, allow_nan=False), min_size=2, max_size=120),
    sigma=st.sampled_from([0.7, 2.5, 5.0, 10.0, 25.0]),
)
def test_smoothing_equals_scipy_gaussian_filter(values: list[float], sigma: float) -> None:
    from scipy.ndimage import gaussian_filter1d

    from longvil.video.keyframes import smooth

    expected = gaussian_filter1d(np.asarray(values), sigma, mode="reflect")
    assert np.allclose(smooth(np.asarray(values), sigma), expected, atol=1e-9)


@settings(max_examples=300, deadline=None)
@given(values=st.lists(st.integers(0, 6), max_size=60))  # small integers: many plateaus
def test_local_minima_equal_scipy_find_peaks(values: list[int]) -> None:
    from scipy.signal import find_peaks

    x = np.asarray(values, dtype=float)
    expected = find_peaks(-x)[0].tolist() if len(x) else []
    assert local_minima(x) == expected
