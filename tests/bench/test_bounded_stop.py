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
