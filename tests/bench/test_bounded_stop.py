"""If the orderly stop after Ctrl-C hangs (a rare deadlock in the process pool's shutdown was
seen once in five whole-suite runs), the run still ends: children killed, staging and lock
removed, exit 130 — within the grace period, not never."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from tests.conftest import REPO

HANGS_AFTER_CTRL_C = """
import os, signal, sys, time
from pathlib import Path
from longvil.bench.pool import bounded_stop
mark = Path(sys.argv[1])
with bounded_stop(lambda: mark.write_text("cleaned"), grace_s=1.0):
    try:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(30)
    except KeyboardInterrupt:
        time.sleep(30)  # the orderly stop hangs
print("not reached")
"""


def test_a_hung_orderly_stop_is_ended_by_force(tmp_path: Path) -> None:
    mark = tmp_path / "cleaned"
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-c", HANGS_AFTER_CTRL_C, str(mark)],
        capture_output=True, text=True, cwd=REPO, timeout=20,
    )  # fmt: skip
    assert time.monotonic() - t0 < 10
    assert proc.returncode == 130, proc.stderr
    assert mark.read_text() == "cleaned"
    assert "ended by force" in proc.stderr and "not reached" not in proc.stdout


def test_an_orderly_stop_is_left_alone(tmp_path: Path) -> None:
    code = HANGS_AFTER_CTRL_C.replace(
        "time.sleep(30)  # the orderly stop hangs", "raise SystemExit(7)"
    )
    mark = tmp_path / "cleaned"
    proc = subprocess.run(
        [sys.executable, "-c", code, str(mark)],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=20,
    )
    assert proc.returncode == 7 and not mark.exists()


HANGS_AT_EXIT = """
import os, signal, sys, threading
from longvil.bench.pool import bounded_stop
try:
    with bounded_stop(lambda: None, grace_s=1.0):
        os.kill(os.getpid(), signal.SIGINT)
        threading.Event().wait(30)
except KeyboardInterrupt:
    pass
# the orderly stop is over; what the interpreter joins at exit never ends (as an executor's
# manager thread stuck on a lock or a queue's feeder thread on a full pipe would)
threading.Thread(target=threading.Event().wait).start()
print("stopped", flush=True)
"""


def test_a_hung_exit_after_the_stop_is_ended_by_force() -> None:
    """The CI flake: the stop ran, left ``bounded_stop`` and then the interpreter's exit hung
    joining the process pool's threads; the bound now lasts until the process is gone."""
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-c", HANGS_AT_EXIT],
        capture_output=True, text=True, cwd=REPO, timeout=20,
    )  # fmt: skip
    assert time.monotonic() - t0 < 10
    assert proc.returncode == 130, proc.stderr
    assert "stopped" in proc.stdout and "ended by force" in proc.stderr


def test_a_caller_that_goes_on_after_the_stop_is_not_killed() -> None:
    code = HANGS_AT_EXIT.replace(
        "threading.Thread(target=threading.Event().wait).start()",
        "import time; time.sleep(2.5)  # a notebook goes on working",
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=20
    )
    assert proc.returncode == 0, proc.stderr
    assert "stopped" in proc.stdout and "ended by force" not in proc.stderr
