"""Reading and writing videos.

:func:`open_video` opens an mp4 / avi / mov / webm file (decoded by OpenCV's FFmpeg backend) or a
folder of numbered frames (``0000.jpg``, ``0001.jpg``, ... — the layout the upstream LongVIL code
writes) and returns a :class:`VideoReader`: frame rate, frame count, size, random access by index
and sequential iteration, always as RGB ``uint8`` arrays of shape ``(H, W, 3)``.

Anything that is not a readable video — a missing path, an empty file, a text file that merely
ends in ``.mp4``, a truncated container — is a :class:`~longvil.errors.VideoError` with one line
naming the file and the reason.  FFmpeg's own log is silenced (``OPENCV_FFMPEG_LOGLEVEL``) so that
line is all a user sees.

:func:`write_video` encodes H.264 mp4 (yuv420p, playable everywhere) with the ffmpeg binary that
the ``imageio-ffmpeg`` wheel ships, writing to a temporary file that is renamed into place.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import re
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

# FFmpeg prints its own complaints ("moov atom not found", ...) to stderr unless told otherwise;
# OpenCV reads this variable when it opens its first capture.  A user's own setting wins.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")

import cv2
import numpy as np
from numpy.typing import NDArray

from longvil.errors import VideoError

log = logging.getLogger(__name__)

Frame = NDArray[np.uint8]  # RGB (H, W, 3)

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".webm", ".mkv", ".m4v")
FRAME_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")
DEFAULT_FPS = 30.0
# Reading forward by decoding is cheaper than a seek (which decodes from the previous keyframe
# anyway) for short hops; beyond this many frames a seek is used.
_FORWARD_READ_LIMIT = 64
_NUMBERED = re.compile(r"\d+")


class VideoReader(ABC):
    """A decoded video: metadata, random access and iteration, frames as RGB ``uint8``.

    ``frame_count`` is the container's count when it can be trusted; a full iteration corrects it
    to the number of frames actually decoded.  Do not interleave :meth:`read` with an iteration
    that is still running: both share one decoder.
    """

    path: Path
    fps: float
    frame_count: int
    width: int
    height: int

    def __init__(self, path: Path, fps: float, frame_count: int, width: int, height: int) -> None:
        self.path = path
        self.fps = fps
        self.frame_count = frame_count
        self.width = width
        self.height = height

    @abstractmethod
    def read(self, index: int) -> Frame:
        """Frame ``index`` (0-based) as RGB ``uint8`` ``(H, W, 3)``; out of range is a VideoError."""

    @abstractmethod
    def __iter__(self) -> Iterator[Frame]:
        """Every frame in order, from the first."""

    def every(
        self, step: int, shrink: Callable[[Frame], Frame] | None = None
    ) -> Iterator[tuple[int, Frame]]:
        """``(index, frame)`` of every ``step``-th frame from the first, in order (a file reader
        skips the others without converting them).  ``shrink``, a resize that treats the three
        channels alike, is applied to each frame — by a file reader before its conversion to
        RGB, so that converts only the smaller picture."""
        for i, frame in enumerate(self):
            if i % step == 0:
                yield i, frame if shrink is None else shrink(frame)

    def frames(self, indices: Sequence[int]) -> list[Frame]:
        """The frames at ``indices``, in the order asked; decoded in ascending order, once each."""
        wanted = [self._check_index(i) for i in indices]
        got = {i: self.read(i) for i in sorted(set(wanted))}
        return [got[i] for i in wanted]

    def close(self) -> None:  # noqa: B027  (subclasses with resources override it)
        """Release the decoder; the reader is unusable afterwards."""

    @property
    def duration_s(self) -> float:
        return self.frame_count / self.fps if self.fps > 0 else 0.0

    def __len__(self) -> int:
        return self.frame_count

    def __enter__(self) -> VideoReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}({str(self.path)!r}, {self.width}x{self.height}, "
            f"{self.fps:g} fps, {self.frame_count} frames)"
        )

    def _check_index(self, index: int) -> int:
        try:
            i = int(index)
        except (TypeError, ValueError):
            raise VideoError(
                f"{self.path}: frame index must be an integer, not {index!r}"
            ) from None
        if i != index or not 0 <= i < self.frame_count:
            raise VideoError(
                f"{self.path}: frame {index} is out of range (the video has frames 0..{self.frame_count - 1})"
            )
        return i


class _CaptureReader(VideoReader):
    """A video file decoded by OpenCV's FFmpeg backend."""

    def __init__(self, path: Path, container: str) -> None:
        cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
        if not cap.isOpened():
            cap.release()
            raise VideoError(f"{path}: cannot be decoded as a video (damaged or unsupported file)")
        ok, bgr = cap.read()
        if not ok or bgr is None:
            cap.release()
            raise VideoError(f"{path}: the video holds no decodable frame")
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        if not math.isfinite(fps) or fps <= 0 or fps > 1000:
            log.warning(
                "%s: the container gives no usable frame rate; assuming %g fps", path, DEFAULT_FPS
            )
            fps = DEFAULT_FPS
        count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        # MP4/MOV and AVI store the number of frames; Matroska/WebM do not, and OpenCV's estimate
        # from the duration can be off by a few frames -- count them there (a decode-only pass).
        if count <= 0 or container == "matroska":
            count = _count_frames(path)
        height, width = bgr.shape[:2]
        super().__init__(path, fps, max(count, 1), int(width), int(height))
        self._cap: cv2.VideoCapture | None = cap
        self._next = 1  # index of the frame the next cap.read() returns
        self._last: tuple[int, Frame] | None = (0, _to_rgb(bgr))

    def read(self, index: int) -> Frame:
        i = self._check_index(index)
        if self._last is not None and self._last[0] == i:
            return self._last[1]
        if not self._next <= i <= self._next + _FORWARD_READ_LIMIT:
            self._seek(i)
        cap = self._require_open()
        while self._next < i:
            if not cap.grab():
                raise self._short(i)
            self._next += 1
        ok, bgr = cap.read()
        if not ok or bgr is None:
            raise self._short(i)
        self._next = i + 1
        rgb = _to_rgb(bgr)
        self._last = (i, rgb)
        return rgb

    def __iter__(self) -> Iterator[Frame]:
        i = 0
        if self._last is not None and self._last[0] == 0 and self._next == 1:
            yield self._last[1]
            i = 1
        else:
            self._seek(0)
        cap = self._require_open()
        while True:
            ok, bgr = cap.read()
            if not ok or bgr is None:
                break
            self._next = i + 1
            rgb = _to_rgb(bgr)
            self._last = (i, rgb)
            yield rgb
            i += 1
        if i != self.frame_count:
            log.debug(
                "%s: decoded %d frames, the container said %d", self.path, i, self.frame_count
            )
            self.frame_count = max(i, 1)

    def every(
        self, step: int, shrink: Callable[[Frame], Frame] | None = None
    ) -> Iterator[tuple[int, Frame]]:
        step = max(1, int(step))
        i = 0
        if self._last is not None and self._last[0] == 0 and self._next == 1:
            first = self._last[1]
            yield 0, first if shrink is None else shrink(first)
            i = 1
        else:
            self._seek(0)
        cap = self._require_open()
        while True:
            if i % step:
                if not cap.grab():  # decoded, but neither converted nor copied
                    break
                self._next = i + 1
                i += 1
                continue
            ok, bgr = cap.read()
            if not ok or bgr is None:
                break
            self._next = i + 1
            if shrink is None:
                rgb = _to_rgb(bgr)
                self._last = (i, rgb)
            else:  # (channel-wise resize and channel swap commute)
                rgb = _to_rgb(shrink(np.asarray(bgr, dtype=np.uint8)))
                self._last = None
            yield i, rgb
            i += 1
        if i != self.frame_count:
            log.debug(
                "%s: decoded %d frames, the container said %d", self.path, i, self.frame_count
            )
            self.frame_count = max(i, 1)

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None
        self._last = None

    def _require_open(self) -> cv2.VideoCapture:
        if self._cap is None:
            raise VideoError(f"{self.path}: the video is closed")
        return self._cap

    def _seek(self, index: int) -> None:
        cap = self._require_open()
        if index == 0:
            # Re-opening is the one seek every FFmpeg build gets exactly right.
            cap.release()
            cap = cv2.VideoCapture(str(self.path), cv2.CAP_FFMPEG)
            if not cap.isOpened():
                raise VideoError(f"{self.path}: cannot be re-opened")
            self._cap = cap
        else:
            cap.set(cv2.CAP_PROP_POS_FRAMES, index)
        self._next = index

    def _short(self, index: int) -> VideoError:
        return VideoError(
            f"{self.path}: frame {index} cannot be decoded (truncated or damaged video)"
        )


def _count_frames(path: Path) -> int:
    cap = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    n = 0
    try:
        while cap.grab():
            n += 1
    finally:
        cap.release()
    return n


class _FolderReader(VideoReader):
    """A folder of numbered frames (``0000.jpg``, ``0001.jpg``, ...), in numeric order."""

    def __init__(self, path: Path, fps: float | None) -> None:
        numbered: dict[int, Path] = {}
        for p in path.iterdir():
            if p.suffix.lower() in FRAME_SUFFIXES and _NUMBERED.fullmatch(p.stem) and p.is_file():
                n = int(p.stem)
                if n in numbered:
                    raise VideoError(
                        f"{path}: two frames are numbered {n} ({numbered[n].name}, {p.name})"
                    )
                numbered[n] = p
        if not numbered:
            raise VideoError(
                f"{path}: the folder holds no numbered frames (0000.jpg, 0001.jpg, ...), so it is not a video"
            )
        self._files = [numbered[n] for n in sorted(numbered)]
        first = self._load(0)
        h, w = first.shape[:2]
        if fps is None:
            log.info(
                "%s: a folder of frames carries no frame rate; assuming %g fps", path, DEFAULT_FPS
            )
        super().__init__(path, float(fps or DEFAULT_FPS), len(self._files), int(w), int(h))
        self._last: tuple[int, Frame] | None = (0, first)

    def read(self, index: int) -> Frame:
        i = self._check_index(index)
        if self._last is not None and self._last[0] == i:
            return self._last[1]
        rgb = self._load(i)
        self._last = (i, rgb)
        return rgb

    def __iter__(self) -> Iterator[Frame]:
        for i in range(len(self._files)):
            yield self.read(i)

    def close(self) -> None:
        self._last = None

    def _load(self, i: int) -> Frame:
        p = self._files[i]
        bgr = cv2.imread(str(p), cv2.IMREAD_COLOR)
        if bgr is None:
            raise VideoError(f"{p}: cannot be decoded as an image")
        if i > 0 and (bgr.shape[1], bgr.shape[0]) != (self.width, self.height):
            raise VideoError(
                f"{p}: frame is {bgr.shape[1]}x{bgr.shape[0]}, the first frame is {self.width}x{self.height}"
            )
        return _to_rgb(bgr)


class TappedVideo(VideoReader):
    """A reader that hands every frame of an iteration to ``on_frame(index, frame)`` as well.

    It lets one decoding pass feed a tracker and, say, a thumbnail store.  Closing it leaves the
    wrapped reader open (its owner closes that).
    """

    def __init__(self, inner: VideoReader, on_frame: Callable[[int, Frame], None]) -> None:
        super().__init__(inner.path, inner.fps, inner.frame_count, inner.width, inner.height)
        self.inner = inner
        self._on_frame = on_frame

    def read(self, index: int) -> Frame:
        return self.inner.read(index)

    def frames(self, indices: Sequence[int]) -> list[Frame]:
        return self.inner.frames(indices)

    def __iter__(self) -> Iterator[Frame]:
        for i, frame in enumerate(self.inner):
            self._on_frame(i, frame)
            yield frame
        self.frame_count = self.inner.frame_count


def _sniff_container(head: bytes) -> str | None:
    """The container family of a file from its first bytes, or None when it is not a video."""
    if len(head) >= 12 and head[4:8] in (
        b"ftyp",
        b"moov",
        b"mdat",
        b"free",
        b"wide",
        b"skip",
        b"pnot",
    ):
        return "mp4"
    if head[:4] == b"RIFF" and head[8:12] == b"AVI ":
        return "avi"
    if head[:4] == b"\x1a\x45\xdf\xa3":
        return "matroska"
    if head[:4] in (b"\x00\x00\x01\xba", b"\x00\x00\x01\xb3"):
        return "mpeg"
    if head[:1] == b"\x47" and len(head) > 188 and head[188:189] == b"\x47":
        return "mpegts"
    if head[:3] == b"FLV":
        return "flv"
    if head[:4] == b"OggS":
        return "ogg"
    if head[:6] in (b"GIF87a", b"GIF89a"):
        return "gif"
    return None


def _looks_like_image(head: bytes) -> bool:
    return head[:3] == b"\xff\xd8\xff" or head[:8] == b"\x89PNG\r\n\x1a\n" or head[:2] == b"BM"


def open_video(path: str | Path, fps: float | None = None) -> VideoReader:
    """Open a video file or a folder of numbered frames.

    ``fps`` overrides the frame rate (a folder of frames has none of its own; 30 is assumed).
    Raises :class:`VideoError` — one line naming the path — when it is missing, empty or not a video.
    """
    p = Path(path)
    if fps is not None and not (math.isfinite(fps) and fps > 0):
        raise VideoError(f"{p}: frame rate must be a positive number, not {fps!r}")
    if not p.exists():
        raise VideoError(f"{p}: no such file or folder")
    if p.is_dir():
        return _FolderReader(p, fps)
    if not p.is_file():
        raise VideoError(f"{p}: not a regular file")
    try:
        size = p.stat().st_size
        with p.open("rb") as f:
            head = f.read(512)
    except OSError as exc:
        raise VideoError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    if size == 0:
        raise VideoError(f"{p}: empty file (0 bytes), not a video")
    container = _sniff_container(head)
    if container is None:
        if _looks_like_image(head):
            raise VideoError(f"{p}: a single image, not a video (give a folder of numbered frames)")
        raise VideoError(
            f"{p}: not a video (its content is no mp4, avi, mov, webm or other known container)"
        )
    reader = _CaptureReader(p, container)
    if fps is not None:
        reader.fps = float(fps)
    return reader


def resize_max_side(frame: Frame, max_side: int | None, fast: bool = False) -> Frame:
    """``frame`` scaled down so its longer side is at most ``max_side`` — by area averaging, or
    with ``fast`` by bilinear interpolation (six times cheaper; fine for thumbnails)."""
    if not max_side:
        return frame
    h, w = frame.shape[:2]
    longest = max(h, w)
    if longest <= max_side:
        return frame
    s = max_side / longest
    size = (max(1, round(w * s)), max(1, round(h * s)))
    how = cv2.INTER_LINEAR if fast else cv2.INTER_AREA
    return np.asarray(cv2.resize(frame, size, interpolation=how), dtype=np.uint8)


def write_video(path: str | Path, frames: Iterable[Frame], fps: float) -> None:
    """Encode RGB ``uint8`` frames as H.264 mp4 (yuv420p), atomically.

    Odd widths or heights are padded by one black pixel (yuv420p needs even sizes).
    Gray ``(H, W)`` frames are accepted.  An empty ``frames`` is a VideoError.
    """
    import imageio_ffmpeg

    out = Path(path)
    if not (math.isfinite(fps) and fps > 0):
        raise VideoError(f"{out}: frame rate must be a positive number, not {fps!r}")
    it = iter(frames)
    first = next(it, None)
    if first is None:
        raise VideoError(f"{out}: no frames to write")
    first = _as_rgb(first)
    h, w = first.shape[:2]
    size = (w + w % 2, h + h % 2)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.{os.getpid()}.tmp{out.suffix or '.mp4'}")
    writer = imageio_ffmpeg.write_frames(
        str(tmp),
        size,
        fps=float(fps),
        codec="libx264",
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",
        quality=None,
        macro_block_size=1,
        ffmpeg_log_level="error",
        output_params=["-crf", "18", "-preset", "veryfast", "-movflags", "+faststart"],
    )
    try:
        writer.send(None)
        for n, frame in enumerate(_chain(first, it)):
            rgb = _as_rgb(frame)
            if rgb.shape[:2] != (h, w):
                raise VideoError(
                    f"{out}: frame {n} is {rgb.shape[1]}x{rgb.shape[0]}, frame 0 is {w}x{h}"
                )
            if size != (w, h):
                rgb = np.pad(rgb, ((0, size[1] - h), (0, size[0] - w), (0, 0)))
            writer.send(np.ascontiguousarray(rgb))
        writer.close()
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(Exception):
            writer.close()
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _to_rgb(bgr: Any) -> Frame:
    return np.asarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)


def _chain(first: Frame, rest: Iterator[Frame]) -> Iterator[Frame]:
    yield first
    yield from rest


def _as_rgb(frame: Frame) -> Frame:
    a = np.asarray(frame)
    if a.ndim == 2:
        a = np.repeat(a[:, :, None], 3, axis=2)
    if a.ndim != 3 or a.shape[2] != 3:
        raise VideoError(f"frames must be RGB (H, W, 3) or gray (H, W) arrays, not shape {a.shape}")
    if a.dtype != np.uint8:
        raise VideoError(f"frames must be uint8, not {a.dtype}")
    return a
