"""The pipeline's view of a video: frames by index and a keyframe selection.

Keyframe extraction is one injectable step: a :data:`KeyframeExtractor` takes the video path and
the parameters and returns :class:`Keyframes`.  The default, :func:`extract_with_hands`, is the
hand-speed method of :mod:`longvil.video.keyframes`; :func:`given_keyframes` uses frame numbers
the caller supplies (``--keyframes``: a list, or a ``keyframes.json`` written before).

:class:`FrameSource` is what the roles read pixels from; :func:`open_frames` opens one with
:func:`longvil.video.io.open_video`.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, Field

from longvil.errors import ConfigError, VideoError


@runtime_checkable
class FrameSource(Protocol):
    """Random access to a video's RGB frames (``longvil.video.io.VideoReader`` is one)."""

    @property
    def fps(self) -> float: ...

    @property
    def frame_count(self) -> int: ...

    def read(self, index: int) -> npt.NDArray[np.uint8]: ...


class Keyframes(BaseModel):
    """A keyframe selection: ``initial`` (speed minima), ``added`` (completion), ``final`` (sorted union)."""

    fps: float
    frame_count: int
    initial: list[int]
    added: list[int] = Field(default_factory=list)
    final: list[int]
    completion: str = "none"
    source: str = "given"
    params: dict[str, Any] = Field(default_factory=dict)


class KeyframeOrigin(BaseModel):
    """Where a run's keyframes came from (``trace.json``'s ``keyframes``): ``given`` by the
    caller, ``backend`` — the planning backend's SelectKeyframes (``by``: e.g.
    ``vision:hand-track``) — or ``hands``, the hand-speed extractor (``by``: ``hands:auto``, ...;
    ``cached`` when the request cache held them)."""

    source: Literal["given", "backend", "hands"]
    by: str
    initial: int
    final: int
    cached: bool = False


class KeyframeExtractor(Protocol):
    """``(video, completion, condition, delta_frames, hands, out_dir, progress) -> Keyframes``.

    ``out_dir``, when given, is a folder the extractor may write its pictures into (speed plot,
    contact sheet); ``progress`` asks for a progress bar on stderr."""

    def __call__(
        self,
        video: Path,
        completion: bool,
        condition: str,
        delta_frames: int | None,
        hands: str,
        out_dir: Path | None = None,
        progress: bool = False,
    ) -> Keyframes: ...


def condition_of(video: Path) -> str:
    """``clean`` or ``complex`` from a LongVILBench file name (``..._complex.mp4``), else ``clean``."""
    return "complex" if re.search(r"[_-]complex$", video.stem) else "clean"


def extract_with_hands(
    video: Path,
    completion: bool,
    condition: str,
    delta_frames: int | None,
    hands: str,
    out_dir: Path | None = None,
    progress: bool = False,
) -> Keyframes:
    """Keyframes from hand speed (:func:`longvil.video.keyframes.extract_keyframes`); with
    ``out_dir``, also its ``keyframes.json``, speed plot and contact sheet."""
    try:
        kf = importlib.import_module("longvil.video.keyframes")
    except ImportError as exc:
        raise ConfigError(
            f"keyframe extraction is not available ({exc}); give the keyframes with --keyframes"
        ) from None
    params = kf.KeyframeParams(
        completion="paper" if completion else "none",
        delta_frames=delta_frames,
        condition=condition,
    )
    result = kf.extract_keyframes(str(video), hands=hands, params=params, progress=progress)
    if out_dir is not None:
        io = importlib.import_module("longvil.video.io")
        with io.open_video(str(video)) as reader:
            kf.write_keyframe_outputs(result, reader, out_dir)
    return Keyframes(
        fps=float(result.fps),
        frame_count=int(result.frame_count),
        initial=[int(k) for k in result.keyframes],
        added=[int(k) for k in result.added],
        final=[int(k) for k in result.final],
        completion="paper" if completion else "none",
        source=f"hands:{hands}",
        params={"condition": condition, "delta_frames": delta_frames},
    )


def given_keyframes(
    frames: Sequence[int], fps: float, frame_count: int, source: str = "given"
) -> Keyframes:
    """Keyframes supplied by the caller (validated against the video's length)."""
    ks = sorted({int(f) for f in frames})
    bad = [k for k in ks if k < 0 or k >= frame_count]
    if bad:
        raise ConfigError(f"keyframe {bad[0]} is outside the video (0..{frame_count - 1})")
    if not ks:
        raise ConfigError("no keyframes given")
    return Keyframes(fps=fps, frame_count=frame_count, initial=ks, final=ks, source=source)


def read_keyframes_arg(text: str) -> tuple[list[int], list[int] | None]:
    """``--keyframes``: ``"0,43,75"`` or a JSON file (a list, or an object with ``keyframes``
    and ``final``/``added``).  Returns (initial, final or ``None``)."""
    if re.fullmatch(r"\s*\d+(\s*,\s*\d+)*\s*", text):
        return [int(t) for t in text.split(",")], None
    path = Path(text)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"--keyframes {text}: cannot read ({exc.strerror or exc})") from None
    except ValueError:
        raise ConfigError(f"--keyframes {text}: not JSON") from None
    if isinstance(data, list):
        return [int(x) for x in data], None
    if isinstance(data, dict):
        initial = data.get("keyframes", data.get("initial"))
        final = data.get("final", data.get("completed_keyframes"))
        added = data.get("added")
        if added is None and isinstance(data.get("completion"), dict):
            added = data["completion"].get("added")
        if final is None and isinstance(added, list) and isinstance(initial, list):
            final = sorted({*initial, *added})
        if isinstance(initial, list):
            return [int(x) for x in initial], (
                [int(x) for x in final] if isinstance(final, list) else None
            )
    raise ConfigError(f"--keyframes {text}: expected a list of frame numbers or a keyframes.json")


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


def open_frames(video: Path) -> Any:
    """Open a video for random frame access (:func:`longvil.video.io.open_video`)."""
    if not video.exists():
        raise VideoError(f"{video}: no such video file")
    try:
        io = importlib.import_module("longvil.video.io")
    except ImportError:
        return _Cv2Frames(video)
    return io.open_video(str(video))


class _Cv2Frames:
    """A minimal OpenCV reader, used only where :mod:`longvil.video.io` is not installed."""

    def __init__(self, path: Path) -> None:
        import cv2

        self._cv2 = cv2
        self._cap = cv2.VideoCapture(str(path))
        if not self._cap.isOpened():
            raise VideoError(f"{path}: not a readable video")
        self._fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 30.0)
        self._count = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        if self._count <= 0:
            raise VideoError(f"{path}: the video has no frames")
        self._path = path
        self._next = 0  # the frame the next read() returns without seeking

    @property
    def fps(self) -> float:
        return self._fps

    @property
    def frame_count(self) -> int:
        return self._count

    def read(self, index: int) -> npt.NDArray[np.uint8]:
        if not 0 <= index < self._count:
            raise VideoError(f"{self._path}: frame {index} is outside 0..{self._count - 1}")
        if not self._next <= index <= self._next + 90:  # decoding forward beats seeking
            self._cap.set(self._cv2.CAP_PROP_POS_FRAMES, index)
            self._next = index
        while self._next < index:
            self._cap.grab()
            self._next += 1
        ok, bgr = self._cap.read()
        self._next = index + 1
        if not ok or bgr is None:
            raise VideoError(f"{self._path}: cannot decode frame {index}")
        return np.ascontiguousarray(bgr[:, :, ::-1])

    def close(self) -> None:
        self._cap.release()

    def __enter__(self) -> _Cv2Frames:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
