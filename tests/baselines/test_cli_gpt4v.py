"""``longvil imitate --method gpt4v`` over a real socket: three calls, five frames in the first,
the published sampling parameters in the request bodies."""

from __future__ import annotations

import base64
from pathlib import Path

import cv2
import numpy as np
import pytest

from longvil.cli import main
from longvil.vlm.testing import ChatServer, RecordedRequest, RoleScript
from tests.agent.support import API_KEY, OBJECTS_ARG, VIDEO, files_under
from tests.baselines.support import (
    GPT4V_ACTIONS,
    INSTRUCTION,
    SCENE,
    gpt4v_responder,
    planner_reply,
    read_json,
    result_actions,
)

pytestmark = pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent")


def args(server: ChatServer, out: Path, *extra: str) -> list[str]:
    return [
        "imitate", str(VIDEO), "--objects", OBJECTS_ARG, "--out", str(out), "--method", "gpt4v",
        "--backend", "openai", "--base-url", server.url, "--backoff", "0.01", *extra,
    ]  # fmt: skip


def test_three_calls_five_frames_published_sampling(env: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    with ChatServer(gpt4v_responder) as server:
        assert main(args(server, out)) == 0
        video, scene, planner = server.requests
    assert [video.role, scene.role, planner.role] == ["gpt4v.video", "gpt4v.scene", "gpt4v.planner"]
    # 1. five frames, first and last included, in one call
    assert len(video.image_urls) == 5
    for url in video.image_urls:
        img = cv2.imdecode(np.frombuffer(base64.b64decode(url.split(",", 1)[1]), np.uint8), 1)
        assert img.shape[:2] == (540, 960)  # short side 540 <= 768: sent at full size
    trace = read_json(out / "trace.json")
    assert trace["frames_sent"] == [0, 78, 156, 233, 311]  # of 312 frames
    assert trace["entries"][0]["frames"] == [0, 78, 156, 233, 311]
    # 2. the first frame and the instruction
    assert len(scene.image_urls) == 1 and INSTRUCTION in " ".join(scene.texts)
    assert scene.image_urls[0] == video.image_urls[0]
    assert "<green_cuboid>" in " ".join(scene.texts)  # the object names (objects=given)
    # 3. text only, few-shot: a system message and alternating user / assistant turns
    assert planner.image_urls == []
    speakers = [m["role"] for m in planner.body["messages"]]
    assert speakers[0] == "system" and speakers[-1] == "user" and len(speakers) >= 10
    assert speakers[1:] == ["user", "assistant"] * ((len(speakers) - 2) // 2) + ["user"]
    assert '"<green_cuboid>"' in planner.texts[-1]
    # sampling as published
    for req in (video, scene):
        assert req.body["temperature"] == 1.0 and req.body["max_tokens"] == 200
        assert "top_p" not in req.body
    assert planner.body["temperature"] == 2.0 and planner.body["top_p"] == 0.5
    assert planner.body["max_tokens"] == 500
    assert [(e["temperature"], e["top_p"]) for e in trace["entries"]] == [
        (1.0, None), (1.0, None), (2.0, 0.5),
    ]  # fmt: skip
    # the mapping: Put -> top; left/front cannot be expressed (they come out as top)
    assert result_actions(out) == GPT4V_ACTIONS
    plan = read_json(out / "gpt4v_plan.json")
    assert plan["instruction"] == INSTRUCTION and len(plan["mapping"]) == 16
    assert trace["usage"]["calls"] == 3 and trace["method"] == "gpt4v"
    assert trace["variant"]["sampling"]["task_planner"]["top_p"] == 0.5
    written = {p.name for p in out.iterdir()}
    assert written >= {"Result.json", "trace.json", "gpt4v_plan.json", "frames.png", "report.html"}
    assert "plan.json" not in written  # that name is LongVIL's plan document
    for path in files_under(out, env):
        assert API_KEY.encode() not in path.read_bytes(), path


def test_unreadable_plans_are_asked_again(env: Path, tmp_path: Path) -> None:
    script = RoleScript(
        {
            "gpt4v.video": [INSTRUCTION],
            "gpt4v.scene": [SCENE],
            "gpt4v.planner": [
                "Sure! First grab the block.",
                "```python\n{'task': [}\n```",
                planner_reply(),
            ],
        }
    )
    out = tmp_path / "out"
    with ChatServer(script) as server:
        assert main(args(server, out)) == 0
        assert server.roles() == ["gpt4v.video", "gpt4v.scene", *["gpt4v.planner"] * 3]
    entries = read_json(out / "trace.json")["entries"]
    assert [e["parsed"].get("problem") is not None for e in entries[2:]] == [True, True, False]
    assert result_actions(out) == GPT4V_ACTIONS


def test_planner_gives_up_after_ten_retries(
    env: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = RoleScript(
        {"gpt4v.video": [INSTRUCTION], "gpt4v.scene": [SCENE], "gpt4v.planner": ["no plan"] * 11}
    )
    out = tmp_path / "out"
    with ChatServer(script) as server:
        assert main(args(server, out)) == 2
        assert server.count("gpt4v.planner") == 11  # the first answer and 10 retries
    assert "no readable task sequence after 11 answer(s)" in capsys.readouterr().err
    assert not (out / "Result.json").exists()
    trace = read_json(out / "trace.json")
    assert trace["status"] == "failed" and len(trace["entries"]) == 13


def test_sampling_options_override(env: Path, tmp_path: Path) -> None:
    with ChatServer(gpt4v_responder) as server:
        argv = args(
            server, tmp_path / "out",
            "--method-option", "planner_temperature=0", "--method-option", "analyzer_temperature=0",
            "--method-option", "planner_top_p=1", "--method-option", "frames=3",
        )  # fmt: skip
        assert main(argv) == 0
        video, _, planner = server.requests
    assert len(video.image_urls) == 3 and video.body["temperature"] == 0
    assert planner.body["temperature"] == 0 and planner.body["top_p"] == 1.0
    options = read_json(tmp_path / "out" / "trace.json")["options"]
    assert options["planner_temperature"] == 0 and options["frames"] == 3


def test_invented_objects_and_drawers(env: Path, tmp_path: Path) -> None:
    seq = [
        "Grab(<orange_cube>)", "PickUp(<orange_cube>)", "Put(<orange_cube>, <red_cylinder>)",
        "Release(<orange_cube>)", "Grab(<green_cuboid>)", "Put(<green_cuboid>, <table>)",
        "Release(<green_cuboid>)", "SlideOpen(<drawer_handle>)", "Wave(<hand>)",
    ]  # fmt: skip

    def responder(req: RecordedRequest) -> str:
        return planner_reply(seq) if req.role == "gpt4v.planner" else gpt4v_responder(req)

    out = tmp_path / "out"
    with ChatServer(responder) as server:
        assert main(args(server, out)) == 0
    assert "orange" not in (out / "Result.json").read_text()
    assert result_actions(out) == []  # no drawer in this scene, the table is no object
    notes = read_json(out / "trace.json")["notes"]
    assert any("orange cube" in n for n in notes)
    assert any("'Wave' is not in the action list" in n for n in notes)
    assert any("no drawer" in n for n in notes)


def test_the_installed_command_in_a_fresh_process(env: Path, tmp_path: Path) -> None:
    import os
    import subprocess
    import sys

    from tests.conftest import REPO

    out = tmp_path / "out"
    with ChatServer(gpt4v_responder) as server:
        proc = subprocess.run(
            [sys.executable, "-m", "longvil.cli", *args(server, out)],
            capture_output=True, text=True, cwd=REPO, timeout=120,
            env={**os.environ, "OPENAI_API_KEY": API_KEY, "LONGVIL_CACHE_DIR": str(env)},
        )  # fmt: skip
        assert server.roles() == ["gpt4v.video", "gpt4v.scene", "gpt4v.planner"]
    assert proc.returncode == 0, proc.stderr
    assert "gpt4v: 3 step(s)" in proc.stdout and "model calls: 3" in proc.stdout
    assert result_actions(out) == GPT4V_ACTIONS


def test_the_python_api_runs_a_baseline_as_the_command_line_does(env: Path, tmp_path: Path) -> None:
    """``longvil.imitate(config=PipelineConfig(method="gpt4v", ...))`` goes through the method
    registry as ``longvil imitate --method gpt4v`` does: same calls, same Result.json, no
    LongVIL plan or trace on the returned value."""
    import longvil
    from longvil.config import PipelineConfig, VLMOptions

    out = tmp_path / "api"
    with ChatServer(gpt4v_responder) as server:
        config = PipelineConfig(
            method="gpt4v", backend="openai", vlm=VLMOptions(base_url=server.url, backoff_s=0.01)
        )
        run = longvil.imitate(VIDEO, OBJECTS_ARG.split(","), out, config=config)
        assert server.roles() == ["gpt4v.video", "gpt4v.scene", "gpt4v.planner"]
    assert run.plan is None and run.trace is None
    assert run.result == read_json(out / "Result.json")
    assert result_actions(out) == GPT4V_ACTIONS
    assert run.report.is_file() and read_json(out / "trace.json")["method"] == "gpt4v"
