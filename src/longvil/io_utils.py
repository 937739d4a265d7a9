"""Small file helpers: atomic writes (temp file, fsync, rename) so no reader sees half a file;
output folders checked before the work, names kept inside them, and full storage told apart."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from longvil.errors import LongvilError


def _default_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_MODE = _default_mode()


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file and a rename (readers never see half)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, _MODE)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, obj: Any, indent: int | None = 2) -> None:
    atomic_write_text(path, json.dumps(obj, indent=indent, ensure_ascii=False) + "\n")


# --------------------------------------------------------------------------------------------
# Output locations: one folder we own, names that stay inside it, writes that can fail


#: ``errno`` values that mean the storage is full: not the sample's fault, and nothing to retry.
DISK_FULL = frozenset({errno.ENOSPC, errno.EDQUOT})


class OutputError(LongvilError):
    """An output location that cannot be written (a user's choice: exit 2) or storage that ran
    out (the environment: exit 1)."""

    def __init__(self, message: str, exit_code: int = 2) -> None:
        super().__init__(message)
        self.exit_code = exit_code

    def __reduce__(self) -> tuple[Any, ...]:  # crosses process boundaries intact
        return (type(self), (str(self), self.exit_code))


def is_disk_full(exc: BaseException) -> bool:
    return isinstance(exc, OSError) and exc.errno in DISK_FULL


def output_error(path: str | Path, exc: OSError, doing: str = "cannot write") -> OutputError:
    """One line for an ``OSError`` on an output path; exit 1 when the storage is full."""
    reason = exc.strerror or str(exc)
    return OutputError(f"{path}: {doing}: {reason}", 1 if is_disk_full(exc) else 2)


def child_path(root: str | Path, name: str) -> Path:
    """``root / name`` where ``name`` must be one plain path component that, symbolic links
    resolved, stays directly inside ``root``; anything else is an :class:`OutputError`.

    The loaders validate names already; this is the last check before anything is written,
    moved or deleted."""
    root = Path(root)
    if (
        not name
        or name in (".", "..")
        or "/" in name
        or "\0" in name
        or (os.altsep is not None and os.altsep in name)
        or Path(name).is_absolute()
    ):
        raise OutputError(f"refusing to write {name!r}: not a plain folder name inside {root}")
    path = root / name
    if path.resolve().parent != root.resolve():
        raise OutputError(f"refusing to write {path}: it resolves outside {root}")
    return path


def ensure_writable_dir(path: str | Path) -> Path:
    """Create ``path`` (and parents) and prove a file can be written in it, before any work.

    Raises :class:`OutputError` naming the folder: exit 2 for a location that cannot be written
    (read-only, no permission, a file in the way), exit 1 when the storage is full."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".longvil-write-check.", dir=path)
        try:
            os.write(fd, b"x" * 4096)
            os.fsync(fd)
        finally:
            os.close(fd)
            os.unlink(probe)
    except FileExistsError:
        raise OutputError(f"{path}: cannot write: a file is in the way of the folder") from None
    except OSError as exc:
        raise output_error(path, exc) from None
    return path
