"""The published task format: one LongVILBench task file (``<id>.json``) as a pydantic model.

:class:`TaskSample` is a task as published (unknown extra fields kept); :func:`load_task` reads
and validates one file strictly (:mod:`longvil.jsonio`), raising :class:`DatasetError` naming the
file and field.  The benchmark loader (:mod:`longvil.bench.dataset`), the metrics and the
simulator (:mod:`longvil.sim`) all read tasks through here.
"""

from __future__ import annotations

import re
import unicodedata
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator

from longvil.errors import DatasetError
from longvil.jsonio import JsonInputError, read_json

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
        return read_json_object(path)
    except FileNotFoundError:
        raise DatasetError(path, "no such file") from None


def read_json_object(path: Path) -> dict[str, Any]:
    """A JSON object read strictly from ``path``: :class:`DatasetError` naming the file when it is
    unreadable, not JSON or not an object; a missing file raises :class:`FileNotFoundError`, for
    the caller to decide what absence means."""
    try:
        data = read_json(path)
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise DatasetError(path, f"cannot read: {exc.strerror or exc}") from None
    except JsonInputError as exc:
        raise DatasetError(path, exc.reason) from None
    if not isinstance(data, dict):
        raise DatasetError(path, f"expected a JSON object, found {type(data).__name__}")
    return data


def check_positions(task: TaskSample, path: str | Path | None = None) -> None:
    """A :class:`DatasetError` (naming ``path``, or the task's id) unless every object of the
    task has a table position: what a scene is built from."""
    missing = [o for o in task.object_list if o not in task.positions]
    if missing:
        where = task.id if path is None else path
        raise DatasetError(where, f"no position for {', '.join(missing)}", "positions")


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
