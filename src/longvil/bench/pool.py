"""Worker processes that live and die with the ``bench run`` that started them.

* The main process alone decides what a Ctrl-C means: workers ignore ``SIGINT`` (a terminal sends
  it to the whole process group), the main process cancels what is queued and stops them.
* ``SIGTERM`` to the main process is turned into :class:`Terminated` (a ``KeyboardInterrupt``, so
  every cleanup path that handles Ctrl-C handles it too; the command exits 143).
* On Linux every worker asks the kernel for ``SIGTERM`` when its parent dies
  (``PR_SET_PDEATHSIG``), so not even a ``SIGKILL`` of the main process leaves workers running,
  re-parented, finishing samples into ``PRED``.
* :func:`stop_workers` ends workers: ``SIGTERM``, a short wait, then ``SIGKILL``.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterable, Iterator
from multiprocessing.process import BaseProcess
from types import FrameType

_PR_SET_PDEATHSIG = 1


class Terminated(KeyboardInterrupt):
    """``SIGTERM`` received: stop as for Ctrl-C, and exit 128 + 15."""

    exit_code = 128 + signal.SIGTERM


def _die_with_parent() -> None:
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)


def worker_init(parent_pid: int) -> None:
    """``ProcessPoolExecutor`` initializer: ignore Ctrl-C, die with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent()
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(1)


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated()


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While inside, ``SIGTERM`` raises :class:`Terminated` in the main thread (elsewhere, or
    where signals cannot be handled, nothing changes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def children() -> set[BaseProcess]:
    """The live ``multiprocessing`` children of this process."""
    return set(multiprocessing.active_children())


def stop_workers(workers: Iterable[BaseProcess], grace_s: float = 3.0) -> None:
    """``SIGTERM`` each worker, wait up to ``grace_s`` for all, ``SIGKILL`` the rest, reap."""
    alive = [p for p in workers if p.is_alive()]
    for p in alive:
        with contextlib.suppress(OSError, ValueError):
            p.terminate()
    deadline = time.monotonic() + grace_s
    for p in alive:
        p.join(max(0.0, deadline - time.monotonic()))
    for p in alive:
        if p.is_alive():
            with contextlib.suppress(OSError, ValueError):
                p.kill()
            p.join(1.0)
