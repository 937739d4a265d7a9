"""The pipeline's view of a video: frames by index and a keyframe selection.

Keyframe extraction is one injectable step: a :data:`KeyframeExtractor` takes the video path and
the parameters and returns :class:`Keyframes`.  The default, :func:`extract_with_hands`, is the
hand-speed method of :mod:`longvil.video.keyframes`; :func:`given_keyframes` uses frame numbers
the caller supplies (``--keyframes``: a list, or a ``keyframes.json`` written before).

Frame access itself (:class:`FrameSource`, :func:`open_frames`, :func:`video_fingerprint`) is the
harness's, :mod:`longvil.harness.frames`, re-exported here.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal, Protocol

from pydantic import BaseModel, Field

from longvil.errors import ConfigError
from longvil.harness.frames import FrameSource as FrameSource
from longvil.harness.frames import file_sha256 as file_sha256
from longvil.harness.frames import open_frames as open_frames
from longvil.harness.frames import video_fingerprint as video_fingerprint
from longvil.jsonio import JsonInputError, read_json
from longvil.video.keyframes import KeyframeParams, extract_keyframes, write_keyframe_outputs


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
    ``out_dir``, also its ``keyframes.json``, speed plot and contact sheet.  Reading the video
    needs the ``video`` extra; without it the error names it."""
    params = KeyframeParams(
        completion="paper" if completion else "none",
        delta_frames=delta_frames,
        condition=condition,
    )
    result = extract_keyframes(str(video), hands=hands, params=params, progress=progress)
    if out_dir is not None:
        with open_frames(video) as reader:
            write_keyframe_outputs(result, reader, out_dir)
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
        data = read_json(path)
    except OSError as exc:
        raise ConfigError(f"--keyframes {text}: cannot read ({exc.strerror or exc})") from None
    except JsonInputError as exc:
        raise ConfigError(f"--keyframes {text}: not JSON ({exc.reason})") from None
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
