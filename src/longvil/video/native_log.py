"""Keeping native libraries' log lines (TensorFlow Lite, absl, glog) off the user's terminal.

MediaPipe's C++ core writes lines such as ``INFO: Created TensorFlow Lite XNNPACK delegate for
CPU.`` straight to file descriptor 2, where Python cannot filter them.  :func:`quiet_native_stderr`
points descriptor 2 at ``/dev/null`` for the duration and hands back a text stream on the *real*
stderr, for progress bars.  With ``enabled=False`` (``longvil -v``) nothing is redirected.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from typing import TextIO


@contextlib.contextmanager
def quiet_native_stderr(enabled: bool = True) -> Iterator[TextIO]:
    if not enabled:
        yield sys.stderr
        return
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no usable descriptor 2: nothing to protect
        yield sys.stderr
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    stream: TextIO | None = None
    try:
        stream = os.fdopen(os.dup(saved), "w", buffering=1, encoding="utf-8", errors="replace")
        os.dup2(devnull, 2)
        yield stream
    finally:
        if stream is not None:
            with contextlib.suppress(OSError, ValueError):
                stream.flush()
                stream.close()
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
