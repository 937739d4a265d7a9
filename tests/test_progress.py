"""Progress off a terminal: whole lines, periodically, from the commands users run into a log
(stderr to a file, as in CI or ``make demo > log``)."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from longvil.vlm.testing import ChatServer
from tests.agent.support import API_KEY, KEYFRAMES_ARG, OBJECTS_ARG, VIDEO, plan_json
from tests.conftest import REPO
from tests.sim.support import BLOCKS, write_task


def test_a_bar_off_a_terminal_writes_whole_lines(monkeypatch: pytest.MonkeyPatch) -> None:
    from longvil.progress import LineProgress, progress_bar

    monkeypatch.setenv("LONGVIL_PROGRESS_INTERVAL", "0.2")
    log = io.StringIO()  # not a terminal
    bar = progress_bar(range(6), desc="working", unit="step", file=log)
    assert isinstance(bar, LineProgress)
    for _ in bar:
        time.sleep(0.06)
    text = log.getvalue()
    assert "\r" not in text and text.endswith("\n")
    lines = text.splitlines()
    assert all(ln.startswith("longvil: working: ") and "/6 step (" in ln for ln in lines)
    assert lines[-1].startswith("longvil: working: 6/6 step (100%)")
    assert 2 <= len(lines) <= 5  # periodic, not one per step


def test_a_quick_loop_writes_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    """A command done (or failed on bad input) within the first interval keeps stderr clean."""
    from longvil.progress import progress_bar

    monkeypatch.setenv("LONGVIL_PROGRESS_INTERVAL", "5")
    log = io.StringIO()
    for _ in progress_bar(range(100), desc="quick", file=log):
        pass
    assert log.getvalue() == ""


def test_a_long_step_still_gets_a_line(monkeypatch: pytest.MonkeyPatch) -> None:
    from longvil.progress import progress_bar

    monkeypatch.setenv("LONGVIL_PROGRESS_INTERVAL", "0.2")
    log = io.StringIO()
    with progress_bar(desc="one long step", unit="call", total=1, file=log) as bar:
        time.sleep(0.9)  # nothing moves: the heartbeat says it is still at it
        bar.update(1)
    lines = log.getvalue().splitlines()
    assert sum(line.startswith("longvil: one long step: 0/1 call") for line in lines) >= 2
    assert lines[-1].startswith("longvil: one long step: 1/1 call (100%)")


def test_disabled_shows_nothing() -> None:
    from longvil.progress import progress_bar

    log = io.StringIO()
    with progress_bar(desc="quiet", total=2, enabled=False, file=log) as bar:
        bar.update(2)
    assert log.getvalue() == ""


def run_to_files(tmp_path: Path, *argv: str, interval: str = "0.5") -> tuple[int, str, str]:
    """Run ``longvil ARGV`` with stdout and stderr redirected to files (not a terminal)."""
    out, err = tmp_path / "stdout.log", tmp_path / "stderr.log"
    env = {**os.environ, "LONGVIL_PROGRESS_INTERVAL": interval, "OPENAI_API_KEY": API_KEY,
           "LONGVIL_CACHE_DIR": str(tmp_path / "cache")}  # fmt: skip
    with out.open("w") as o, err.open("w") as e:
        rc = subprocess.run(
            [sys.executable, "-m", "longvil", *argv], stdout=o, stderr=e, cwd=REPO, env=env,
            timeout=300,
        ).returncode  # fmt: skip
    return rc, out.read_text(), err.read_text()


def test_execute_reports_progress_into_a_log(tmp_path: Path) -> None:
    pytest.importorskip("pybullet")
    task = write_task(tmp_path)
    result = tmp_path / "Result.json"
    result.write_text(json.dumps({"code": BLOCKS["code"]}), encoding="utf-8")
    rc, out, err = run_to_files(tmp_path, "execute", "--task", str(task), "--program",
                                str(result), "--no-render")  # fmt: skip
    assert rc == 0, err
    assert "ok=true" in out
    lines = [ln for ln in err.splitlines() if ln.startswith("longvil: executing: ")]
    assert lines and "\r" not in err
    assert lines[-1].startswith("longvil: executing: 4/4 action (100%)")


@pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent")
def test_imitate_reports_progress_into_a_log(tmp_path: Path) -> None:
    from tests.agent.test_cli_imitate import GT, verifier

    out = tmp_path / "run"
    with ChatServer(lambda r: plan_json(GT) if r.role == "GetPlan" else verifier(r, GT)) as server:
        rc, stdout, err = run_to_files(
            tmp_path, "imitate", str(VIDEO), "--objects", OBJECTS_ARG, "--out", str(out),
            "--backend", "openai", "--base-url", server.url, "--keyframes", KEYFRAMES_ARG,
            interval="0.02",  # the six verification calls take a second or less
        )  # fmt: skip
    assert rc == 0, err
    assert "wrote" in stdout and "report.html" in stdout
    lines = [ln for ln in err.splitlines() if ln.startswith("longvil: plan reflection: ")]
    assert len(lines) >= 2 and "(100%)" in lines[-1], err  # 3 steps: 3 temporal + 3 spatial
    assert "\r" not in err
