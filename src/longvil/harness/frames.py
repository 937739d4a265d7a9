"""Frame access for every method: a video's frames by index, shared between threads, and what
identifies the video and its object list in a trace.

:func:`open_frames` opens a video with :func:`longvil.video.io.open_video` (which needs the
``video`` extra: without it the error names the extra); :class:`SharedFrames` is the thread-safe,
caching view the roles read; :func:`video_fingerprint` is ``trace.json``'s ``video_sha256``;
:func:`check_objects` the one check of an object list.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from longvil.domain import canonical_name
from longvil.errors import ConfigError, VideoError
from longvil.extras import missing_extra

if TYPE_CHECKING:
    from longvil.video.io import VideoReader


@runtime_checkable
class FrameSource(Protocol):
    """Random access to a video's RGB frames (``longvil.video.io.VideoReader`` is one)."""

    @property
    def fps(self) -> float: ...

    @property
    def frame_count(self) -> int: ...

    def read(self, index: int) -> npt.NDArray[np.uint8]: ...


def open_frames(video: Path) -> VideoReader:
    """Open a video (a file, or a folder of frames) for random frame access."""
    if not video.exists():
        raise VideoError(f"{video}: no such video file")
    try:  # OpenCV is the ``video`` extra
        from longvil.video.io import open_video
    except ImportError as exc:
        err = missing_extra(exc, "reading a video")
        if err is None:
            raise
        raise err from None
    return open_video(str(video))


class SharedFrames:
    """A thread-safe, caching view of a frame source (roles read frames concurrently)."""

    def __init__(self, inner: Any, capacity: int = 64) -> None:
        self._inner = inner
        self._lock = threading.Lock()
        self._cache: OrderedDict[int, npt.NDArray[np.uint8]] = OrderedDict()
        self._capacity = capacity

    @property
    def fps(self) -> float:
        return float(self._inner.fps)

    @property
    def frame_count(self) -> int:
        return int(self._inner.frame_count)

    def read(self, index: int) -> npt.NDArray[np.uint8]:
        with self._lock:
            if index in self._cache:
                self._cache.move_to_end(index)
                return self._cache[index]
            frame = np.asarray(self._inner.read(int(index)), dtype=np.uint8)
            self._cache[index] = frame
            if len(self._cache) > self._capacity:
                self._cache.popitem(last=False)
            return frame

    def prefetch(self, indices: Sequence[int]) -> None:
        """Decode ``indices`` in increasing order (a forward pass, not a seek per frame)."""
        wanted = sorted({int(i) for i in indices})
        self._capacity = max(self._capacity, len(wanted) + 16)
        for i in wanted:
            self.read(i)

    def close(self) -> None:
        """Close the source underneath, when it can be closed."""
        close = getattr(self._inner, "close", None)
        if callable(close):
            close()


def video_fingerprint(path: Path) -> str:
    """SHA-256 of a video file, or of a folder of frames (names and contents)."""
    if path.is_dir():
        h = hashlib.sha256()
        for f in sorted(p for p in path.iterdir() if p.is_file()):
            h.update(f.name.encode("utf-8") + b"\0" + file_sha256(f).encode("ascii"))
        return h.hexdigest()
    return file_sha256(path)


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    try:
        with path.open("rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
    except OSError as exc:
        raise VideoError(f"{path}: cannot read ({exc.strerror or exc})") from None
    return h.hexdigest()


def check_objects(objects: Sequence[str]) -> tuple[str, ...]:
    """The object list, stripped; an empty list or a name given twice is a :class:`ConfigError`."""
    names = [str(o).strip() for o in objects if str(o).strip()]
    if not names:
        raise ConfigError('the object list is empty (give --objects "a,b,c" or --task SAMPLE.json)')
    seen: dict[str, str] = {}
    for n in names:
        key = canonical_name(n)
        if key in seen:
            raise ConfigError(f"object {n!r} is listed twice")
        seen[key] = n
    return tuple(names)
