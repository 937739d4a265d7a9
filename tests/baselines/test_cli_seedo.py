"""``longvil imitate --method seedo`` over a real socket: an OpenAI-compatible server on
127.0.0.1, the official SDK, the shared sample video, real hand tracking.  Calls are counted at
the server."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from longvil.cli import main
from longvil.vlm.testing import ChatServer, RecordedRequest
from tests.agent.support import API_KEY, OBJECTS_ARG, VIDEO, files_under
from tests.baselines.support import GT_ACTIONS, SeeDoResponder, read_json, result_actions

pytestmark = pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent")

#: SeeDo's keyframes of the sample (left hand's speed minima, frame 0 first).
KEYFRAMES = [0, 43, 75, 138, 169, 224, 255]
CHAIN = ["seedo.relevance", "seedo.pick", "seedo.reference", "seedo.relation"]


def args(server: ChatServer, out: Path, *extra: str) -> list[str]:
    return [
        "imitate", str(VIDEO), "--objects", OBJECTS_ARG, "--out", str(out), "--method", "seedo",
        "--backend", "openai", "--base-url", server.url, "--backoff", "0.01", *extra,
    ]  # fmt: skip


def decode(url: str) -> np.ndarray:
    jpeg = base64.b64decode(url.split(",", 1)[1])
    return np.asarray(cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)[:, :, ::-1])


def test_seedo_chain_over_http(env: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    with ChatServer(SeeDoResponder()) as server:
        assert main(args(server, out)) == 0
        roles = server.roles()
        requests = list(server.requests)
    # one object-list call, then four single-image calls per pick-and-place step: 1 + 4N
    assert roles == ["seedo.objects", *CHAIN * 3]
    assert len(roles) == 1 + 4 * 3
    assert all(len(r.image_urls) == 1 for r in requests)
    assert [r.steps for r in requests] == ["", *[str(n) for n in (1, 2, 3) for _ in CHAIN]]
    # the pick/relevance calls look at frame i, reference/relation at frame i + 1
    trace = read_json(out / "trace.json")
    frames = [e["frames"][0] for e in trace["entries"]]
    assert frames == [0, 43, 43, 75, 75, 138, 138, 169, 169, 224, 224, 255, 255]
    assert trace["frames_sent"] == KEYFRAMES
    assert result_actions(out) == GT_ACTIONS
    result = read_json(out / "Result.json")
    assert result["action_sequences"][0] == (
        "A hand picks up the green cuboid and then places it in front of the blue hexagonalprism."
        " (Frames 43,75)"
    )
    # every call is in the trace, with what the harness records for LongVIL's calls
    assert trace["method"] == "seedo" and trace["usage"]["calls"] == 13
    assert all(
        e["model"] == "gpt-4o" and e["endpoint"] == server.url and e["latency_s"] > 0
        and e["prompt_tokens"] > 0 and len(e["request_hash"]) == 64 and e["reply"]
        for e in trace["entries"]
    )  # fmt: skip
    assert "GroundingDINO" in trace["variant"]["visual_prompt"]
    assert trace["entries"][4]["parsed"]["resolved"] == {
        "object": "green cuboid",
        "reference": "blue hexagonalprism",
    }
    # the prompts name the object list; the relation prompt names the picked and reference
    assert "'green cuboid'" in " ".join(requests[2].texts)
    assert "green cuboid" in " ".join(requests[4].texts)
    assert "blue hexagonal prism" in " ".join(requests[4].texts)
    assert {p.name for p in out.iterdir()} >= {
        "Result.json", "trace.json", "keyframes.json", "keyframes.png", "speed_plot.png",
    }  # fmt: skip
    for path in files_under(out, env):
        assert API_KEY.encode() not in path.read_bytes(), path
    # the run's report.html shows the variant, the frames with their outlines, the steps, calls
    report = (out / "report.html").read_text()
    assert "method seedo" in report and "ablation" not in report
    assert "GroundingDINO" in report and "<h2>Steps</h2>" in report
    assert "Hand speed and keyframes" in report and report.count("seedo.relation") == 3


def test_the_visual_prompt_is_drawn_on_the_frames(env: Path, tmp_path: Path) -> None:
    images: dict[str, np.ndarray] = {}
    for outlines in ("colour", "none"):
        with ChatServer(SeeDoResponder()) as server:
            argv = args(server, tmp_path / outlines, "--method-option", f"outlines={outlines}")
            assert main(argv) == 0
            images[outlines] = decode(server.requests[0].image_urls[0])
    from longvil.agent.frames import open_frames

    with open_frames(VIDEO) as reader:
        raw = cv2.resize(reader.read(0), (768, 432), interpolation=cv2.INTER_AREA)
    assert images["none"].shape == raw.shape  # longest side 768, as the original sends
    plain = np.abs(images["none"].astype(int) - raw.astype(int)).mean()
    drawn = np.abs(images["colour"].astype(int) - raw.astype(int))
    assert plain < 3  # only JPEG noise
    changed = (drawn.max(axis=2) > 60).sum()
    assert 300 < changed < 20000  # four outlines and their IDs, not a repainted frame
    none_trace = read_json(tmp_path / "none" / "trace.json")
    assert none_trace["variant"]["visual_prompt"].startswith("none")


def test_skipped_keyframe_shifts_the_pairs(env: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    # the hand is "not manipulating" on frame 43: the pairs become (75,138), (169,224), (255, -)
    with ChatServer(SeeDoResponder(relevant=[False])) as server:
        assert main(args(server, out)) == 0
        roles = server.roles()
    assert roles == [
        "seedo.objects", "seedo.relevance", *CHAIN, *CHAIN, "seedo.relevance", "seedo.pick",
    ]  # fmt: skip
    trace = read_json(out / "trace.json")
    assert [s["frames"] for s in trace["steps"]] == [[43], [75, 138], [169, 224], [255]]
    assert [s["status"] for s in trace["steps"]] == ["skipped", "kept", "kept", "skipped"]
    assert len(read_json(out / "Result.json")["code"]) == 2


def test_invented_object_never_reaches_the_program(env: Path, tmp_path: Path) -> None:
    drops = [("orange cube", "to the left of", "blue hexagonal prism"), *_rest()]
    out = tmp_path / "out"
    with ChatServer(SeeDoResponder(drops)) as server:
        assert main(args(server, out)) == 0
    assert "orange" not in (out / "Result.json").read_text()
    assert result_actions(out) == GT_ACTIONS[2:]
    step = read_json(out / "trace.json")["steps"][0]
    assert step["status"] == "rejected" and "orange cube" in step["problems"][0]


def _rest() -> list[tuple[str, str, str]]:
    from tests.baselines.support import SEEDO_DROPS

    return SEEDO_DROPS[1:]


def test_relation_answer_corrects_the_picked_object(env: Path, tmp_path: Path) -> None:
    """The relation prompt lets the model rename the dropped object; its names win."""

    class Renaming(SeeDoResponder):
        def __call__(self, req: RecordedRequest) -> str:
            text = super().__call__(req)
            if req.role == "seedo.pick" and req.steps == "1":
                return "Object Picked: red cylinder"
            return text

    out = tmp_path / "out"
    with ChatServer(Renaming()) as server:
        assert main(args(server, out)) == 0
        reference_prompt = " ".join(server.requests[3].texts)
    assert "The red cylinder is being put down" in reference_prompt
    assert result_actions(out) == GT_ACTIONS


def test_hand_policy_option_and_bad_options(
    env: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # MediaPipe calls the demonstrator's hand "Left" here; following the right hand finds
    # (almost) nothing to follow, so SeeDo sees only frame 0 and makes one call
    with ChatServer(SeeDoResponder()) as server:
        assert main(args(server, tmp_path / "r", "--method-option", "hand=right")) == 0
        right = server.roles()
    trace = read_json(tmp_path / "r" / "trace.json")
    assert trace["options"]["hand"] == "right"
    assert len(right) < 13 and trace["frames_sent"] != KEYFRAMES
    capsys.readouterr()
    with ChatServer(SeeDoResponder()) as server:
        assert main(args(server, tmp_path / "b", "--method-option", "hand=middle")) == 2
        assert main(args(server, tmp_path / "b", "--method-option", "colour=red")) == 2
        assert main(args(server, tmp_path / "b", "--method-option", "outlines=sam2")) == 2
        assert main(args(server, tmp_path / "b", "--backend", "vision")) == 2
        assert main(args(server, tmp_path / "b", "--keyframes", "0,43")) == 2
        assert server.count() == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 5 and all(line.startswith("longvil: error: ") for line in err)
    assert "selects its own frames" in err[4]
    assert "hand" in err[0] and "has no option 'colour'" in err[1]
    assert "unknown outline provider 'sam2'" in err[2] and "--backend must be one of" in err[3]


def test_warm_cache_and_replay_from_the_trace(env: Path, tmp_path: Path) -> None:
    with ChatServer(SeeDoResponder()) as server:
        assert main(args(server, tmp_path / "a")) == 0
        assert main(args(server, tmp_path / "b")) == 0
        assert server.count() == 13  # the second run is answered by the cache
    warm = read_json(tmp_path / "b" / "trace.json")["usage"]
    assert warm["cached_calls"] == 13 and warm["http_attempts"] == 0
    # trace.json is a replay transcript: no server at all
    replay = [
        "imitate", str(VIDEO), "--objects", OBJECTS_ARG, "--out", str(tmp_path / "c"),
        "--method", "seedo", "--backend", "replay", "--replay", str(tmp_path / "a" / "trace.json"),
    ]  # fmt: skip
    assert main(replay) == 0
    assert (tmp_path / "c" / "Result.json").read_text() == (
        tmp_path / "a" / "Result.json"
    ).read_text()
    assert json.loads((tmp_path / "c" / "trace.json").read_text())["usage"]["calls"] == 13
