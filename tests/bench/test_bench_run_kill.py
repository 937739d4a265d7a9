"""`longvil bench run` survives SIGKILL: a killed run, restarted, ends exactly as an uninterrupted
run, and no partial file is ever left behind.  The real CLI runs in a subprocess against an
OpenAI-compatible server on 127.0.0.1 (scripted replies, deterministic)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from longvil.vlm.testing import ChatServer, RecordedRequest
from tests.agent.support import API_KEY, VIDEO, pick_place, plan_json, steps_header
from tests.conftest import write_json

pytestmark = pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent")

GT = [
    pick_place("green cuboid", "front", "blue hexagonalprism", [43, 75]),
    pick_place("purple triangularprism", "left", "blue hexagonalprism", [138, 169]),
    pick_place("red cylinder", "top", "blue hexagonalprism", [225, 255]),
]
N_TASKS = 5


def responder(req: RecordedRequest) -> str:
    if req.role == "GetPlan":
        return plan_json(GT)
    numbers = steps_header(req.steps)
    if req.role == "TemporalVerify":
        return json.dumps(
            {"verdicts": [{"step": n, "answer": "yes", "explanation": "ok"} for n in numbers]}
        )
    rows = []
    for n in numbers:
        a = GT[n - 1].atomic()
        rows.append(
            {"step": n, "object": a[0].obj, "reference": a[1].obj, "relation": str(a[1].rel)}
        )
    return json.dumps({"relations": rows})


def make_data(root: Path, sample_task: dict[str, Any]) -> Path:
    for k in range(N_TASKS):
        tid = f"level2_{k}_blockmanipulation_5"
        t = dict(sample_task, id=tid, clean=f"./{tid}_clean.mp4")
        t.pop("complex")
        d = write_json(root / "level2" / tid / f"{tid}.json", t).parent
        os.symlink(VIDEO, d / f"{tid}_clean.mp4")
    return root


def command(data: Path, pred: Path, url: str) -> list[str]:
    exe = Path(sys.executable).with_name("longvil")
    return [str(exe), "bench", "run", "--data", str(data), "--out", str(pred), "--backend", "openai",
            "--base-url", url, "--no-progress", "--backoff", "0.01"]  # fmt: skip


def outputs(pred: Path) -> dict[str, bytes]:
    """What a run produced that must not depend on timing: results, plans and programs."""
    keep = ("Result.json", "plan.json", "program.py")
    return {
        str(p.relative_to(pred)): p.read_bytes() for p in sorted(pred.rglob("*")) if p.name in keep
    }


def partial_files(pred: Path) -> list[Path]:
    return [p for p in pred.rglob("*") if ".staging" in p.parts or p.name.endswith(".tmp")]


def test_sigkill_then_restart_equals_uninterrupted(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    data = make_data(tmp_path / "data", sample_task)
    env = dict(os.environ, OPENAI_API_KEY=API_KEY, LONGVIL_CACHE_DIR=str(tmp_path / "cache"))
    with ChatServer(responder) as server:
        ref = tmp_path / "uninterrupted"
        subprocess.run(
            command(data, ref, server.url), env=env, check=True, capture_output=True, timeout=600
        )
        assert len(list(ref.glob("*/Result.json"))) == N_TASKS

        pred = tmp_path / "killed"
        proc = subprocess.Popen(command(data, pred, server.url), env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)  # fmt: skip
        deadline = time.monotonic() + 300
        while len(list(pred.glob("*/Result.json"))) < 2 and time.monotonic() < deadline:
            assert proc.poll() is None, "the run ended before it could be killed"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        done_before = len(list(pred.glob("*/Result.json")))
        assert 2 <= done_before < N_TASKS, "killed mid-way"
        # Whatever the kill interrupted is invisible: folders under PRED are complete or absent.
        for folder in pred.iterdir():
            if folder.is_dir() and folder.name != ".staging":
                assert (folder / "Result.json").is_file() or (folder / "failure.json").is_file()

        done = subprocess.run(command(data, pred, server.url), env=env, check=True,
                              capture_output=True, text=True, timeout=600)  # fmt: skip
    # The restart skipped what was finished, and ends exactly as the uninterrupted run, with no
    # partial files left.
    assert f"{done_before} already finished" in done.stdout
    assert outputs(pred) == outputs(ref)
    assert partial_files(pred) == []
    run = json.loads((pred / "run.json").read_text())
    assert run["summary"]["samples"] == N_TASKS and run["config"]["method"] == "longvil"
    assert API_KEY not in (pred / "run.json").read_text()
