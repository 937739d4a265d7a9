"""PyBullet, imported without its "pybullet build time" banner on stderr."""

from __future__ import annotations

import os
import sys
from typing import Any


def _load() -> Any:
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


pb: Any = _load()
