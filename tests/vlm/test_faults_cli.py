"""Fault injection through the real command line: ``longvil imitate`` and a small ``bench run``
against the local OpenAI-compatible server, credentials in ``--base-url``, a server that echoes
them and the key.  Each fault ends in one clear error for its video, the other samples go on, and
the key's, the password's and the query secret's values are in no file under the output, the
cache or the logs (every file grepped)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from longvil.vlm.testing import ChatServer, Drip, Item, RawBody, RecordedRequest
from tests.agent.support import (
    KEYFRAMES_ARG,
    OBJECTS_ARG,
    VIDEO,
    files_under,
    pick_place,
    plan_json,
    steps_header,
)
from tests.conftest import REPO, write_json

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent"),
]

KEY = "sk-cli-fault-KEY-e41f09b2c3"
PASSWORD = "pw-CliFault-71ab"
QUERY_SECRET = "qs-CliFault-3390"
SECRETS = (KEY, PASSWORD, QUERY_SECRET)

GT = [
    pick_place("green cuboid", "front", "blue hexagonalprism", [43, 75]),
    pick_place("purple triangularprism", "left", "blue hexagonalprism", [138, 169]),
    pick_place("red cylinder", "top", "blue hexagonalprism", [225, 255]),
]


class EchoingServer:
    """Agrees with GT, and repeats every credential it was sent in each reply; the first
    ``faulty`` GetPlan requests get ``faults`` instead (in turn)."""

    def __init__(self, faults: list[Item] | None = None) -> None:
        self.faults = list(faults or [])
        self.lock = threading.Lock()

    def __call__(self, req: RecordedRequest) -> Item:
        if req.role == "GetPlan":
            with self.lock:
                if self.faults:
                    return self.faults.pop(0)
            return plan_json(GT)
        numbers = steps_header(req.steps)
        if req.role == "TemporalVerify":
            note = f"matches (you sent {req.credentials})"
            verdicts = [{"step": n, "answer": "yes", "explanation": note} for n in numbers]
            return json.dumps({"verdicts": verdicts})
        rows = []
        for n in numbers:
            a = GT[n - 1].atomic()
            rows.append(
                {"step": n, "object": a[0].obj, "reference": a[1].obj, "relation": str(a[1].rel)}
            )
        return json.dumps({"relations": rows})


def secret_url(server: ChatServer) -> str:
    return f"http://bob:{PASSWORD}@127.0.0.1:{server.port}/v1?api-key={QUERY_SECRET}&v=1"


def run(argv: list[str], cache: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "OPENAI_API_KEY": KEY, "LONGVIL_CACHE_DIR": str(cache)}
    return subprocess.run(
        [sys.executable, "-m", "longvil.cli", *argv],
        capture_output=True, text=True, cwd=REPO, timeout=300, env=env,
    )  # fmt: skip


def assert_no_secret(proc: subprocess.CompletedProcess[str], *roots: Path) -> None:
    logs = proc.stdout + proc.stderr
    for s in SECRETS:
        assert s not in logs, s
    written = [r for r in roots if r.is_file()] + files_under(*(r for r in roots if r.is_dir()))
    assert written
    for path in written:
        data = path.read_bytes()
        for s in SECRETS:
            assert s.encode() not in data, (s, path)


def test_imitate_with_credentials_and_an_echoing_server_writes_no_secret(tmp_path: Path) -> None:
    out, cache = tmp_path / "out", tmp_path / "cache"
    with ChatServer(EchoingServer()) as server:
        proc = run(
            ["-v", "imitate", str(VIDEO), "--objects", OBJECTS_ARG, "--out", str(out),
             "--backend", "openai", "--base-url", secret_url(server), "--keyframes",
             KEYFRAMES_ARG, "--backoff", "0.01"],
            cache,
        )  # fmt: skip
        sent = server.requests[0].credentials
    assert proc.returncode == 0, proc.stderr
    assert PASSWORD in sent and QUERY_SECRET in sent  # they were sent, and echoed back ...
    trace = json.loads((out / "trace.json").read_text())
    assert trace["config"]["vlm"]["base_url"] == (
        f"http://***@127.0.0.1:{server.port}/v1?api-key=***&v=1"
    )
    assert any("you sent bob:*** api-key=***" in (e.get("reply") or "") for e in trace["entries"])
    assert_no_secret(proc, out, cache)  # ... but never written, nor logged (-v: debug logs)


def test_imitate_non_json_200_is_retried_then_one_clear_error_in_the_trace(tmp_path: Path) -> None:
    out, cache = tmp_path / "out", tmp_path / "cache"
    html = RawBody(f"<html>proxy error {KEY}</html>".encode(), content_type="text/html")
    with ChatServer(EchoingServer([html, html])) as server:
        proc = run(
            ["imitate", str(VIDEO), "--objects", OBJECTS_ARG, "--out", str(out), "--backend",
             "openai", "--base-url", server.url, "--keyframes", KEYFRAMES_ARG, "--backoff",
             "0.01", "--retries", "1"],
            cache,
        )  # fmt: skip
        assert server.count("GetPlan") == 2
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "failed after 2 attempts: HTTP 200 with a body that is not JSON (text/html" in lines[0]
    trace = json.loads((out / "trace.json").read_text())
    assert trace["status"] == "failed" and "not JSON" in trace["error"]
    assert_no_secret(proc, out, cache)


def make_data(root: Path, sample_task: dict[str, Any], n: int) -> list[str]:
    ids = []
    for k in range(n):
        tid = f"level2_{k}_blockmanipulation_5"
        t = dict(sample_task, id=tid, clean=f"./{tid}_clean.mp4")
        t.pop("complex")
        d = write_json(root / "level2" / tid / f"{tid}.json", t).parent
        os.symlink(VIDEO, d / f"{tid}_clean.mp4")
        ids.append(tid)
    return ids


def test_bench_run_one_faulty_sample_the_others_go_on_no_secret_anywhere(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    data, pred, cache = tmp_path / "data", tmp_path / "pred", tmp_path / "cache"
    ids = make_data(data, sample_task, 2)
    # the first sample's GetPlan: a drip past --timeout, then a body that is not JSON
    faults: list[Item] = [Drip(plan_json(GT), 0.5), RawBody(b"{not json " + KEY.encode())]
    with ChatServer(EchoingServer(faults)) as server:
        started = time.monotonic()
        proc = run(
            ["-v", "bench", "run", "--data", str(data), "--out", str(pred), "--backend", "openai",
             "--base-url", secret_url(server), "--no-progress", "--backoff", "0.01",
             "--retries", "1", "--timeout", "2"],
            cache,
        )  # fmt: skip
        elapsed = time.monotonic() - started
        report = tmp_path / "report.html"
        shown = run(["report", str(pred), "--data", str(data), "--out", str(report)], cache)
    assert proc.returncode == 0, proc.stderr
    assert "2 video(s): 1 run, 0 already finished, 1 failed" in proc.stdout
    failure = json.loads((pred / f"{ids[0]}_clean" / "failure.json").read_text())
    assert "failed after 2 attempts: HTTP 200 with a body that is not JSON" in failure["error"]
    assert failure["kind"] == "input" and failure["traceback"] == ""
    for tid in ids[1:]:
        assert (pred / f"{tid}_clean" / "Result.json").is_file()
    assert elapsed < 120  # the drip held its call for --timeout, not for the whole body
    record = json.loads((pred / "run.json").read_text())
    assert f"http://***@127.0.0.1:{server.port}/v1?api-key=***&v=1" in record["command"]
    assert record["config"]["pipeline"]["vlm"]["base_url"].startswith("http://***@127.0.0.1:")
    assert shown.returncode == 0, shown.stderr
    assert f"http://***@127.0.0.1:{server.port}/v1?api-key=***" in report.read_text()
    assert_no_secret(proc, pred, cache, report)
    assert_no_secret(shown, report)
