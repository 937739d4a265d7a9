"""The skin-colour tracker on generated videos whose hand motion and dwell frames are known."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from longvil.video.hands import HandTracks
from longvil.video.io import open_video
from longvil.video.keyframes import KeyframeParams, keyframes_from_tracks
from longvil.video.skin_tracker import SkinTracker
from tests.video.conftest import SAMPLE_VIDEO, UPSTREAM_KEYFRAMES, requires_sample
from tests.video.synthetic import Motion, Scene, interior_dwells, standard_motion, write_scene

SCENES = {
    # the acceptance case: a skin-coloured blob moving and dwelling on a plain table
    "plain": Scene(),
    # dark skin on a white table among red, green and orange objects, with a forearm
    "dark-skin-arm": Scene(
        background="white",
        arm=True,
        arm_entry_x=0.6,
        colour=(141, 85, 36),
        radius=16,
        noise=3,
        seed=3,
        distractors=[
            (100, 300, 18, (200, 40, 40)),
            (500, 80, 20, (40, 160, 60)),
            (560, 300, 16, (230, 150, 30)),
        ],
    ),
    # "complex": a wood table as skin-coloured as the hand, bluish light that dims by 35%,
    # sensor noise, a forearm from the far side
    "wood-cast-dimming": Scene(
        background="wood", arm=True, cast=(0.85, 0.95, 1.1), brightness=(1.1, 0.7), noise=4, seed=1
    ),
    # warm light that brightens, and a slowly drifting camera over the wood table
    "wood-drift": Scene(
        background="wood",
        arm=True,
        arm_entry_x=0.4,
        cast=(1.1, 0.95, 0.8),
        brightness=(0.8, 1.05),
        noise=5,
        seed=2,
        drift=(0.12, 0.05),
    ),
}


class _Scenes:
    """Each scene rendered, encoded, decoded and tracked once, when a test first asks for it."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.motion = standard_motion()
        self._tracks: dict[str, HandTracks] = {}

    def tracks(self, name: str) -> HandTracks:
        if name not in self._tracks:
            path = write_scene(self.root / f"{name}.mp4", SCENES[name], self.motion)
            with open_video(path) as v:
                self._tracks[name] = SkinTracker().track(v)
        return self._tracks[name]


@pytest.fixture(scope="module")
def scenes(tmp_path_factory: pytest.TempPathFactory) -> _Scenes:
    return _Scenes(tmp_path_factory.mktemp("scenes"))


@pytest.mark.parametrize("name", list(SCENES))
def test_skin_tracker_finds_the_dwell_frames(scenes: _Scenes, name: str) -> None:
    tracks, motion = scenes.tracks(name), scenes.motion
    assert tracks.tracker == "skin" and set(tracks.hands) == {"hand"}
    assert len(tracks.frames_with_hand) >= 0.95 * tracks.frame_count
    res = keyframes_from_tracks(tracks, KeyframeParams(completion="none"))
    inner = [k for k in res.keyframes if k not in (0, tracks.frame_count - 1)]
    dwells = interior_dwells(motion)
    # every dwell found within ±2 frames of its middle, and nothing else
    assert len(inner) == len(dwells), (inner, dwells)
    for k, (a, b) in zip(inner, dwells, strict=True):
        assert abs(k - (a + b) // 2) <= 2, (k, a, b)


@pytest.mark.parametrize("name", ["plain", "dark-skin-arm", "wood-cast-dimming"])
def test_position_is_the_hand_not_the_forearm(scenes: _Scenes, name: str) -> None:
    tracks, motion = scenes.tracks(name), scenes.motion
    p = tracks.hands["hand"].positions
    radius = SCENES[name].radius
    errors = [
        np.hypot(*(p[i] - motion.positions[i]))
        for a, b in interior_dwells(motion)
        for i in range(a, b + 1)
    ]
    # within one hand radius of the true hand centre on every dwell frame (the forearm is long)
    assert np.nanmax(errors) < radius, np.nanmax(errors)


def test_no_skin_no_hand(no_hand_video: Path) -> None:
    with open_video(no_hand_video) as v:
        tracks = SkinTracker().track(v)
    assert tracks.frames_with_hand == []


def test_one_frame(one_frame_video: Path, tmp_path: Path) -> None:
    with open_video(one_frame_video) as v:
        tracks = SkinTracker().track(v)
    assert tracks.frame_count == 1 and tracks.frames_with_hand == []


def test_a_short_video_still_finds_the_hand(tmp_path: Path) -> None:
    m = standard_motion()
    short = Motion(m.positions[:6], [])
    path = write_scene(tmp_path / "short.mp4", Scene(), short)
    with open_video(path) as v:
        tracks = SkinTracker().track(v)
    assert tracks.frames_with_hand == list(range(6))
    assert np.nanmax(np.hypot(*(tracks.hands["hand"].positions - short.positions).T)) < 3.0


@requires_sample
def test_skin_tracker_on_the_real_recording() -> None:
    """Not the acceptance tracker for real video (MediaPipe is), but it should agree closely."""
    with open_video(SAMPLE_VIDEO) as v:
        tracks = SkinTracker().track(v)
    assert tracks.details["arm_enters_from"] == "top"
    res = keyframes_from_tracks(tracks, KeyframeParams(completion="none"))
    assert len(res.keyframes) == len(UPSTREAM_KEYFRAMES)
    assert all(abs(a - b) <= 3 for a, b in zip(res.keyframes, UPSTREAM_KEYFRAMES, strict=True))
