"""``longvil imitate`` over a real socket: an OpenAI-compatible server on 127.0.0.1, the official
SDK, the shared sample video.  Calls are counted at the server."""

from __future__ import annotations

import base64
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from longvil.cli import main
from longvil.vlm.testing import ChatServer, Fault, RecordedRequest, RoleScript
from tests.agent.support import (
    API_KEY,
    KEYFRAMES_ARG,
    OBJECTS,
    OBJECTS_ARG,
    RECORDED_KEYFRAMES,
    TASK,
    VIDEO,
    files_under,
    pick_place,
    plan_json,
    recorded_getplan_reply,
    steps_header,
)
from tests.conftest import REPO

pytestmark = pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent")

GT = [
    pick_place("green cuboid", "front", "blue hexagonalprism", [43, 75]),
    pick_place("purple triangularprism", "left", "blue hexagonalprism", [138, 169]),
    pick_place("red cylinder", "top", "blue hexagonalprism", [225, 255]),
]
GT_ACTIONS = [str(a) for s in GT for a in s.atomic()]


def args(server: ChatServer, out: Path, *extra: str) -> list[str]:
    return [
        "imitate", str(VIDEO), "--objects", OBJECTS_ARG, "--out", str(out),
        "--backend", "openai", "--base-url", server.url, "--keyframes", KEYFRAMES_ARG,
        "--backoff", "0.01", *extra,
    ]  # fmt: skip


@pytest.fixture
def env(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    cache = tmp_path / "cache"
    monkeypatch.setenv("OPENAI_API_KEY", API_KEY)
    monkeypatch.setenv("LONGVIL_CACHE_DIR", str(cache))
    return cache


def verifier(req: RecordedRequest, plan: list[Any], relations: dict[int, str] | None = None) -> str:
    """A verifier that agrees with ``plan`` (or sees ``relations`` instead)."""
    numbers = steps_header(req.steps)
    if req.role == "TemporalVerify":
        return json.dumps(
            {"verdicts": [{"step": n, "answer": "yes", "explanation": "matches"} for n in numbers]}
        )
    out = []
    for n in numbers:
        acts = plan[n - 1].atomic()
        rel = (relations or {}).get(n, str(acts[1].rel))
        out.append({"step": n, "object": acts[0].obj, "reference": acts[1].obj, "relation": rel})
    return json.dumps({"relations": out})


def result_actions(out: Path) -> list[str]:
    from longvil.program.compile import actions_of_text
    from longvil.program.dsl import join_blocks

    located, error = actions_of_text(
        join_blocks(json.loads((out / "Result.json").read_text())["code"])
    )
    assert error is None
    return [str(la.action) for la in located]


def test_ablation_a_with_the_recorded_gpt4o_reply(
    env: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    with ChatServer(RoleScript({"GetPlan": [recorded_getplan_reply()]})) as server:
        assert main(args(server, out, "--ablation", "A")) == 0
        assert server.roles() == ["GetPlan"]
        req = server.requests[0]
    # exactly the reply's three pick-and-place actions
    assert result_actions(out) == [
        "pick('green cuboid')", "place('purple triangularprism','front')",
        "pick('purple triangularprism')", "place('blue hexagonalprism','left')",
        "pick('red cylinder')", "place('blue hexagonalprism','top')",
    ]  # fmt: skip
    result = json.loads((out / "Result.json").read_text())
    assert len(result["code"]) == 3 and len(result["action_sequences"]) == 3
    assert result["action_sequences"][0].startswith(
        "A hand picks up the green cuboid and then places it in front of the purple triangularprism. (Frames 43,75) ["
    )
    # the request carries the keyframe images, each labelled with its frame number
    assert req.frame_labels == RECORDED_KEYFRAMES
    assert len(req.image_urls) == len(RECORDED_KEYFRAMES)
    jpeg = base64.b64decode(req.image_urls[1].split(",", 1)[1])
    img = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (432, 768, 3)
    assert "wrote" in capsys.readouterr().out


def test_default_pipeline_over_http_counts_and_trace(env: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    with ChatServer(lambda r: plan_json(GT) if r.role == "GetPlan" else verifier(r, GT)) as server:
        assert main(args(server, out)) == 0
        roles = server.roles()
        images = {
            r.role: [len(q.image_urls) for q in server.requests if q.role == r.role]
            for r in server.requests
        }
    assert sorted(roles) == sorted(["GetPlan"] + ["TemporalVerify"] * 3 + ["SpatialVerify"] * 3)
    assert len(roles) <= 2 * 3 + 4
    assert images["TemporalVerify"] == [2, 2, 2] and images["SpatialVerify"] == [1, 1, 1]
    assert result_actions(out) == GT_ACTIONS
    trace = json.loads((out / "trace.json").read_text())
    assert (
        trace["status"] == "ok"
        and trace["usage"]["calls"] == 7
        and trace["usage"]["http_attempts"] == 7
    )
    calls = [e for e in trace["entries"] if e["request_hash"]]
    assert {e["endpoint"] for e in calls} == {server.url}
    assert all(
        e["model"] == "gpt-4o" and e["latency_s"] > 0 and e["prompt_tokens"] > 0 for e in calls
    )


def test_batched_http_calls_at_most_five(env: Path, tmp_path: Path) -> None:
    wrong = [GT[0], GT[1], pick_place("red cylinder", "left", "blue hexagonalprism", [225, 255])]

    def responder(r: RecordedRequest) -> str | Fault:
        if r.role == "GetPlan":
            return plan_json(wrong)
        if r.role == "CorrectPlan":
            return json.dumps({"steps": [{"step": 3, "type": "pick_place", "object": "red cylinder",
                                          "relation": "top", "reference": "blue hexagonalprism"}]})  # fmt: skip
        if r.role == "GenerateCode":
            return "\n".join(
                f"<begin_code>\n{b}\n<end_code>" for b in ["pick()", "place()", "open()"]
            )
        return verifier(r, wrong, {3: "top"})

    out = tmp_path / "out"
    with ChatServer(responder) as server:
        assert main(args(server, out, "--batched", "--codegen", "vlm")) == 0
        assert server.count() == 5
        assert sorted(server.roles()) == sorted(
            ["GetPlan", "TemporalVerify", "SpatialVerify", "CorrectPlan", "GenerateCode"]
        )
    # no call left for CorrectCode: the wrong blocks were compiled from the corrected plan
    assert result_actions(out) == GT_ACTIONS


def test_warm_cache_makes_no_http_call(env: Path, tmp_path: Path) -> None:
    with ChatServer(lambda r: plan_json(GT) if r.role == "GetPlan" else verifier(r, GT)) as server:
        assert main(args(server, tmp_path / "a")) == 0
        cold = server.count()
        assert main(args(server, tmp_path / "b")) == 0
        assert server.count() == cold == 7  # zero HTTP requests the second time
    warm = json.loads((tmp_path / "b" / "trace.json").read_text())["usage"]
    assert warm["calls"] == 7 and warm["cached_calls"] == 7 and warm["http_attempts"] == 0
    assert (tmp_path / "a" / "Result.json").read_text() == (
        tmp_path / "b" / "Result.json"
    ).read_text()
    # sampling bypasses the cache
    with ChatServer(RoleScript({"GetPlan": [plan_json(GT)] * 2})) as server:
        for out in ("c", "d"):
            assert (
                main(args(server, tmp_path / out, "--ablation", "A", "--temperature", "0.7")) == 0
            )
        assert server.count() == 2
    # every call's trace entry says what it was sampled with
    entries = json.loads((tmp_path / "d" / "trace.json").read_text())["entries"]
    calls = [e for e in entries if e.get("request_hash")]
    assert calls and all(e["temperature"] == 0.7 and "top_p" not in e for e in calls), calls
    assert all(isinstance(e["max_tokens"], int) for e in calls)
    entries = json.loads((tmp_path / "b" / "trace.json").read_text())["entries"]
    assert all(e["temperature"] == 0.0 for e in entries if e.get("request_hash"))


def test_429_then_success_is_retried(env: Path, tmp_path: Path) -> None:
    script = RoleScript(
        {"GetPlan": [Fault(429, {"Retry-After": "0"}, "rate limited"), plan_json(GT)]}
    )
    with ChatServer(script) as server:
        assert main(args(server, tmp_path / "out", "--ablation", "A")) == 0
        assert server.roles() == ["GetPlan", "GetPlan"]
    trace = json.loads((tmp_path / "out" / "trace.json").read_text())
    assert trace["entries"][0]["http_attempts"] == 2


def cli(argv: list[str], env_extra: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "longvil.cli", *argv],
        capture_output=True, text=True, cwd=REPO, timeout=120, env={**os.environ, **env_extra},
    )  # fmt: skip


def test_five_500s_fail_the_video_with_one_clear_error(env: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    with ChatServer(RoleScript({"GetPlan": [Fault(500, {}, "internal error")] * 5})) as server:
        proc = cli(args(server, out), {"OPENAI_API_KEY": API_KEY, "LONGVIL_CACHE_DIR": str(env)})
        assert server.count() == 5
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert lines[0].startswith("longvil: error: GetPlan: gpt-4o at http://127.0.0.1:")
    assert "failed after 5 attempts: HTTP 500: internal error" in lines[0]
    assert not (out / "Result.json").exists()
    trace = json.loads((out / "trace.json").read_text())
    assert trace["status"] == "failed" and "HTTP 500" in trace["error"]


def test_non_json_replies_use_the_sentence_parser_or_fail_clearly(
    env: Path, tmp_path: Path
) -> None:
    sentences = "\n".join(s.sentence() for s in GT)  # the paper's format, no JSON
    with ChatServer(lambda r: sentences if r.role == "GetPlan" else "Yes." if r.role == "TemporalVerify"
                    else "The {} is {} the blue hexagonal prism.".format(
                        *{"1": ("green cuboid", "in front of"), "2": ("purple triangular prism", "to the left of"),
                          "3": ("red cylinder", "on top of")}[r.steps])) as server:  # fmt: skip
        assert main(args(server, tmp_path / "ok")) == 0
        assert "CorrectPlan" not in server.roles()
    assert result_actions(tmp_path / "ok") == GT_ACTIONS
    with ChatServer(RoleScript({"GetPlan": ["I am not able to analyse these images."]})) as server:
        # (the same request is in the cache by now: ask the server again)
        proc = cli(args(server, tmp_path / "bad", "--no-cache"), {"OPENAI_API_KEY": API_KEY})
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert (
        proc.stderr.strip()
        == "longvil: error: GetPlan: the reply holds no JSON plan and no action sentence"
    )


def test_invented_object_never_reaches_the_program(env: Path, tmp_path: Path) -> None:
    plan = (
        "A hand picks up the orange cube and then places it to the left of the red cylinder. (Frames 43,75) [x]\n"
        + "\n".join(s.sentence() for s in GT[1:])
    )

    def responder(r: RecordedRequest) -> str:
        if r.role == "GetPlan":
            return plan
        if r.role == "CorrectPlan":
            return "A hand picks up the orange cube and then places it behind the green cuboid."
        return verifier(r, [None, *GT[1:]])

    out = tmp_path / "out"
    with ChatServer(responder) as server:
        assert main(args(server, out)) == 0
    written = (
        json.dumps(json.loads((out / "Result.json").read_text())) + (out / "program.py").read_text()
    )
    assert "orange" not in written
    assert result_actions(out) == GT_ACTIONS[2:]
    plan_doc = json.loads((out / "plan.json").read_text())
    assert plan_doc["steps"][0]["status"] == "rejected"
    assert "orange cube" in plan_doc["steps"][0]["problems"][0]


def test_api_key_never_written(env: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"

    def responder(r: RecordedRequest) -> str | Fault:
        assert r.headers["authorization"] == f"Bearer {API_KEY}"  # it is sent ...
        if r.role == "GetPlan":
            return plan_json(
                [
                    GT[0],
                    pick_place(
                        "purple triangularprism", "right", "blue hexagonalprism", [138, 169]
                    ),
                    GT[2],
                ]
            )
        if r.role == "CorrectPlan":
            return plan_json(GT)
        if r.role == "GenerateCode":
            return json.dumps({"blocks": [{"block": 1, "code": "pick()"}]})
        if r.role == "CorrectCode":
            return json.dumps(
                {"blocks": [{"block": n, "code": "place()"} for n in steps_header(r.steps)]}
            )
        if r.role == "CodeVerify":
            return json.dumps({"verdicts": []})
        return verifier(r, GT)

    with ChatServer(responder) as server:
        assert main(args(server, out, "--codegen", "vlm", "--code-verify", "vlm")) == 0
        assert server.count() >= 8
    # ... but never written: not in the outputs, the trace, the cache
    written = files_under(out, env)
    assert {p.name for p in written} >= {
        "Result.json",
        "plan.json",
        "program.py",
        "trace.json",
        "cache.sqlite",
    }
    secret = API_KEY.encode()
    for path in written:
        data = path.read_bytes()
        assert secret not in data and b"SECRET-7f3a9c2e1b5d" not in data, path
    # an error that echoes the key is scrubbed before it is shown or written
    bad = tmp_path / "bad"
    with ChatServer(
        RoleScript({"GetPlan": [Fault(401, {}, f"Incorrect API key provided: {API_KEY}.")]})
    ) as server:
        proc = cli(
            args(server, bad, "--no-cache"),
            {"OPENAI_API_KEY": API_KEY, "LONGVIL_CACHE_DIR": str(env)},
        )
    assert proc.returncode == 2 and API_KEY not in proc.stderr and "HTTP 401" in proc.stderr
    for path in files_under(bad, env):
        assert secret not in path.read_bytes(), path


def test_task_file_gives_only_the_object_list(env: Path, tmp_path: Path) -> None:
    """Ground truth in the sample never reaches a request or an output."""
    sample = json.loads(TASK.read_text())
    sample["action_sequences"] = ["pick('LEAKED-ACTION')"]
    sample["code"] = ["LEAKED-CODE"]
    sample["positions"]["green cuboid"]["note"] = "LEAKED-POSITION"
    task = tmp_path / "task.json"
    task.write_text(json.dumps(sample))
    out = tmp_path / "out"
    with ChatServer(RoleScript({"GetPlan": [plan_json(GT)]})) as server:
        argv = args(server, out, "--ablation", "A")
        i = argv.index("--objects")
        argv[i : i + 2] = ["--task", str(task)]
        assert main(argv) == 0
        sent = json.dumps([r.body for r in server.requests])
    assert "LEAKED" not in sent and all(o in sent for o in OBJECTS)
    for path in files_under(out):
        assert b"LEAKED" not in path.read_bytes()


def test_bad_options_fail_clearly(env: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                  monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    base = [
        "imitate",
        str(VIDEO),
        "--objects",
        OBJECTS_ARG,
        "--out",
        str(tmp_path / "o"),
        "--keyframes",
        KEYFRAMES_ARG,
    ]

    def fails(argv: list[str], *needles: str) -> None:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and err.startswith("longvil: error: "), err
        for n in needles:
            assert n in err, err

    fails([*base, "--backend", "nonesuch"], "unknown backend 'nonesuch'", "openai")
    fails([*base, "--role", "Planner=openai"], "unknown role 'Planner'")
    fails([*base, "--keyframes", "0,9999"], "outside the video")
    fails(
        ["imitate", str(tmp_path / "none.mp4"), "--objects", "a", "--out", str(tmp_path / "o")],
        "no such video",
    )
    fails([*base[:2], "--task", str(tmp_path / "none.json"), *base[4:]], "cannot read")
    monkeypatch.delenv("OPENAI_API_KEY")
    fails([*base, "--preset", "gpt-4o"], "set the environment variable OPENAI_API_KEY")


def test_default_keyframes_from_hand_speed(env: Path, tmp_path: Path, keyframe_cache: Path) -> None:
    """Without --keyframes the hand-speed keyframes are used (extracted once per session)."""
    import shutil

    env.mkdir(parents=True, exist_ok=True)
    shutil.copy(keyframe_cache / "cache.sqlite", env / "cache.sqlite")
    assert {p.name for p in (keyframe_cache / "kf_out").iterdir()} >= {
        "keyframes.json",
        "speed_plot.png",
        "contact_sheet.png",
    }
    out = tmp_path / "out"
    with ChatServer(lambda r: plan_json(GT) if r.role == "GetPlan" else verifier(r, GT)) as server:
        argv = args(server, out)
        i = argv.index("--keyframes")
        del argv[i : i + 2]
        assert main(argv) == 0
        getplan = next(r for r in server.requests if r.role == "GetPlan")
    plan = json.loads((out / "plan.json").read_text())
    assert plan["keyframes"]["source"] == "hands:auto"
    assert getplan.frame_labels == plan["keyframes_used"] == plan["keyframes"]["final"]
    assert len(getplan.image_urls) == len(plan["keyframes_used"]) >= 4
    assert result_actions(out) == GT_ACTIONS


def test_a_trace_replays_offline(env: Path, tmp_path: Path) -> None:
    wrong = [
        GT[0],
        pick_place("purple triangularprism", "right", "blue hexagonalprism", [138, 169]),
        GT[2],
    ]

    def responder(r: RecordedRequest) -> str:
        if r.role == "GetPlan":
            return plan_json(wrong)
        if r.role == "CorrectPlan":
            return plan_json(GT)
        return verifier(r, wrong, {2: "left"})

    with ChatServer(responder) as server:
        assert main(args(server, tmp_path / "live")) == 0
    replay = [
        "imitate", str(VIDEO), "--objects", OBJECTS_ARG, "--out", str(tmp_path / "replayed"),
        "--keyframes", KEYFRAMES_ARG, "--backend", "replay", "--replay", str(tmp_path / "live" / "trace.json"),
    ]  # fmt: skip
    assert main(replay) == 0  # no server now
    live = json.loads((tmp_path / "live" / "Result.json").read_text())
    assert json.loads((tmp_path / "replayed" / "Result.json").read_text()) == live
    assert result_actions(tmp_path / "replayed") == GT_ACTIONS
    # a different request is not in the transcript: it fails, naming the role
    assert main([*replay[:-4], "--ablation", "A", "--max-side", "256", *replay[-4:]]) == 2
