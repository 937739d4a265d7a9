"""Optional dependencies: which extra installs a missing module, and checks made before work.

The core install (``pip install longvil``) scores predictions; reading videos, the simulated arm,
plots and model servers come with extras. A command that needs one names it — ``imitate needs
cv2 (OpenCV, video decoding): pip install 'longvil[video]'`` — and exits 2 before it starts,
instead of a traceback minutes later or an "unknown backend" whose cause is hidden.
"""

from __future__ import annotations

import importlib

from longvil.errors import ConfigError

#: module → (what it does for longvil, the extra that installs it)
EXTRA_OF: dict[str, tuple[str, str]] = {
    "cv2": ("OpenCV, video decoding and the vision backend", "video"),
    "mediapipe": ("MediaPipe hand tracking", "video"),
    "imageio": ("video writing", "video"),
    "imageio_ffmpeg": ("the ffmpeg video encoder", "video"),
    "matplotlib": ("plots in reports", "video"),
    "openai": ("the OpenAI-compatible client", "vlm"),
    "httpx": ("the HTTP client", "vlm"),
    "pybullet": ("the simulated arm", "sim"),
    "ray": ("runs on a Ray cluster", "ray"),
}


def missing_extra(exc: ImportError, what: str = "longvil") -> ConfigError | None:
    """The error naming the extra for a failed import of a known optional module, else ``None``
    (an import error of anything else is a bug, not a missing extra)."""
    name = (exc.name or "").split(".")[0]
    if name not in EXTRA_OF:
        return None
    purpose, extra = EXTRA_OF[name]
    return ConfigError(f"{what} needs {name} ({purpose}): pip install 'longvil[{extra}]'")


def require(what: str, *modules: str) -> None:
    """Import ``modules`` now; raise :class:`ConfigError` naming the extra of the first missing."""
    for module in modules:
        try:
            importlib.import_module(module)
        except ImportError as exc:
            err = missing_extra(exc, what)
            if err is None:
                raise
            raise err from None
