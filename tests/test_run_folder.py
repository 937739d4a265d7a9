"""``imitate --out OUT`` publishes OUT whole: a failed run leaves a folder marked failed (no
Result.json, failure.json saying why, the trace), never a lone trace.json beside an earlier
run's Result.json; a user's own files in OUT are kept."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from longvil.cli import main
from longvil.vlm.testing import ChatServer, Fault, RoleScript
from tests.agent.support import API_KEY, KEYFRAMES_ARG, OBJECTS_ARG, VIDEO, plan_json

pytestmark = pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent")


def imitate_args(url: str, out: Path) -> list[str]:
    return ["imitate", str(VIDEO), "--objects", OBJECTS_ARG, "--out", str(out),
            "--backend", "openai", "--base-url", url, "--keyframes", KEYFRAMES_ARG,
            "--backoff", "0.01", "--retries", "0"]  # fmt: skip


@pytest.fixture
def env(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", API_KEY)
    monkeypatch.setenv("LONGVIL_CACHE_DIR", str(tmp_path / "cache"))


def test_a_failed_imitate_marks_out_failed_and_drops_the_old_result(
    env: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from tests.agent.test_cli_imitate import GT, verifier

    out = tmp_path / "out"
    with ChatServer(lambda r: plan_json(GT) if r.role == "GetPlan" else verifier(r, GT)) as server:
        assert main(imitate_args(server.url, out)) == 0
    assert (out / "Result.json").is_file() and (out / "report.html").is_file()
    (out / "notes.txt").write_text("mine")  # the user's own file in OUT
    capsys.readouterr()
    with ChatServer(RoleScript({"GetPlan": [Fault(500, {}, "internal error")]})) as server:
        assert main([*imitate_args(server.url, out), "--no-cache"]) == 2
    assert "HTTP 500" in capsys.readouterr().err
    names = {p.name for p in out.iterdir()}
    assert "Result.json" not in names and "plan.json" not in names  # no stale result
    failure = json.loads((out / "failure.json").read_text())
    assert "HTTP 500" in failure["error"] and failure["kind"] == "input"
    trace = json.loads((out / "trace.json").read_text())
    assert trace["status"] == "failed"
    assert (out / "notes.txt").read_text() == "mine"
    assert "failed" in (out / "report.html").read_text()
    assert str(out) in (out / "report.html").read_text()  # names OUT, not its staging folder
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_a_run_folder_is_replaced_whole(tmp_path: Path) -> None:
    from longvil.run_folder import staged_run

    out = tmp_path / "out"
    with staged_run(out) as stage:
        (stage / "Result.json").write_text("{}")
        (stage / "trace.json").write_text("{}")
        assert not out.exists()  # nothing visible until the run ends
    assert sorted(p.name for p in out.iterdir()) == ["Result.json", "trace.json"]
    with pytest.raises(RuntimeError), staged_run(out) as stage:
        (stage / "trace.json").write_text('{"status": "failed"}')
        raise RuntimeError("boom")
    assert sorted(p.name for p in out.iterdir()) == ["failure.json", "trace.json"]
    assert json.loads((out / "failure.json").read_text())["kind"] == "internal"
    assert list(tmp_path.iterdir()) == [out]
