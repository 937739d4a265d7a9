"""`longvil bench run --jobs 2` under Ctrl-C, SIGTERM and a second run into the same `PRED`.

The real CLI runs in a subprocess (its own session, as a shell job would be) against an
OpenAI-compatible server on 127.0.0.1 whose GetPlan replies are slow, so both workers are busy
in a model call when the signal comes.  The run must end within 10 s with no process of it left
and nothing half-published; two runs into one folder must not lose or duplicate a sample.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from longvil.agent.pipeline import KEYFRAME_NAMESPACE
from longvil.vlm.cache import CACHE_FILE
from longvil.vlm.testing import ChatServer, RecordedRequest, Slow
from tests.agent.support import API_KEY, VIDEO
from tests.bench.test_bench_run_kill import responder as answer
from tests.conftest import write_json

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent"),
    pytest.mark.skipif(not Path("/proc/self/stat").is_file(), reason="needs /proc"),
]
N_TASKS = 6


def make_data(root: Path, sample_task: dict[str, Any], n: int = N_TASKS) -> Path:
    for k in range(n):
        tid = f"level2_{k}_blockmanipulation_5"
        t = dict(sample_task, id=tid, clean=f"./{tid}_clean.mp4")
        t.pop("complex")
        d = write_json(root / "level2" / tid / f"{tid}.json", t).parent
        os.symlink(VIDEO, d / f"{tid}_clean.mp4")
    return root


def slow_plans(seconds: float) -> Callable[[RecordedRequest], Any]:
    def respond(req: RecordedRequest) -> Any:
        reply = answer(req)
        return Slow(seconds, reply) if req.role == "GetPlan" else reply

    return respond


def command(data: Path, pred: Path, url: str, jobs: int = 2) -> list[str]:
    return [sys.executable, "-m", "longvil.cli", "bench", "run", "--data", str(data),
            "--out", str(pred), "--jobs", str(jobs), "--backend", "openai", "--base-url", url,
            "--no-progress", "--backoff", "0.01"]  # fmt: skip


@pytest.fixture(scope="module")
def warm_keyframes(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A cache holding the video's keyframes (and nothing else), made by one real run: the
    tests then spend their time in the runner, not in hand tracking."""
    from tests.conftest import SAMPLE_JSON

    tmp = tmp_path_factory.mktemp("warm")
    task = json.loads(SAMPLE_JSON.read_text(encoding="utf-8"))
    data = make_data(tmp / "data", task, 1)
    env = dict(os.environ, OPENAI_API_KEY=API_KEY, LONGVIL_CACHE_DIR=str(tmp / "cache"))
    with ChatServer(answer) as server:
        subprocess.run(command(data, tmp / "pred", server.url, jobs=1), env=env, check=True,
                       capture_output=True, timeout=600)  # fmt: skip
    with sqlite3.connect(tmp / "cache" / CACHE_FILE) as con:
        con.execute("DELETE FROM entries WHERE namespace != ?", (KEYFRAME_NAMESPACE,))
        assert con.execute("SELECT COUNT(*) FROM entries").fetchone()[0] == 1
    return tmp / "cache"


def environment(tmp_path: Path, warm: Path) -> dict[str, str]:
    cache = tmp_path / "cache"
    shutil.copytree(warm, cache)
    return dict(os.environ, OPENAI_API_KEY=API_KEY, LONGVIL_CACHE_DIR=str(cache))


def _stat(pid: int) -> tuple[int, str, str] | None:
    """(parent pid, state, start time) of a live process, from /proc."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2 :].split()
    return int(fields[1]), fields[0], fields[19]


def descendants(root: int) -> dict[int, str]:
    """Every live descendant of ``root``: pid -> start time (to tell a reused pid apart)."""
    parents: dict[int, tuple[int, str]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (st := _stat(int(entry.name))) is not None:
            parents[int(entry.name)] = (st[0], st[2])
    found: dict[int, str] = {}
    frontier = [root]
    while frontier:
        p = frontier.pop()
        for pid, (ppid, start) in parents.items():
            if ppid == p and pid not in found:
                found[pid] = start
                frontier.append(pid)
    return found


def still_running(procs: dict[int, str]) -> list[int]:
    out = []
    for pid, start in procs.items():
        st = _stat(pid)
        if st is not None and st[2] == start and st[1] != "Z":
            out.append(pid)
    return out


def wait_for(cond: Callable[[], bool], timeout: float, proc: subprocess.Popen[str]) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert proc.poll() is None, f"the run ended early: {proc.communicate()}"
        assert time.monotonic() < deadline, "timed out waiting"
        time.sleep(0.05)


def assert_nothing_half_published(pred: Path) -> None:
    assert not (pred / ".staging").exists()
    assert [p for p in pred.rglob("*") if p.name.endswith(".tmp")] == []
    for folder in pred.iterdir():
        if folder.is_dir():
            assert (folder / "Result.json").is_file() or (folder / "failure.json").is_file()


@pytest.mark.parametrize(
    "sig, to_group, code",
    [(signal.SIGINT, True, 130), (signal.SIGTERM, False, 143)],
    ids=["ctrl-c-to-the-job", "sigterm-to-the-main-process"],
)
def test_signal_stops_the_run_at_once(
    tmp_path: Path,
    sample_task: dict[str, Any],
    warm_keyframes: Path,
    sig: int,
    to_group: bool,
    code: int,
) -> None:
    data = make_data(tmp_path / "data", sample_task)
    pred = tmp_path / "pred"
    with ChatServer(slow_plans(30.0)) as server:
        proc = subprocess.Popen(command(data, pred, server.url), env=environment(tmp_path, warm_keyframes),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                start_new_session=True)  # fmt: skip
        try:
            # both workers are inside a (30 s) GetPlan call: the queue holds the other four
            wait_for(lambda: server.count("GetPlan") >= 2, 240, proc)
            procs = descendants(proc.pid)
            assert len(procs) >= 2, procs
            t0 = time.monotonic()
            if to_group:
                os.killpg(proc.pid, sig)  # what a terminal's Ctrl-C does
            else:
                os.kill(proc.pid, sig)  # what `kill PID`, systemd or a scheduler does
            _, err = proc.communicate(timeout=10)
            elapsed = time.monotonic() - t0
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        print(f"{signal.Signals(sig).name}: the run ended {elapsed:.2f} s after the signal")
        assert elapsed < 10
        assert proc.returncode == code, err
        assert "Traceback" not in err and "interrupted" in err
        time.sleep(0.2)
        assert still_running(procs) == [], "workers outlived the run"
        assert server.count("GetPlan") == 2, "queued samples were started after the signal"
    assert_nothing_half_published(pred)
    assert list(pred.glob("*/Result.json")) == []
    run = json.loads((pred / "run.json").read_text())
    assert run["summary"]["ended"] == "interrupted" and run["summary"]["not_run"] == N_TASKS
    assert not (pred / ".lock").exists()


def test_two_runs_into_one_pred_lose_and_duplicate_nothing(
    tmp_path: Path, sample_task: dict[str, Any], warm_keyframes: Path
) -> None:
    n = 4
    data = make_data(tmp_path / "data", sample_task, n)
    pred = tmp_path / "pred"
    env = environment(tmp_path, warm_keyframes)
    with ChatServer(slow_plans(1.0)) as server:
        first = subprocess.Popen(command(data, pred, server.url), env=env, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True, start_new_session=True)  # fmt: skip
        try:
            wait_for(lambda: server.count("GetPlan") >= 1, 240, first)
            second = subprocess.run(command(data, pred, server.url), env=env, capture_output=True,
                                    text=True, timeout=120)  # fmt: skip
            _, err = first.communicate(timeout=300)
        finally:
            if first.poll() is None:
                os.killpg(first.pid, signal.SIGKILL)
                first.wait()
        assert first.returncode == 0, err
        # the second run says who owns the folder, in one line, and touches nothing
        assert second.returncode == 2
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and "in use by another bench run" in lines[0], second.stderr
        assert f"pid {first.pid}" in lines[0]
    # every sample exactly once, by the first run, every folder complete
    run = json.loads((pred / "run.json").read_text())
    assert len(run["invocations"]) == 1 and run["summary"]["done"] == n
    assert len(list(pred.glob("*/Result.json"))) == n
    for result in pred.glob("*/Result.json"):
        assert {"plan.json", "program.py", "trace.json", "report.html"} <= {
            p.name for p in result.parent.iterdir()
        }
        report = (result.parent / "report.html").read_text(encoding="utf-8")
        assert str(result.parent) in report and ".staging" not in report  # its final folder
    assert_nothing_half_published(pred)
    third = subprocess.run(command(data, pred, "http://127.0.0.1:9/v1"), env=env,
                           capture_output=True, text=True, timeout=120)  # fmt: skip
    assert third.returncode == 0 and f"{n} already finished" in third.stdout, third.stderr
    assert len(json.loads((pred / "run.json").read_text())["invocations"]) == 2
