"""Put this folder on PYTHONPATH to run longvil as if some packages were not installed.

``LONGVIL_BLOCK_IMPORTS=cv2,pybullet`` makes ``import cv2`` (and its submodules) raise
``ModuleNotFoundError`` exactly as on a core install without the extra: a finder placed first on
``sys.meta_path`` answers for those names before the real ones are found.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from importlib.abc import MetaPathFinder
from importlib.machinery import ModuleSpec
from types import ModuleType

_BLOCKED = {n.strip() for n in os.environ.get("LONGVIL_BLOCK_IMPORTS", "").split(",") if n.strip()}


class _Blocker(MetaPathFinder):
    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> ModuleSpec | None:
        if fullname.split(".")[0] in _BLOCKED:
            raise ModuleNotFoundError(f"No module named {fullname!r}", name=fullname)
        return None


if _BLOCKED:
    sys.meta_path.insert(0, _Blocker())
