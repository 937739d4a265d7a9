"""LongVILBench loader.

Published layout: ``ROOT/level{1,2,3}/<id>/<id>.json`` with the videos beside each file; a flat
``ROOT/<id>/<id>.json`` is accepted too.  One :class:`BenchSample` per (id, condition) for every
condition (``clean``, ``complex``) whose video path the file gives; a file that names no video at
all is one ``clean`` sample (scoring never needs the video).  A video that is named but absent is
tolerated with a warning — the shared sample has no complex video.

The task file itself (:class:`TaskSample`, :func:`load_task`) is :mod:`longvil.tasks`; it is
re-exported here.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from longvil.errors import DatasetError
from longvil.tasks import (
    MAX_ID_BYTES,
    Position,
    TaskSample,
    id_problem,
    load_task,
    read_task_json,
    validate_task,
)

#: The Hugging Face Hub dataset repository of LongVILBench (``bench download``, ``hf://``).
DEFAULT_REPO = "cq838/LongVILBench"

__all__ = [
    "CONDITIONS",
    "MAX_ID_BYTES",
    "BenchSample",
    "Condition",
    "Position",
    "TaskSample",
    "find_task_files",
    "id_problem",
    "iter_levels",
    "load_benchmark",
    "load_task",
    "read_task_json",
    "samples_of",
    "validate_task",
]

log = logging.getLogger(__name__)

Condition = Literal["clean", "complex"]
CONDITIONS: tuple[Condition, ...] = ("clean", "complex")


@dataclass(frozen=True)
class BenchSample:
    """One (task, condition) pair."""

    task: TaskSample
    condition: Condition
    video: Path | None
    json_path: Path

    @property
    def id(self) -> str:
        return self.task.id

    @property
    def key(self) -> str:
        """``<id>_<condition>``: the prediction folder name."""
        return f"{self.task.id}_{self.condition}"

    @property
    def level(self) -> int:
        return self.task.level

    @property
    def has_video(self) -> bool:
        return self.video is not None and self.video.is_file()


def samples_of(task: TaskSample, json_path: Path) -> list[BenchSample]:
    """The (task, condition) samples of one task file."""
    out: list[BenchSample] = []
    for cond in CONDITIONS:
        rel = getattr(task, cond)
        if rel is None:
            continue
        video = (json_path.parent / rel).resolve()
        if not video.is_file():
            log.warning("%s: %s video %s is missing", task.id, cond, video)
        out.append(BenchSample(task, cond, video, json_path))
    if not out:
        out.append(BenchSample(task, "clean", None, json_path))
    return out


def find_task_files(root: str | Path) -> list[Path]:
    """Task files under ``root`` in the published (``level*/<id>/<id>.json``) or flat layout."""
    root = Path(root)
    if not root.exists():
        raise DatasetError(root, "no such directory")
    if root.is_file():
        return [root]
    found: list[Path] = []
    for d in sorted(p for p in root.iterdir() if p.is_dir()):
        own = d / f"{d.name}.json"
        if own.is_file():
            found.append(own)
            continue
        for sub in sorted(p for p in d.iterdir() if p.is_dir()):
            f = sub / f"{sub.name}.json"
            if f.is_file():
                found.append(f)
    return found


def load_benchmark(
    root: str | Path,
    conditions: Iterable[str] = CONDITIONS,
    levels: Sequence[int] | None = None,
    limit: int | None = None,
) -> list[BenchSample]:
    """All samples under ``root``, filtered by condition and level, sorted by (level, id, condition).

    ``limit`` keeps the first N tasks (each with all its requested conditions).
    """
    files = find_task_files(root)
    if not files:
        raise DatasetError(root, "no task files (expected ROOT/level*/<id>/<id>.json)")
    wanted = set(conditions)
    unknown = wanted - set(CONDITIONS)
    if unknown:
        raise DatasetError(root, f"unknown condition {sorted(unknown)[0]!r} (clean, complex)")
    tasks = [(load_task(f), f) for f in files]
    tasks.sort(key=lambda t: (t[0].level, _natural_key(t[0].id)))
    if levels is not None:
        tasks = [t for t in tasks if t[0].level in set(levels)]
    ids = [t[0].id for t in tasks]
    dupes = {i for i in ids if ids.count(i) > 1}
    if dupes:
        raise DatasetError(root, f"duplicate task id {sorted(dupes)[0]!r}")
    out: list[BenchSample] = []
    n_tasks = 0
    for task, f in tasks:
        chosen = [s for s in samples_of(task, f) if s.condition in wanted]
        if not chosen:
            continue
        if limit is not None and n_tasks >= limit:
            break
        n_tasks += 1
        out.extend(chosen)
    return out


def _natural_key(text: str) -> list[Any]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", text)]


def iter_levels(samples: Iterable[BenchSample]) -> Iterator[int]:
    yield from sorted({s.level for s in samples})
