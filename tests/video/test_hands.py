"""Tracker registry, MediaPipe tracker and the auto choice."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from longvil.errors import ConfigError
from longvil.video.hands import AutoTracker, HandTrack, HandTracker, HandTracks, get_tracker
from longvil.video.io import open_video
from longvil.video.keyframes import KeyframeParams, keyframes_from_tracks
from longvil.video.mediapipe_tracker import MediaPipeTracker
from longvil.video.skin_tracker import SkinTracker
from tests.video.conftest import SAMPLE_VIDEO, UPSTREAM_KEYFRAMES, requires_sample


def test_registry() -> None:
    assert isinstance(get_tracker("mediapipe"), MediaPipeTracker)
    assert isinstance(get_tracker("skin"), SkinTracker)
    auto = get_tracker()
    assert isinstance(auto, AutoTracker) and isinstance(auto, HandTracker)
    t = get_tracker("auto", max_side=480, detect_every=1)
    assert isinstance(t, AutoTracker)
    assert t.mediapipe.max_side == 480 and t.mediapipe.detect_every == 1  # type: ignore[attr-defined]
    assert t.skin.side == 320  # type: ignore[attr-defined]
    assert get_tracker("skin", max_side=160).side == 160  # type: ignore[attr-defined]


def test_unknown_tracker_lists_the_valid_ones() -> None:
    with pytest.raises(ConfigError, match="auto, mediapipe, skin"):
        get_tracker("openpose")


@pytest.mark.parametrize(
    "name, options, match",
    [
        ("skin", {"detect_every": 2}, "takes no option detect_every"),
        ("mediapipe", {"colour": "red"}, "takes no option colour"),
        ("mediapipe", {"model_complexity": 3}, "0 or 1"),
        ("mediapipe", {"min_detection_confidence": 1.5}, r"\[0, 1\]"),
        ("mediapipe", {"detect_every": 0}, "at least 1"),
        ("skin", {"max_side": 8}, "at least 32"),
    ],
)
def test_bad_tracker_options(name: str, options: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        get_tracker(name, **options)


def test_none_options_mean_default() -> None:
    t = get_tracker("mediapipe", max_side=None, detect_every=None)
    assert isinstance(t, MediaPipeTracker) and t.max_side is None and t.detect_every == 3


def test_mediapipe_sees_no_hand_in_a_handless_video(
    no_hand_video: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    with open_video(no_hand_video) as v:
        tracks = MediaPipeTracker().track(v)
    assert tracks.tracker == "mediapipe" and tracks.frame_count == 24
    assert set(tracks.hands) == {"Left", "Right"} and tracks.frames_with_hand == []
    assert all(np.isnan(h.positions).all() for h in tracks.hands.values())
    # MediaPipe's native log lines (TensorFlow Lite, absl) stay off the terminal
    err = capfd.readouterr().err
    assert "XNNPACK" not in err and "W0000" not in err and "absl" not in err


def test_auto_falls_back_to_the_skin_tracker_for_a_rendered_hand(blob_video: Path) -> None:
    with open_video(blob_video) as v:
        tracks = get_tracker("auto").track(v)
    assert tracks.tracker == "skin"
    assert "skin tracker" in tracks.details["auto"]
    assert len(tracks.frames_with_hand) == tracks.frame_count


def test_auto_with_no_hand_anywhere(no_hand_video: Path) -> None:
    with open_video(no_hand_video) as v:
        tracks = get_tracker("auto").track(v)
    assert tracks.frames_with_hand == [] and "neither" in tracks.details["auto"]


class _Fixed:
    """A tracker that returns prepared tracks (to test auto's decision rule alone)."""

    def __init__(self, name: str, detected: int, n: int = 100) -> None:
        self.name = name
        self.detected = detected
        self.n = n
        self.calls = 0

    def track(self, video: object, progress: bool = False) -> HandTracks:
        self.calls += 1
        p = np.full((self.n, 2), np.nan)
        p[: self.detected] = 1.0
        return HandTracks(
            self.name, 30.0, self.n, 64, 48, {"h": HandTrack("h", p)}, list(range(self.detected))
        )


@pytest.mark.parametrize(
    "mp_frames, skin_frames, winner, skin_runs",
    [
        (60, 95, "mediapipe", False),  # MediaPipe confident: the skin tracker never runs
        (10, 90, "skin", True),  # a rendered proxy: MediaPipe sees it sometimes, skin always
        (40, 50, "mediapipe", True),  # skin not clearly better: MediaPipe's landmarks stand
        (9, 90, "skin", True),
        (2, 1, "mediapipe", True),
    ],
)
def test_auto_decision_rule(mp_frames: int, skin_frames: int, winner: str, skin_runs: bool) -> None:
    mp, skin = _Fixed("mediapipe", mp_frames), _Fixed("skin", skin_frames)
    tracks = AutoTracker(mp, skin).track(None)  # type: ignore[arg-type]
    assert tracks.tracker == winner
    assert skin.calls == int(skin_runs)


def test_hand_tracks_json_roundtrip() -> None:
    p = np.array([[1.234, 5.0], [np.nan, np.nan], [3.0, 4.0]])
    t = HandTracks(
        "x",
        25.0,
        3,
        10,
        10,
        {"Left": HandTrack("Left", p, depth=np.array([0.1, np.nan, 0.2]))},
        [0, 2],
        {"a": 1},
    )
    back = HandTracks.from_json(t.to_json())
    assert back.frames_with_hand == [0, 2] and back.details == {"a": 1}
    assert np.allclose(back.hands["Left"].positions, np.round(p, 2), equal_nan=True)
    assert np.allclose(back.hands["Left"].depth, [0.1, np.nan, 0.2], equal_nan=True)  # type: ignore[arg-type]
    assert back.hands["Left"].confidence is None


@requires_sample
@pytest.mark.slow
@pytest.mark.parametrize("options", [{"detect_every": 1}, {"max_side": 480}])
def test_mediapipe_variants_on_the_sample(options: dict[str, int]) -> None:
    """Stock MediaPipe (palm detection on every frame) and a downscaled input give keyframes
    within the acceptance band too."""
    with open_video(SAMPLE_VIDEO) as v:
        tracks = MediaPipeTracker(**options).track(v)  # type: ignore[arg-type]
    res = keyframes_from_tracks(tracks, KeyframeParams(completion="none"))
    extra = [k for k in res.keyframes if min(abs(k - u) for u in UPSTREAM_KEYFRAMES) > 3]
    missed = [u for u in UPSTREAM_KEYFRAMES if min(abs(k - u) for k in res.keyframes) > 3]
    assert missed == [] and len(extra) <= 1


def test_mediapipe_drawing_helpers_still_load_on_demand() -> None:
    from longvil.video.mediapipe_tracker import import_mediapipe

    mp = import_mediapipe()
    assert callable(mp.solutions.drawing_utils.draw_landmarks)
    assert callable(mp.solutions.drawing_styles.get_default_hand_landmarks_style)
