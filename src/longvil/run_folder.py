"""Publish an ``imitate`` output folder whole: staged beside it, then renamed into place.

``longvil imitate --out OUT`` (and :func:`longvil.imitate`) write into a hidden sibling
``.OUT.staging-<pid>/`` and rename it to ``OUT`` when done, so ``OUT`` never holds half a run —
no ``trace.json`` without its ``Result.json``, no ``Result.json`` of an earlier run beside the
trace of a newer one.  A run that fails is published too, marked: ``failure.json`` says what went
wrong and there is no ``Result.json`` (the trace, with ``status: failed``, and the report stay for
the post-mortem).

An ``OUT`` that already holds an earlier run (only the files a run writes) is replaced whole.  An
``OUT`` holding anything else (a user's folder) is never removed: the run's files are moved into it
one by one, each by rename, ``Result.json`` last, and stale run files are taken away first.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

from longvil.io_utils import atomic_write_json

__all__ = ["FAILURE_FILE", "RUN_FILES", "publish_run", "staged_run"]

FAILURE_FILE = "failure.json"
RESULT_FILE = "Result.json"

#: what a run folder of ``imitate`` may hold (files and folders); anything else is the user's
RUN_FILES = frozenset(
    {
        "Result.json", "plan.json", "program.py", "trace.json", "report.html", "failure.json",
        "keyframes.png", "frames.png", "speed_plot.png", "keyframes", "execution.json",
        "execution.mp4", "pictures",
    }
)  # fmt: skip


def _staging_of(out: Path) -> Path:
    return out.parent / f".{out.name}.staging-{os.getpid()}"


def _is_run_folder(path: Path) -> bool:
    return path.is_dir() and all(p.name in RUN_FILES for p in path.iterdir())


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)


def publish_run(staging: Path, out: Path) -> None:
    """Move the finished folder ``staging`` to ``out`` (see the module's docstring)."""
    if not out.exists():
        staging.rename(out)
        return
    if _is_run_folder(out):
        old = out.parent / f".{out.name}.old-{os.getpid()}"
        _remove(old)
        out.rename(old)
        staging.rename(out)
        shutil.rmtree(old, ignore_errors=True)
        return
    if not out.is_dir():
        from longvil.errors import LongvilError

        raise LongvilError(f"{out}: exists and is not a folder")
    for name in RUN_FILES:  # a user's folder: take away an earlier run's files, keep the rest
        if (out / name).exists() and not (staging / name).exists():
            _remove(out / name)
    names = sorted((p.name for p in staging.iterdir()), key=lambda n: n == RESULT_FILE)
    for name in names:
        target = out / name
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        os.replace(staging / name, target)
    staging.rmdir()


@contextlib.contextmanager
def staged_run(out: str | Path) -> Iterator[Path]:
    """A fresh staging folder for a run into ``out``; published when the block ends.

    When the block raises, ``failure.json`` (the error) is written and any ``Result.json``
    removed before publishing, then the error propagates.
    """
    out = Path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        from longvil.errors import LongvilError

        raise LongvilError(
            f"{out}: cannot create the output folder ({exc.strerror or exc})"
        ) from None
    staging = _staging_of(out)
    _remove(staging)
    staging.mkdir()
    try:
        yield staging
    except BaseException as exc:
        if not isinstance(exc, Exception):  # interrupted: nothing to publish
            shutil.rmtree(staging, ignore_errors=True)
            raise
        (staging / RESULT_FILE).unlink(missing_ok=True)
        from longvil.errors import LongvilError

        kind = "input" if isinstance(exc, LongvilError) else "internal"
        error = str(exc) if kind == "input" else f"{type(exc).__name__}: {exc}"
        atomic_write_json(staging / FAILURE_FILE, {"key": out.name, "error": error, "kind": kind})
        publish_run(staging, out)
        raise
    publish_run(staging, out)
