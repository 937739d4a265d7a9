"""``longvil execute`` in a fresh process (exit codes, JSON fields), and ``imitate --execute``
writing execution.json / execution.mp4 into the run folder and its report."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from longvil.cli import main
from longvil.vlm.testing import ChatServer, RoleScript
from tests.agent.support import API_KEY, KEYFRAMES_ARG, TASK, VIDEO, recorded_getplan_reply
from tests.conftest import REPO
from tests.sim.support import BLOCKS, write_task


def cli(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "longvil.cli", *argv],
        capture_output=True, text=True, cwd=REPO, timeout=300,
    )  # fmt: skip


def test_execute_writes_the_json_and_exits_0(tmp_path: Path) -> None:
    task = write_task(tmp_path)
    result = tmp_path / "Result.json"
    result.write_text(json.dumps({"code": BLOCKS["code"][:2]}), encoding="utf-8")
    out = tmp_path / "exec.json"
    proc = cli("execute", "--task", str(task), "--program", str(result), "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "ok=true matches_symbolic=true" in proc.stdout
    data = json.loads(out.read_text())
    assert data["ok"] is True and data["matches_symbolic"] is True and data["errors"] == []
    assert data["physical"]["objects"]["orange cube"] == {
        **data["physical"]["objects"]["orange cube"],
        "support": "on",
        "ref": "red cylinder",
    }
    assert data["symbolic"]["objects"]["orange cube"]["support"] == "on"
    assert data["actions"] == {"planned": 2, "executed": 2}


def test_execute_bad_input_exits_2_with_one_line(tmp_path: Path) -> None:
    task = write_task(tmp_path)
    prog = tmp_path / "p.py"
    prog.write_text("p=getpos('golden banana')\nmoveto(p)\npick()\n", encoding="utf-8")
    out = tmp_path / "exec.json"
    proc = cli("execute", "--task", str(task), "--program", str(prog), "--json", str(out))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "unknown object 'golden banana'" in proc.stderr
    data = json.loads(out.read_text())  # written all the same: it says why
    assert data["ok"] is False and data["errors"][0]["kind"] == "unknown_object"
    # a missing program, a task without positions
    proc = cli("execute", "--task", str(task), "--program", str(tmp_path / "nope.json"))
    assert proc.returncode == 2 and "no such file" in proc.stderr and "Traceback" not in proc.stderr
    (tmp_path / "bare").mkdir()
    bare = write_task(tmp_path / "bare", {**BLOCKS, "positions": {}})
    proc = cli("execute", "--task", str(bare), "--program", str(prog))
    assert proc.returncode == 2 and "no position" in proc.stderr and "Traceback" not in proc.stderr


def test_an_impossible_step_exits_0_with_ok_false(tmp_path: Path) -> None:
    task = write_task(tmp_path)
    prog = tmp_path / "p.py"
    prog.write_text("open()\n", encoding="utf-8")
    out = tmp_path / "exec.json"
    proc = cli("execute", "--task", str(task), "--program", str(prog), "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    assert data["ok"] is False and data["errors"][0]["kind"] == "precondition"
    assert "ok=false" in proc.stdout


@pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent")
def test_imitate_execute_writes_execution_files_into_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", API_KEY)
    monkeypatch.setenv("LONGVIL_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "run"
    with ChatServer(RoleScript({"GetPlan": [recorded_getplan_reply()]})) as server:
        argv = [
            "imitate", str(VIDEO), "--task", str(TASK), "--out", str(out), "--backend", "openai",
            "--base-url", server.url, "--keyframes", KEYFRAMES_ARG, "--ablation", "A", "--execute",
        ]  # fmt: skip
        assert main(argv) == 0
    data = json.loads((out / "execution.json").read_text())
    assert data["ok"] is True and data["matches_symbolic"] is True, data["errors"]
    assert (out / "execution.mp4").stat().st_size > 10_000
    report = (out / "report.html").read_text()
    assert "Execution on a simulated arm" in report and "<video" in report


def test_imitate_execute_needs_positions(tmp_path: Path) -> None:
    rc = main(["imitate", str(VIDEO), "--objects", "red cylinder", "--out", str(tmp_path / "o"),
               "--execute"])  # fmt: skip
    assert rc == 2
    bare = write_task(tmp_path, {**BLOCKS, "positions": {}})
    rc = main(["imitate", str(VIDEO), "--task", str(bare), "--out", str(tmp_path / "o"),
               "--execute"])  # fmt: skip
    assert rc == 2
    assert not (tmp_path / "o").exists()
