from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.agent.support import API_KEY, VIDEO


@pytest.fixture(scope="session")
def warm_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache folder holding the sample video's hand tracks (SeeDo) and LongVIL keyframes,
    computed once per session with the real trackers."""
    pytest.importorskip("longvil.video.keyframes")
    if not VIDEO.is_file():
        pytest.skip("../shared sample video absent")
    from longvil.agent.frames import open_frames
    from longvil.agent.pipeline import Pipeline
    from longvil.baselines.seedo import _hand_tracks
    from longvil.baselines.session import Session
    from longvil.config import PipelineConfig
    from longvil.vlm.scripted import ScriptedVLM

    folder = tmp_path_factory.mktemp("baseline-cache")
    config = PipelineConfig(cache_dir=folder)
    session = Session("seedo", config, VIDEO, ["x"], variant={}, options={}, vlm=ScriptedVLM([]))
    _hand_tracks(session)
    session.close()
    with open_frames(VIDEO) as reader:
        Pipeline(config).keyframes(VIDEO, reader)
    return folder


@pytest.fixture
def env(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, warm_cache: Path) -> Iterator[Path]:
    """A fake key, and a private cache that starts with the session's hand tracks/keyframes."""
    cache = tmp_path / "cache"
    cache.mkdir()
    shutil.copy(warm_cache / "cache.sqlite", cache / "cache.sqlite")
    monkeypatch.setenv("OPENAI_API_KEY", API_KEY)
    monkeypatch.setenv("LONGVIL_CACHE_DIR", str(cache))
    yield cache
