from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from longvil.agent.frames import open_frames
from tests.agent.support import VIDEO


class _Decoded:
    """The real video's frames, each decoded once per session."""

    def __init__(self, src: Any) -> None:
        self._src = src
        self._frames: dict[int, Any] = {}
        self.fps = float(src.fps)
        self.frame_count = int(src.frame_count)

    def read(self, index: int) -> Any:
        if index not in self._frames:
            self._frames[index] = self._src.read(index)
        return self._frames[index]


@pytest.fixture(scope="session")
def frames() -> Iterator[Any]:
    """The real sample video, opened once for the whole session."""
    if not VIDEO.is_file():
        pytest.skip("../shared sample video absent")
    src = open_frames(VIDEO)
    yield _Decoded(src)
    close = getattr(src, "close", None)
    if close is not None:
        close()


@pytest.fixture(autouse=True)
def _isolated_cache(
    tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No test reads or writes the user's ~/.cache/longvil."""
    monkeypatch.setenv("LONGVIL_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))


@pytest.fixture(scope="session")
def keyframe_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache folder holding the sample video's keyframes, extracted once per session with the
    default extractor (hand speed; needs :mod:`longvil.video`), its pictures in ``kf_out/``."""
    pytest.importorskip("longvil.video.keyframes")
    if not VIDEO.is_file():
        pytest.skip("../shared sample video absent")
    from longvil.agent.pipeline import Pipeline
    from longvil.config import PipelineConfig

    folder = tmp_path_factory.mktemp("keyframe-cache")
    pipe = Pipeline(PipelineConfig(cache_dir=folder))
    with open_frames(VIDEO) as reader:
        pipe.keyframes(VIDEO, reader, out_dir=folder / "kf_out")
    return folder
