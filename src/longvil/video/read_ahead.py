"""Decoding ahead: an iterator's items produced on a worker thread while the consumer works.

Decoding a frame (FFmpeg, through OpenCV) and resizing it release Python's GIL, so a thread that
decodes the next frames while the tracker works on this one hides most of the decoding time on
any machine with a second core.  The items arrive in order and unchanged; an exception in the
producer is raised in the consumer at the point it would have been; a consumer that stops early
(an error of its own, a ``break``) stops the producer too.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterator
from typing import TypeVar

T = TypeVar("T")

_DONE = object()


class _Failed:
    def __init__(self, exc: BaseException) -> None:
        self.exc = exc


def read_ahead(items: Iterator[T], depth: int = 8) -> Iterator[T]:
    """``items``, produced on a worker thread at most ``depth`` ahead of the consumer."""
    q: queue.Queue[object] = queue.Queue(maxsize=max(1, depth))
    stop = threading.Event()

    def put(x: object) -> bool:
        while not stop.is_set():
            try:
                q.put(x, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def produce() -> None:
        try:
            for x in items:
                if not put(x):
                    return
        except BaseException as exc:  # handed to the consumer, raised there
            put(_Failed(exc))
            return
        put(_DONE)

    worker = threading.Thread(target=produce, name="longvil-read-ahead", daemon=True)
    worker.start()
    try:
        while True:
            x = q.get()
            if x is _DONE:
                return
            if isinstance(x, _Failed):
                raise x.exc
            yield x  # type: ignore[misc]
    finally:
        stop.set()
        worker.join()
        close = getattr(items, "close", None)
        if callable(close):
            close()
