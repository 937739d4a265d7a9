"""Fixtures for the video tests: the shared real sample and small generated videos."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from longvil.video.io import write_video
from tests.video.synthetic import Motion, Scene, standard_motion, write_scene

REPO = Path(__file__).resolve().parents[2]
SAMPLE_ID = "level2_6_blockmanipulation_5"
SAMPLE_VIDEO = (
    REPO.parent / "shared" / "longvilbench_sample" / "level2" / SAMPLE_ID / f"{SAMPLE_ID}_clean.mp4"
)
# The keyframes (before completion) the upstream LongVIL pipeline published for that video.
UPSTREAM_KEYFRAMES = [0, 43, 75, 138, 169, 225, 255, 311]

requires_sample = pytest.mark.skipif(
    not SAMPLE_VIDEO.is_file(), reason="../shared sample video absent"
)


@pytest.fixture(scope="session")
def motion() -> Motion:
    return standard_motion()


@pytest.fixture(scope="session")
def blob_video(tmp_path_factory: pytest.TempPathFactory, motion: Motion) -> Path:
    """A skin-coloured disc on a grey table moving between four interior dwells (640x360)."""
    return write_scene(tmp_path_factory.mktemp("blob") / "blob.mp4", Scene(), motion)


@pytest.fixture(scope="session")
def no_hand_video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A grey table with a blue block sliding across it: motion, but no hand."""
    frames = []
    for i in range(24):
        f = np.full((180, 320, 3), 120, dtype=np.uint8)
        f[80:110, 20 + 8 * i : 50 + 8 * i] = (40, 60, 200)
        frames.append(f)
    path = tmp_path_factory.mktemp("nohand") / "nohand.mp4"
    write_video(path, frames, 30.0)
    return path


@pytest.fixture(scope="session")
def one_frame_video(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("one") / "one.mp4"
    write_video(path, [np.full((90, 160, 3), 200, dtype=np.uint8)], 30.0)
    return path
