"""LongVILBench loader.

Published layout: ``ROOT/level{1,2,3}/<id>/<id>.json`` with the videos beside each file; a flat
``ROOT/<id>/<id>.json`` is accepted too.  One :class:`BenchSample` per (id, condition) for every
condition (``clean``, ``complex``) whose video path the file gives; a file that names no video at
all is one ``clean`` sample (scoring never needs the video).  A video that is named but absent is
tolerated with a warning — the shared sample has no complex video.
"""

from __future__ import annotations

import logging
import re
import unicodedata
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator

from longvil.errors import DatasetError
from longvil.jsonio import JsonInputError, read_json

log = logging.getLogger(__name__)

Condition = Literal["clean", "complex"]
CONDITIONS: tuple[Condition, ...] = ("clean", "complex")


#: The longest sample id: ``<id>_complex`` must stay a valid folder name (255 bytes) with room.
MAX_ID_BYTES = 200


def id_problem(text: str) -> str | None:
    """Why ``text`` cannot name a prediction folder (``PRED/<id>_<condition>/``), or ``None``.

    An id becomes one path component under ``PRED``: no separator, no ``..``, not absolute, no
    control characters, not empty, at most :data:`MAX_ID_BYTES` bytes of UTF-8.
    """
    if not text.strip():
        return "is empty"
    bad = next((c for c in text if unicodedata.category(c) in ("Cc", "Cf", "Zl", "Zp")), None)
    if bad is not None:
        return f"holds a control character (U+{ord(bad):04X})"
    if "/" in text or "\\" in text:
        return "holds a path separator"
    if ".." in text:
        return "holds '..'"
    if text == ".":
        return "is '.'"
    if len(text.encode("utf-8")) > MAX_ID_BYTES:
        return f"is longer than {MAX_ID_BYTES} bytes"
    return None


class Position(BaseModel):
    model_config = ConfigDict(extra="allow", allow_inf_nan=False)

    x: float
    y: float
    z: float = 0.0


class TaskSample(BaseModel):
    """One task file, in the published format (unknown extra fields are kept)."""

    model_config = ConfigDict(extra="allow", populate_by_name=True, allow_inf_nan=False)

    id: str
    object_list: list[str]
    level: int
    action_sequences: list[str] = Field(default_factory=list)
    task_class: str = Field(default="unknown", alias="class")
    positions: dict[str, Position] = Field(default_factory=dict)
    pre_action_sequences: list[str] | None = None
    code: list[str] = Field(default_factory=list)
    task_horizon: int | None = None
    clean: str | None = None
    complex: str | None = None
    _raw: dict[str, Any] = PrivateAttr(default_factory=dict)

    @property
    def raw(self) -> dict[str, Any]:
        """The file's JSON as read (the official metric mode scores it exactly as upstream does)."""
        return self._raw or self.to_json()

    @field_validator("id")
    @classmethod
    def _id(cls, v: str) -> str:
        problem = id_problem(v)
        if problem is not None:
            raise ValueError(f"sample id {v[:80]!r} {problem} (it names a folder under PRED)")
        return v

    @field_validator("level", mode="before")
    @classmethod
    def _level(cls, v: Any) -> Any:
        if isinstance(v, str) and v.strip().lower().startswith("level"):
            return v.strip()[5:]
        return v

    @field_validator("pre_action_sequences", mode="before")
    @classmethod
    def _pre(cls, v: Any) -> Any:
        if isinstance(v, str):
            return [v]
        return v

    @property
    def drawer_open(self) -> bool:
        """``pre_action_sequences`` non-null means the drawer starts open."""
        return self.pre_action_sequences is not None

    def xy(self) -> dict[str, tuple[float, float]]:
        return {name: (p.x, p.y) for name, p in self.positions.items()}

    def to_json(self) -> dict[str, Any]:
        """The published field order and names (``class``, not ``task_class``)."""
        return self.model_dump(by_alias=True, exclude_none=False)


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


_LEVEL_RE = re.compile(r"^level(\d+)_")


def _infer(data: dict[str, Any], path: Path) -> dict[str, Any]:
    """Fill fields a file may leave out but that follow from others."""
    data = dict(data)
    if "id" not in data:
        data["id"] = path.stem
    sid = str(data.get("id", ""))
    if "level" not in data and (m := _LEVEL_RE.match(sid)):
        data["level"] = int(m.group(1))
    if "class" not in data and "task_class" not in data:
        parts = sid.split("_")
        if len(parts) >= 3 and _LEVEL_RE.match(sid):
            data["class"] = parts[2]
    return data


def load_task(path: str | Path) -> TaskSample:
    """Read and validate one task file; a bad file raises :class:`DatasetError` naming the field."""
    return validate_task(read_task_json(path), Path(path))


def read_task_json(path: str | Path) -> dict[str, Any]:
    """A task file's JSON object, read strictly (:mod:`longvil.jsonio`); :class:`DatasetError`
    naming the file when it is missing, unreadable, not JSON or not an object."""
    path = Path(path)
    try:
        data = read_json(path)
    except FileNotFoundError:
        raise DatasetError(path, "no such file") from None
    except OSError as exc:
        raise DatasetError(path, f"cannot read: {exc.strerror or exc}") from None
    except JsonInputError as exc:
        raise DatasetError(path, exc.reason) from None
    if not isinstance(data, dict):
        raise DatasetError(path, f"expected a JSON object, found {type(data).__name__}")
    return data


def validate_task(data: dict[str, Any], path: str | Path = "<sample>") -> TaskSample:
    path = Path(path)
    try:
        task = TaskSample.model_validate(_infer(data, path))
        task._raw = data
    except ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(str(p) for p in err["loc"]) or None
        cause = (err.get("ctx") or {}).get("error")
        reason = str(cause) if isinstance(cause, ValueError) else err["msg"].lower()
        raise DatasetError(path, reason, field=field) from None
    missing = [o for o in task.object_list if task.positions and o not in task.positions]
    if missing:
        raise DatasetError(path, f"no position for {missing[0]!r}", field="positions")
    return task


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
