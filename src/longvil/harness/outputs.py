"""The one writer of a run's files: ``Result.json``, ``plan.json``, ``program.py``,
``trace.json``, and whatever else a method adds (JSON files, pictures).

Every method writes through :func:`write_run_files` — LongVIL's pipeline and the baselines
alike — so the published files have one layout (``json.dumps``, two-space indent, UTF-8, a
final newline), every file is published by rename (:mod:`longvil.io_utils`) and a write that
fails is one line naming the file (:func:`longvil.outpaths.writing`: exit 1 for a full disk,
2 for a location that cannot be written).  What was written before a failure stays, whole.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from longvil.io_utils import atomic_write_bytes, atomic_write_json, atomic_write_text
from longvil.outpaths import writing

RESULT_FILE = "Result.json"
PLAN_FILE = "plan.json"
PROGRAM_FILE = "program.py"
TRACE_FILE = "trace.json"

#: a picture, or how to render it (rendered only when it is written)
Picture = bytes | Callable[[], bytes]


def write_run_files(
    out_dir: Path,
    *,
    result: Mapping[str, Any] | None = None,
    plan: BaseModel | None = None,
    program: str | None = None,
    trace: BaseModel | None = None,
    json_files: Mapping[str, Any] | None = None,
    pictures: Mapping[str, Picture] | None = None,
) -> dict[str, Path]:
    """Write what is given into ``out_dir`` (created when missing), in this order:
    ``Result.json``, ``plan.json``, ``program.py``, ``trace.json``, then ``json_files`` and
    ``pictures`` by name.  Returns the paths written: ``result``, ``plan``, ``program``,
    ``trace``, and each extra file under its own name."""
    out = Path(out_dir)
    with writing(out):
        out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    if result is not None:
        paths["result"] = _json(out / RESULT_FILE, dict(result))
    if plan is not None:
        paths["plan"] = _json(out / PLAN_FILE, plan.model_dump(mode="json"))
    if program is not None:
        path = out / PROGRAM_FILE
        with writing(path):
            atomic_write_text(path, program)
        paths["program"] = path
    if trace is not None:
        paths["trace"] = _json(out / TRACE_FILE, trace.model_dump(mode="json"))
    for name, data in (json_files or {}).items():
        paths[name] = _json(out / name, data)
    for name, picture in (pictures or {}).items():
        path = out / name
        png = picture() if callable(picture) else picture
        with writing(path):
            atomic_write_bytes(path, png)
        paths[name] = path
    return paths


def _json(path: Path, data: Any) -> Path:
    with writing(path):
        atomic_write_json(path, data)
    return path
