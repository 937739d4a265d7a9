from __future__ import annotations

from collections.abc import Iterator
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
