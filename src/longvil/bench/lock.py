"""One owner of a prediction folder at a time: ``PRED/.lock``.

``bench run`` takes the lock before it looks at what is finished and holds it to the end, so two
runs into one ``PRED`` never run the same sample twice nor publish folders assembled from both.
The lock is an exclusive ``flock`` on ``PRED/.lock``, which the kernel releases when its holder
dies however it dies (``SIGKILL`` included), and the file says who holds it: pid, host, start
time and command line.  A lock file left by a dead owner is stale: the ``flock`` is free, so the
next run takes it over (and says so).  A second run while the first is alive gets
:class:`LockedError`, one line naming the owner, exit 2.

On a network file system ``flock`` reaches the server on Linux (NFS emulates it with POSIX
locks), so two machines sharing a folder exclude each other too.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import socket
import sys
import time
from pathlib import Path
from types import TracebackType

from longvil.errors import LongvilError
from longvil.io_utils import output_error

log = logging.getLogger(__name__)

LOCK_FILE = ".lock"


class LockedError(LongvilError):
    """Another live ``bench run`` owns the prediction folder."""


def _describe(owner: dict[str, object]) -> str:
    pid, host = owner.get("pid", "?"), owner.get("host", "?")
    since = owner.get("started", "")
    return f"pid {pid} on {host}" + (f", since {since}" if since else "")


def _read_owner(fd: int) -> dict[str, object]:
    with contextlib.suppress(OSError, ValueError):
        os.lseek(fd, 0, os.SEEK_SET)
        data = json.loads(os.read(fd, 65536).decode("utf-8", "replace") or "{}")
        if isinstance(data, dict):
            return data
    return {}


class PredLock:
    """``with PredLock(pred): ...`` — hold ``PRED/.lock`` for the duration."""

    def __init__(self, pred_root: str | Path) -> None:
        self.path = Path(pred_root) / LOCK_FILE
        self._fd: int | None = None

    def acquire(self) -> PredLock:
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise output_error(self.path.parent, exc) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                owner = _read_owner(fd)
                os.close(fd)
                raise LockedError(
                    f"{self.path.parent} is in use by another bench run ({_describe(owner)}); "
                    "wait for it to end or choose another --out"
                ) from None
            except OSError as exc:
                os.close(fd)
                raise output_error(self.path, exc, "cannot lock") from None
            # The file may have been unlinked by its previous owner between our open and our
            # flock: then we hold a lock on a name nobody else can see. Start again.
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        stale = _read_owner(fd)
        if stale:
            log.warning("taking over the stale lock of a run that ended (%s)", _describe(stale))
        me = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "command": [Path(sys.argv[0]).name, *sys.argv[1:]],
        }
        try:
            os.ftruncate(fd, 0)
            os.lseek(fd, 0, os.SEEK_SET)
            os.write(fd, (json.dumps(me) + "\n").encode("utf-8"))
            os.fsync(fd)
        except OSError as exc:
            os.close(fd)
            raise output_error(self.path, exc) from None
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)  # still ours: nobody else can hold it while we do
        os.close(self._fd)  # closing drops the flock
        self._fd = None

    def __enter__(self) -> PredLock:
        return self.acquire()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()
