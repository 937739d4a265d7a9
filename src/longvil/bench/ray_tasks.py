"""What a Ray worker runs for ``--executor ray``, and how its files travel back to the driver.

A worker never writes into the driver's folders: it runs a sample the way the local runner does
(:func:`~longvil.bench.runner.run_sample`: staging folder, ``failure.json`` on failure) inside a
private scratch folder, and returns the published folder's files as bytes, with the cache
entries the sample used (:func:`~longvil.vlm.cache.journal`).  The driver publishes them
(:mod:`longvil.bench.ray_executor`).  Its input is the video's path when the driver's file is
visible to the worker (same size and same first MiB), else its bytes: a worker that cannot see
the file says so (:attr:`SampleReply.need_bytes`) and the driver sends the bytes instead.

Paths of the worker's scratch folder that the method writes into text files (the video's path,
the prediction folder's) are mapped back to the driver's paths (:func:`driver_paths`), so a
sample run remotely writes the bytes a local run writes.

This module imports no Ray: it is plain functions that Ray ships to its workers.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import os
import re
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from longvil.bench.dataset import BenchSample
from longvil.bench.runner import run_sample
from longvil.bench.sample_types import SampleFn, SampleOutcome
from longvil.bench.synth.generate import render_job
from longvil.bench.synth.jobs import RenderJob, VideoSummary
from longvil.vlm.cache import CacheEntry, journal

#: Bytes of a video's beginning compared to decide that a worker sees the driver's file.
HEAD_BYTES = 1 << 20
#: Files whose text may hold a scratch path to map back (results, plans, traces, reports).
TEXT_SUFFIXES = frozenset({".json", ".py", ".html", ".md", ".txt", ".csv", ".svg"})
#: A path written as-is by JSON, Python and HTML alike (no escaping could differ).
_PLAIN_PATH = re.compile(r"[A-Za-z0-9_./+:,@~= -]+")


@dataclass(frozen=True)
class VideoInput:
    """A sample's video as the worker gets it: the driver's path and what identifies the file,
    and its bytes when the path is not to be used."""

    path: str
    size: int
    head_sha256: str
    data: bytes | None = None

    @classmethod
    def of(cls, path: Path, with_bytes: bool) -> VideoInput:
        with path.open("rb") as f:
            head = f.read(HEAD_BYTES)
        size = path.stat().st_size
        data = path.read_bytes() if with_bytes else None
        return cls(str(path), size, hashlib.sha256(head).hexdigest(), data)

    def visible(self) -> bool:
        """Is the driver's file, unchanged, at the same path here?"""
        p = Path(self.path)
        try:
            if not p.is_file() or p.stat().st_size != self.size:
                return False
            with p.open("rb") as f:
                return hashlib.sha256(f.read(HEAD_BYTES)).hexdigest() == self.head_sha256
        except OSError:
            return False


@dataclass
class SampleReply:
    """What a worker returns for one sample."""

    need_bytes: bool = False
    outcome: SampleOutcome | None = None
    files: dict[str, bytes] = field(default_factory=dict)  # relative path → bytes
    cache: list[CacheEntry] = field(default_factory=list)
    scratch_pred: str = ""  # the prediction folder the worker ran in
    local_video: str = ""  # where the worker read the video
    used_driver_cache: bool = False
    node: str = ""


def input_path(driver_path: str) -> Path:
    """Where a worker keeps a video it was sent: one fixed place per driver path, so that what
    its cache remembers about the video names the same path on every run."""
    digest = hashlib.sha256(driver_path.encode("utf-8")).hexdigest()[:16]
    return Path(tempfile.gettempdir()) / "longvil-ray-inputs" / digest / Path(driver_path).name


@contextlib.contextmanager
def _cache_dir(directory: str | None) -> Iterator[bool]:
    """Use the driver's cache folder for the block when there is one and it is visible here."""
    if not directory or not Path(directory).is_dir():
        yield False
        return
    before = os.environ.get("LONGVIL_CACHE_DIR")
    os.environ["LONGVIL_CACHE_DIR"] = directory
    try:
        yield True
    finally:
        if before is None:
            os.environ.pop("LONGVIL_CACHE_DIR", None)
        else:
            os.environ["LONGVIL_CACHE_DIR"] = before


def read_tree(root: Path) -> dict[str, bytes]:
    """Every file under ``root`` by its relative path."""
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and not p.is_symlink()
    }


def run_sample_task(
    fn: SampleFn, sample: BenchSample, video: VideoInput, cache_dir: str | None, node: str = ""
) -> SampleReply:
    """Run one sample in a scratch folder of this worker; return its files and cache entries."""
    if video.data is None and not video.visible():
        return SampleReply(need_bytes=True, node=node)
    scratch = Path(tempfile.mkdtemp(prefix="longvil-ray-"))
    local = Path(video.path)
    try:
        if video.data is not None:
            from longvil.io_utils import atomic_write_bytes

            local = input_path(video.path)
            atomic_write_bytes(local, video.data)
        pred = scratch / "pred"
        pred.mkdir()
        here = dataclasses.replace(sample, video=local)
        with _cache_dir(cache_dir if video.data is None else None) as shared, journal() as used:
            outcome = run_sample(fn, here, pred)
        return SampleReply(
            outcome=outcome,
            files=read_tree(pred / sample.key),
            cache=list(used),
            scratch_pred=str(pred),
            local_video=str(local),
            used_driver_cache=shared,
            node=node,
        )
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
        if video.data is not None:
            with contextlib.suppress(OSError):
                local.unlink()


def driver_paths(mapping: Sequence[tuple[str, str]]) -> list[tuple[bytes, bytes]]:
    """The (worker path → driver path) replacements that are safe to make byte-wise: both plain
    (written alike by JSON, Python and HTML) and different."""
    return [
        (a.encode(), b.encode())
        for a, b in mapping
        if a != b and _PLAIN_PATH.fullmatch(a) and _PLAIN_PATH.fullmatch(b)
    ]


def map_paths(name: str, data: bytes, replacements: Sequence[tuple[bytes, bytes]]) -> bytes:
    """``data`` of the file ``name`` with the worker's paths replaced by the driver's."""
    if Path(name).suffix.lower() not in TEXT_SUFFIXES:
        return data
    for a, b in replacements:
        data = data.replace(a, b)
    return data


def map_value(value: Any, replacements: Sequence[tuple[bytes, bytes]]) -> Any:
    """A cache value (JSON) with the worker's paths replaced by the driver's."""
    import json

    if not replacements:
        return value
    text = json.dumps(value, ensure_ascii=False).encode("utf-8")
    for a, b in replacements:
        text = text.replace(a, b)
    return json.loads(text)


@dataclass
class RenderReply:
    videos: list[VideoSummary]
    files: dict[str, bytes]  # relative to the benchmark root


def render_task(job: RenderJob) -> RenderReply:
    """Render one synth job into a scratch root here; return its files."""
    scratch = Path(tempfile.mkdtemp(prefix="longvil-ray-render-"))
    try:
        videos = render_job((str(scratch), *job[1:]))
        for v in videos:
            v.path = Path(v.path).relative_to(scratch).as_posix()
        return RenderReply(videos, read_tree(scratch))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
