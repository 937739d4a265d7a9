"""Where a LongVILBench copy keeps its files, and how they land in the published layout.

Pure functions of file names (and, for archives, of their member lists): no network.  A copy on
the Hub ships either the **tree** (``[PREFIX/]level{L}/<id>/<id>.json`` with the videos beside each
file, or the flat ``[PREFIX/]<id>/<id>.json``) or **archives** (zip / tar, one per level or one for
everything) whose members follow the same tree.  Either way every task ends up at
``ROOT/level{L}/<id>/`` — the layout :mod:`longvil.bench.dataset` reads.
"""

from __future__ import annotations

import filecmp
import os
import re
import shutil
import tarfile
import zipfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import IO, Literal

from longvil.errors import DatasetError

Layout = Literal["tree", "archive"]

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".webm", ".mkv", ".m4v")
ARCHIVE_SUFFIXES = (".zip", ".tar", ".tar.gz", ".tgz", ".tar.bz2", ".tbz2", ".tar.xz", ".txz")

_LEVEL_DIR = re.compile(r"^level[_-]?(\d+)$", re.IGNORECASE)
_LEVEL_ID = re.compile(r"^level(\d+)_")
_LEVEL_WORD = re.compile(r"level[_-]?(\d+)", re.IGNORECASE)


@dataclass(frozen=True)
class TaskFile:
    """One file of one task: its place in the copy and in the published layout."""

    source: str  # path in the repository or archive (POSIX)
    task_id: str
    level: int
    kind: Literal["annotation", "video"]
    condition: str | None  # clean / complex for a video named so, else None

    @property
    def dest(self) -> PurePosixPath:
        """Relative path in the published layout."""
        return PurePosixPath(f"level{self.level}", self.task_id, PurePosixPath(self.source).name)


def is_archive(name: str) -> bool:
    return name.lower().endswith(ARCHIVE_SUFFIXES)


def _is_video(name: str) -> bool:
    return name.lower().endswith(VIDEO_SUFFIXES)


def _condition_of(task_id: str, filename: str) -> str | None:
    stem = filename.rsplit(".", 1)[0]
    for cond in ("clean", "complex"):
        if stem == f"{task_id}_{cond}" or stem.endswith(f"_{cond}"):
            return cond
    return None


def _level_of(task_id: str, parent: str | None) -> int | None:
    if parent is not None and (m := _LEVEL_DIR.match(parent)):
        return int(m.group(1))
    if m := _LEVEL_ID.match(task_id):
        return int(m.group(1))
    return None


def task_files(names: Iterable[str]) -> list[TaskFile]:
    """The task files among ``names``: every ``<id>/<id>.json`` and the videos in its folder.

    A name that is absolute or climbs (``..``) is no task file: an archive cannot place a
    file outside the task folders.

    The level comes from a ``level{L}`` folder above the task folder, else from the id
    (``level2_6_blockmanipulation_5``).  Files outside a task folder (a README, ``.gitattributes``)
    are not task files.
    """
    paths = [
        PurePosixPath(n)
        for n in names
        if not n.endswith("/") and not n.startswith("/") and ".." not in PurePosixPath(n).parts
    ]
    task_dirs: dict[PurePosixPath, tuple[str, int]] = {}
    for p in paths:
        if p.suffix.lower() == ".json" and len(p.parts) >= 2 and p.parent.name == p.stem:
            parent = p.parent.parent.name if len(p.parts) >= 3 else None
            level = _level_of(p.stem, parent)
            if level is not None:
                task_dirs[p.parent] = (p.stem, level)
    out: list[TaskFile] = []
    for p in paths:
        owner = task_dirs.get(p.parent)
        if owner is None:
            continue
        task_id, level = owner
        if p.name == f"{task_id}.json":
            out.append(TaskFile(str(p), task_id, level, "annotation", None))
        elif _is_video(p.name):
            out.append(TaskFile(str(p), task_id, level, "video", _condition_of(task_id, p.name)))
    return sorted(out, key=lambda f: (f.level, f.task_id, f.source))


def select(
    files: Sequence[TaskFile],
    levels: Sequence[int],
    conditions: Sequence[str],
    annotations_only: bool,
) -> list[TaskFile]:
    """The files a download asks for (a video named for no condition goes with every choice)."""
    chosen: list[TaskFile] = []
    for f in files:
        if f.level not in levels:
            continue
        if f.kind == "video" and (
            annotations_only or (f.condition is not None and f.condition not in conditions)
        ):
            continue
        chosen.append(f)
    return chosen


def check_unique(files: Sequence[TaskFile], where: str) -> None:
    """Two copies of one task (``a/level1/x/x.json`` and ``b/level1/x/x.json``) are ambiguous."""
    seen: dict[PurePosixPath, str] = {}
    for f in files:
        other = seen.setdefault(f.dest, f.source)
        if other != f.source:
            raise DatasetError(
                where, f"two files would become {f.dest}: {other} and {f.source} (ambiguous layout)"
            )


def plan_layout(names: Sequence[str], where: str) -> Layout:
    """``tree`` when task files are there, else ``archive`` when archives are; else one error."""
    if task_files(names):
        return "tree"
    if any(is_archive(n) for n in names):
        return "archive"
    shown = ", ".join(sorted(names)[:8]) or "no files at all"
    more = f" and {len(names) - 8} more" if len(names) > 8 else ""
    raise DatasetError(
        where,
        "unknown layout: expected level{1,2,3}/<id>/<id>.json with the videos beside it, or "
        f"zip/tar archives of that tree; found {len(names)} file(s): {shown}{more}",
    )


def archives_for(
    names: Sequence[str], levels: Sequence[int], conditions: Sequence[str]
) -> list[str]:
    """The archives worth fetching: one that names a level or condition only when it is wanted."""
    out: list[str] = []
    for n in names:
        if not is_archive(n):
            continue
        base = PurePosixPath(n).name.lower()
        if (m := _LEVEL_WORD.search(base)) and int(m.group(1)) not in levels:
            continue
        named = [c for c in ("clean", "complex") if c in base]
        if named and not set(named) & set(conditions):
            continue
        out.append(n)
    return sorted(out)


# --------------------------------------------------------------------------------------------
# placing files


def place_file(src: Path, dest: Path) -> bool:
    """Put ``src`` at ``dest`` as a hard link (the Hub cache's bytes, not a copy), else a copy.

    Published by rename; returns False when ``dest`` already is that file or holds its bytes
    (nothing to do).
    """
    src = src.resolve()
    if dest.is_file() and (os.path.samefile(src, dest) or filecmp.cmp(src, dest, shallow=False)):
        return False
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.name}.part")
    tmp.unlink(missing_ok=True)
    try:
        os.link(src, tmp)
    except OSError:
        shutil.copyfile(src, tmp)
    os.replace(tmp, dest)
    return True


def _copy_stream(stream: IO[bytes], dest: Path) -> None:
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.name}.part")
    with tmp.open("wb") as out:
        shutil.copyfileobj(stream, out, 1 << 20)
    os.replace(tmp, dest)


def _members(archive: Path) -> dict[str, int]:
    """Regular-file members and their sizes (links, devices and folders are never extracted)."""
    if zipfile.is_zipfile(archive):
        with zipfile.ZipFile(archive) as z:
            return {i.filename: i.file_size for i in z.infolist() if not i.is_dir()}
    with tarfile.open(archive) as t:
        return {m.name: m.size for m in t.getmembers() if m.isfile()}


def extract_tasks(
    archive: Path,
    out: Path,
    levels: Sequence[int],
    conditions: Sequence[str],
    annotations_only: bool,
) -> tuple[list[TaskFile], int]:
    """Extract the wanted task files of one archive into ``out`` in the published layout.

    Every destination is built from the task id and the file's base name, so no member name
    (``../x``, an absolute path) can write outside ``out``.  A file already there with the
    member's size is left alone.  Returns the archive's wanted task files and how many were written.
    """
    try:
        members = _members(archive)
    except (zipfile.BadZipFile, tarfile.TarError, OSError, EOFError) as exc:
        raise DatasetError(archive, f"not a readable zip/tar archive ({exc})") from None
    wanted = select(task_files(members), levels, conditions, annotations_only)
    todo = [f for f in wanted if not _same_size(out / f.dest, members[f.source])]
    if todo:
        sources = {f.source: out / f.dest for f in todo}
        try:
            if zipfile.is_zipfile(archive):
                with zipfile.ZipFile(archive) as z:
                    for name, dest in sources.items():
                        with z.open(name) as stream:
                            _copy_stream(stream, dest)
            else:
                with tarfile.open(archive) as t:
                    for m in t.getmembers():
                        member = t.extractfile(m) if m.name in sources else None
                        if member is not None:
                            with member:
                                _copy_stream(member, sources[m.name])
        except (zipfile.BadZipFile, tarfile.TarError, EOFError, OSError) as exc:
            raise DatasetError(archive, f"cannot extract ({exc})") from None
    return wanted, len(todo)


def _same_size(path: Path, size: int) -> bool:
    try:
        return path.stat().st_size == size
    except OSError:
        return False
