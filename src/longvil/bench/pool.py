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
from collections.abc import Callable, Iterable, Iterator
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


#: Seconds the orderly stop after Ctrl-C / SIGTERM may take before the run is ended by force
#: (the orderly stop takes about 1 s; one whole-suite run in 5 hung in it — a rare deadlock in
#: the process pool's shutdown — so this bound is what guarantees the exit).
FORCE_EXIT_S = 6.0


def _kill_children() -> None:
    for p in multiprocessing.active_children():
        with contextlib.suppress(OSError, ValueError):
            p.kill()


def _exit_by_force(code: int) -> None:
    with contextlib.suppress(Exception):
        sys.stderr.write("longvil: interrupted (the orderly stop hung; ended by force)\n")
        sys.stderr.flush()
    os._exit(code)


def _bound_the_exit(code: int, grace_s: float) -> None:
    """From the start of the interpreter's exit, give it ``grace_s`` before ``os._exit(code)``.

    After an interrupted run the exit is not free: ``concurrent.futures`` joins its executor
    manager threads (``_python_exit``), ``multiprocessing`` joins its queues' feeder threads and
    its children — the place where the stop hung once in CI, after :func:`bounded_stop` had been
    left.  Registered with ``threading._register_atexit`` (run *before* those joins, and only
    when the interpreter really exits, so a caller in a notebook that catches the Ctrl-C and
    goes on is never killed)."""

    def arm() -> None:
        def fire() -> None:
            time.sleep(grace_s)
            _kill_children()
            _exit_by_force(code)

        threading.Thread(target=fire, name="longvil-exit-bound", daemon=True).start()

    register = getattr(threading, "_register_atexit", None)
    with contextlib.suppress(RuntimeError):  # already exiting: nothing left to bound
        if register is not None:
            register(arm)


@contextlib.contextmanager
def bounded_stop(cleanup: Callable[[], None], grace_s: float = FORCE_EXIT_S) -> Iterator[None]:
    """While inside, Ctrl-C and ``SIGTERM`` (main thread only) raise as usual *and* start a
    timer: if the process is still here ``grace_s`` later, every child is killed, ``cleanup``
    runs and the process exits at once (130 for Ctrl-C, 143 for ``SIGTERM``).  Once the block
    is left after such a signal, the interpreter's exit is bounded the same way
    (:func:`_bound_the_exit`)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    started = threading.Event()
    exit_code: list[int] = []

    def force(code: int) -> None:
        if started.wait(0) and not done.wait(grace_s):
            _kill_children()
            with contextlib.suppress(Exception):
                cleanup()
            _exit_by_force(code)

    def handler(signum: int, frame: FrameType | None) -> None:
        if not started.is_set():
            started.set()
            code = 128 + signum
            exit_code.append(code)
            threading.Thread(target=force, args=(code,), daemon=True).start()
        if signum == signal.SIGTERM:
            raise Terminated()
        raise KeyboardInterrupt()

    done = threading.Event()
    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        done.set()
        for s, h in previous.items():
            signal.signal(s, h)
        if exit_code:
            _bound_the_exit(exit_code[0], grace_s)
