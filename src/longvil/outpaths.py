"""Output locations: checked before the work, and write failures reported in one line.

:func:`check_output_dir` / :func:`check_output_file` run before a command does anything costly
(``imitate`` checks its ``--out`` before the pipeline's minutes): the location must be a folder
(or a file's folder) that exists or can be created, and a file must be creatable in it — probed
by creating and removing an empty temporary file in the nearest folder that exists, so a
read-only mount, a missing permission or a path through a regular file is found now, not after
the work.

:func:`writing` turns an ``OSError`` while writing (a disk that fills up mid-run) into one line
naming the file; exit code 1 for the environment (no space, quota, file too large), 2 for a
location the user chose badly. Every write longvil makes is atomic (a temporary file renamed
into place), so what was finished before the failure stays on disk, whole.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from longvil.errors import LongvilError

#: errno values that are the machine's fault, not the chosen location's: exit code 1
ENVIRONMENT_ERRNOS = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.ENOMEM, errno.EMFILE}
)


class OutputError(LongvilError):
    """An output location that cannot be written (exit 2), or a full disk (exit 1)."""

    def __init__(self, message: str, environment: bool = False) -> None:
        super().__init__(message)
        self.exit_code = 1 if environment else 2


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _existing_ancestor(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        if p.is_symlink():  # a dangling link: writing through it would go elsewhere
            raise OutputError(f"{path}: {p} is a broken symbolic link")
        p = p.parent
    return p


def _probe(folder: Path, label: str) -> None:
    """Create and remove an empty file in ``folder``."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".longvil-probe-", dir=folder)
    except OSError as exc:
        raise OutputError(
            f"{label}: cannot write in {folder} ({_reason(exc)})",
            exc.errno in ENVIRONMENT_ERRNOS,
        ) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)


def _check_dir(path: Path, label: str) -> None:
    if path.exists() and not path.is_dir():
        raise OutputError(f"{label}: {path} exists and is not a folder")
    base = _existing_ancestor(path)
    if not base.is_dir():
        raise OutputError(
            f"{label}: cannot create the output folder ({base} is a file, not a folder)"
        )
    _probe(base, label)


def check_output_dir(path: Path, option: str = "--out") -> None:
    """``path`` is, or can become, a folder longvil can write files in."""
    _check_dir(path, f"{option} {path}")


def check_output_file(path: Path, option: str) -> None:
    """``path`` can be written (replaced if it exists): not a folder, its folder writable."""
    label = f"{option} {path}"
    if path.is_dir():
        raise OutputError(f"{label}: is a folder, not a file")
    if path.name in ("", ".", ".."):
        raise OutputError(f"{label}: names no file")
    _check_dir(path.parent, label)


def error_of(exc: OSError, what: str) -> OutputError:
    """The one-line error for a failed write of ``what``."""
    return OutputError(f"cannot write {what}: {_reason(exc)}", exc.errno in ENVIRONMENT_ERRNOS)


@contextlib.contextmanager
def writing(what: str | Path) -> Iterator[None]:
    """Report an ``OSError`` inside the block as :class:`OutputError` naming ``what``."""
    try:
        yield
    except OSError as exc:
        raise error_of(exc, str(what)) from None
