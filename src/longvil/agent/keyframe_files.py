"""The keyframe extractor's files (``keyframes/``: JSON lists, speed plot, contact sheet) kept
in the cache beside the keyframes, so that a run served from the cache writes the same
``keyframes/`` folder — and its report the same speed plot — as one that tracked the hands."""

from __future__ import annotations

import base64
import binascii
from pathlib import Path

from longvil.io_utils import atomic_write_bytes

__all__ = ["pack_files", "unpack_files"]

#: no single picture of the extractor comes near this; a larger file is not cached
MAX_FILE_BYTES = 8_000_000


def pack_files(folder: Path | None) -> dict[str, str] | None:
    """The plain files directly in ``folder`` as ``{name: base64}``; ``None`` without any."""
    if folder is None or not folder.is_dir():
        return None
    files = {
        p.name: base64.b64encode(p.read_bytes()).decode("ascii")
        for p in sorted(folder.iterdir())
        if p.is_file() and not p.name.startswith(".") and p.stat().st_size <= MAX_FILE_BYTES
    }
    return files or None


def unpack_files(files: object, folder: Path) -> bool:
    """Write packed ``files`` into ``folder``; ``False`` (nothing written) when they are not a
    well-formed packing."""
    if not isinstance(files, dict) or not files:
        return False
    decoded: dict[str, bytes] = {}
    for name, data in files.items():
        if not isinstance(name, str) or not isinstance(data, str) or Path(name).name != name:
            return False
        if name in ("", ".", ".."):
            return False
        try:
            decoded[name] = base64.b64decode(data.encode("ascii"), validate=True)
        except (binascii.Error, ValueError):
            return False
    folder.mkdir(parents=True, exist_ok=True)
    for name, raw in decoded.items():
        atomic_write_bytes(folder / name, raw)
    return True
