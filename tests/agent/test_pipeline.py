"""The pipeline on the real sample video with a scripted model: reflection, code reflection,
rejection of invented objects, ablations, outputs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from longvil.agent.pipeline import ImitationResult, Pipeline, imitate, read_object_list, segment_of
from longvil.config import PipelineConfig
from longvil.domain import PlanStep, Relation
from longvil.errors import ConfigError, ModelReplyError
from longvil.program.compile import compile_steps
from longvil.vlm.base import VLMRequest
from longvil.vlm.scripted import ScriptedVLM
from tests.agent.support import (
    OBJECTS,
    RECORDED_KEYFRAMES,
    VIDEO,
    pick_place,
    plan_json,
    recorded_getplan_reply,
    steps_of,
)
from tests.conftest import SAMPLE_VIDEO

GT = [
    pick_place("green cuboid", "front", "blue hexagonalprism", [43, 75]),
    pick_place("purple triangularprism", "left", "blue hexagonalprism", [138, 169]),
    pick_place("red cylinder", "top", "blue hexagonalprism", [225, 255]),
]


def yes(numbers: list[int]) -> str:
    return json.dumps(
        {"verdicts": [{"step": n, "answer": "yes", "explanation": "matches"} for n in numbers]}
    )


def observed(
    plan: list[PlanStep], numbers: list[int], override: dict[int, str] | None = None
) -> str:
    out = []
    for n in numbers:
        acts = plan[n - 1].atomic()
        rel = (override or {}).get(n, str(acts[1].rel))
        out.append({"step": n, "object": acts[0].obj, "reference": acts[1].obj, "relation": rel})
    return json.dumps({"relations": out})


def run(
    frames: Any,
    responder: Any,
    tmp_path: Path | None = None,
    objects: list[str] | None = None,
    **cfg: Any,
) -> tuple[ImitationResult, ScriptedVLM]:
    vlm = ScriptedVLM(responder)
    config = PipelineConfig(backend="scripted", cache=False, concurrency=2, **cfg)
    pipe = Pipeline(config, vlms={"scripted": vlm})
    res = pipe.run(VIDEO, objects or OBJECTS, keyframes=RECORDED_KEYFRAMES, frames=frames)
    return res, vlm


def actions(res: ImitationResult) -> list[str]:
    return res.plan.action_sequences


def test_ablation_a_is_getplan_and_compiler(frames: Any) -> None:
    res, vlm = run(frames, lambda r: recorded_getplan_reply(), ablation="A")
    assert [r.role for r in vlm.requests] == ["GetPlan"]
    assert actions(res) == [
        "pick('green cuboid')", "place('purple triangularprism','front')",
        "pick('purple triangularprism')", "place('blue hexagonalprism','left')",
        "pick('red cylinder')", "place('blue hexagonalprism','top')",
    ]  # fmt: skip
    assert res.blocks == compile_steps([s.atomic() for s in res.plan.final])
    # the GetPlan request carries every keyframe, labelled with its frame number
    req = vlm.requests[0]
    assert [img.label for img in req.images] == [f"Frame {k}" for k in RECORDED_KEYFRAMES]
    assert all(max(img.width, img.height) == 768 for img in req.images)


def test_plan_reflection_corrects_a_wrong_relation(frames: Any) -> None:
    wrong = [
        GT[0],
        pick_place("purple triangularprism", "right", "blue hexagonalprism", [138, 169]),
        GT[2],
    ]

    def responder(r: VLMRequest) -> str:
        n = steps_of(r)
        if r.role == "GetPlan":
            return plan_json(wrong)
        if r.role == "TemporalVerify":
            return yes(n)
        if r.role == "SpatialVerify":
            return observed(wrong, n, {2: "left"})  # the right relation
        if r.role == "CorrectPlan":
            assert n == [2]
            text = r.messages[1].text()
            assert "the purple triangularprism is to the left of the blue hexagonalprism" in text
            return json.dumps({"steps": [{"step": 2, "type": "pick_place", "object": "purple triangularprism",
                                          "relation": "left", "reference": "blue hexagonalprism",
                                          "reason": "the last frame shows it on the left"}]})  # fmt: skip
        raise AssertionError(r.role)

    res, vlm = run(frames, responder, ablation="D")
    assert actions(res) == [str(a) for s in GT for a in s.atomic()]
    step2 = res.plan.steps[1]
    assert step2.status == "corrected" and step2.correction is not None
    assert step2.correction.by == "CorrectPlan"
    assert step2.correction.changes == ["relation right -> left"]
    assert step2.final is not None and step2.final.frames == [138, 169]
    assert [s.status for s in res.plan.steps] == ["verified", "corrected", "verified"]
    roles = [r.role for r in vlm.requests]
    assert roles.count("TemporalVerify") == 3 and roles.count("SpatialVerify") == 3
    assert roles.count("CorrectPlan") == 1
    entry = next(e for e in res.trace.entries if e.role == "CorrectPlan")
    assert entry.changed == ["step 2: relation right -> left"]
    # SpatialVerify looked at the last frame of each span
    sv = [r for r in vlm.requests if r.role == "SpatialVerify"]
    assert sorted(img.label for r in sv for img in r.images) == [
        "Frame 169",
        "Frame 255",
        "Frame 75",
    ]


def test_unusable_correction_falls_back_to_the_observed_relation(frames: Any) -> None:
    wrong = [
        GT[0],
        pick_place("purple triangularprism", "behind", "blue hexagonalprism", [138, 169]),
        GT[2],
    ]

    def responder(r: VLMRequest) -> str:
        n = steps_of(r)
        return {
            "GetPlan": lambda: plan_json(wrong),
            "TemporalVerify": lambda: yes(n),
            "SpatialVerify": lambda: observed(wrong, n, {2: "left"}),
            "CorrectPlan": lambda: "Sorry, I cannot help with that.",
        }[r.role]()

    res, _ = run(frames, responder)
    assert actions(res) == [str(a) for s in GT for a in s.atomic()]
    corr = res.plan.steps[1].correction
    assert corr is not None and corr.by == "SpatialVerify" and "no answer" in corr.note


def test_temporal_no_with_observed_reference(frames: Any) -> None:
    """The recorded upstream case: the plan says 'in front of the purple triangularprism', the
    spatial check sees the green cuboid in front of the blue hexagonalprism."""

    def responder(r: VLMRequest) -> str:
        n = steps_of(r)
        if r.role == "GetPlan":
            return recorded_getplan_reply()
        if r.role == "TemporalVerify":
            return yes(n)
        if r.role == "SpatialVerify":
            if n == [1]:
                return "The green block is in front of the blue block."
            return observed(GT, n)
        if r.role == "CorrectPlan":
            return "A hand picks up the green cuboid and then places it in front of the blue hexagonal prism."
        raise AssertionError(r.role)

    res, _ = run(frames, responder)
    assert actions(res) == [str(a) for s in GT for a in s.atomic()]
    assert res.plan.steps[0].correction is not None
    assert res.plan.steps[0].correction.changes == [
        "reference 'purple triangularprism' -> 'blue hexagonalprism'"
    ]


def test_vlm_codegen_wrong_block_is_caught_and_corrected(frames: Any) -> None:
    good = compile_steps([s.atomic() for s in GT])
    bad2 = good[1].replace("'left'", "'right'").replace("_left", "_right")

    def responder(r: VLMRequest) -> str:
        n = steps_of(r)
        if r.role == "GetPlan":
            return plan_json(GT)
        if r.role == "TemporalVerify":
            return yes(n)
        if r.role == "SpatialVerify":
            return observed(GT, n)
        if r.role == "GenerateCode":
            return "\n".join(f"<begin_code>\n{b}\n<end_code>" for b in [good[0], bad2, good[2]])
        if r.role == "CorrectCode":
            assert n == [2]
            text = r.messages[1].text()
            assert (
                "plan step 2 is pick('purple triangularprism'), place('blue hexagonalprism','left')"
                in text
            )
            return json.dumps({"blocks": [{"block": 2, "code": good[1]}]})
        raise AssertionError(r.role)

    res, vlm = run(frames, responder, codegen="vlm")
    assert res.blocks == good
    assert [r.role for r in vlm.requests].count("CorrectCode") == 1
    fix = next(e for e in res.trace.entries if e.role == "CorrectCode")
    assert (
        fix.verdict == "fixed" and fix.changed and fix.changed[0].startswith("block 2: corrected")
    )
    static = next(e for e in res.trace.entries if e.role == "CodeVerify" and e.backend == "static")
    assert "2" in static.evidence["issues"]
    assert res.plan.code_issues == []


def test_a_correction_that_still_fails_is_recompiled(frames: Any) -> None:
    def responder(r: VLMRequest) -> str:
        n = steps_of(r)
        if r.role == "GetPlan":
            return plan_json(GT)
        if r.role in ("TemporalVerify",):
            return yes(n)
        if r.role == "SpatialVerify":
            return observed(GT, n)
        if r.role == "GenerateCode":
            return json.dumps({"blocks": [{"block": 1, "code": "import os"}]})
        if r.role == "CorrectCode":
            return json.dumps({"blocks": [{"block": k, "code": "pick()"} for k in n]})
        raise AssertionError(r.role)

    res, _ = run(frames, responder, codegen="vlm")
    assert res.blocks == compile_steps([s.atomic() for s in GT])
    recompiled = [
        e for e in res.trace.entries if e.backend == "compiler" and e.role == "CorrectCode"
    ]
    assert recompiled and recompiled[0].steps == [1, 2, 3]


def test_code_verify_by_the_model(frames: Any) -> None:
    good = compile_steps([s.atomic() for s in GT])
    bad3 = good[2].replace("'top'", "'front'").replace("_top", "_front")

    def responder(r: VLMRequest) -> str:
        n = steps_of(r)
        if r.role == "GetPlan":
            return plan_json(GT)
        if r.role == "TemporalVerify":
            return yes(n)
        if r.role == "SpatialVerify":
            return observed(GT, n)
        if r.role == "GenerateCode":
            return json.dumps(
                {"blocks": [{"block": i + 1, "code": b} for i, b in enumerate([*good[:2], bad3])]}
            )
        if r.role == "CodeVerify":
            return json.dumps({"verdicts": [{"block": 1, "correct": True}, {"block": 2, "correct": True},
                                            {"block": 3, "correct": False, "reason": "uses front, the action says on top of"}]})  # fmt: skip
        if r.role == "CorrectCode":
            assert "uses front, the action says on top of" in r.messages[1].text()
            return f"<begin_code>\n{good[2]}\n<end_code>"
        raise AssertionError(r.role)

    res, vlm = run(frames, responder, codegen="vlm", code_verify="vlm")
    assert res.blocks == good
    assert [r.role for r in vlm.requests][-3:] == ["GenerateCode", "CodeVerify", "CorrectCode"]


def test_invented_objects_never_reach_the_program(frames: Any) -> None:
    invented = (
        "A hand picks up the orange cube and then places it to the left of the red cylinder. (Frames 43,75) [x]\n"
        + "\n".join(s.sentence() for s in GT[1:])
    )

    def responder(r: VLMRequest) -> str:
        n = steps_of(r)
        if r.role == "GetPlan":
            return invented
        if r.role == "TemporalVerify":
            return yes(n)
        if r.role == "SpatialVerify":
            return observed(GT, n)
        if r.role == "CorrectPlan":
            return json.dumps({"steps": [{"step": 1, "type": "pick_place", "object": "yellow pyramid",
                                          "relation": "left", "reference": "red cylinder"}]})  # fmt: skip
        if r.role == "GenerateCode":
            return json.dumps(
                {
                    "blocks": [
                        {
                            "block": 1,
                            "code": compile_steps([[*GT[1].atomic()]])[0].replace(
                                "purple triangularprism", "orange cube"
                            ),
                        },
                        {"block": 2, "code": compile_steps([GT[2].atomic()])[0]},
                    ]
                }
            )
        if r.role == "CorrectCode":
            return json.dumps(
                {"blocks": [{"block": 1, "code": "x=getpos('orange cube')\nmoveto(x)\npick()"}]}
            )
        raise AssertionError(r.role)

    for ablation in ("A", "D"):
        res, vlm = run(frames, responder, ablation=ablation, codegen="vlm")
        text = json.dumps(res.result) + res.program_text()
        assert "orange cube" not in text and "yellow pyramid" not in text
        assert res.plan.steps[0].status == "rejected"
        assert len(res.plan.final) == 2
        if ablation == "D":
            # the rejected step went to CorrectPlan (no verification calls for it)
            assert [r.role for r in vlm.requests].count("TemporalVerify") == 2
            assert res.blocks == compile_steps([s.atomic() for s in GT[1:]])
        else:
            assert res.blocks[0] == ""  # blanked: it named an object outside the list


def test_batched_mode_one_call_per_check(frames: Any) -> None:
    def responder(r: VLMRequest) -> str:
        n = steps_of(r)
        if r.role == "GetPlan":
            return plan_json(GT)
        if r.role == "TemporalVerify":
            assert n == [1, 2, 3]
            assert [img.label for img in r.images] == [
                f"Frame {f}" for f in (43, 75, 138, 169, 225, 255)
            ]
            return yes(n)
        if r.role == "SpatialVerify":
            return observed(GT, n, {3: "left"})
        if r.role == "CorrectPlan":
            return json.dumps({"steps": [{"step": 3, "type": "pick_place", "object": "red cylinder",
                                          "relation": "top", "reference": "blue hexagonalprism"}]})  # fmt: skip
        raise AssertionError(r.role)

    res, vlm = run(frames, responder, batched=True)
    roles = [r.role for r in vlm.requests]  # the two checks run concurrently
    assert roles[0] == "GetPlan" and sorted(roles[1:3]) == ["SpatialVerify", "TemporalVerify"]
    assert roles[3:] == ["CorrectPlan"]
    assert actions(res) == [str(a) for s in GT for a in s.atomic()]
    assert res.plan.steps[2].status == "kept"  # CorrectPlan confirmed it


def test_unparseable_verifier_replies_flag_the_step(frames: Any) -> None:
    def responder(r: VLMRequest) -> str:
        if r.role == "GetPlan":
            return plan_json(GT)
        if r.role == "CorrectPlan":
            return plan_json(GT)  # the whole plan, unchanged
        return "¯\\_(ツ)_/¯"

    res, _ = run(frames, responder)
    assert all(s.flagged for s in res.plan.steps)
    assert actions(res) == [str(a) for s in GT for a in s.atomic()]


def test_getplan_without_actions_fails_clearly(frames: Any, tmp_path: Path) -> None:
    config = PipelineConfig(backend="scripted", cache=False)
    pipe = Pipeline(config, vlms={"scripted": ScriptedVLM(["The frames are too dark."])})
    with pytest.raises(ModelReplyError, match="GetPlan: the reply holds no JSON plan"):
        imitate(VIDEO, OBJECTS, tmp_path, pipeline=pipe, keyframes=RECORDED_KEYFRAMES)
    trace = json.loads((tmp_path / "trace.json").read_text())
    assert trace["status"] == "failed" and "GetPlan" in trace["error"]
    assert not (tmp_path / "Result.json").exists()


def test_outputs_written(frames: Any, tmp_path: Path) -> None:
    def responder(r: VLMRequest) -> str:
        n = steps_of(r)
        return {
            "GetPlan": plan_json(GT),
            "TemporalVerify": yes(n),
            "SpatialVerify": observed(GT, n),
        }[r.role]

    pipe = Pipeline(
        PipelineConfig(backend="scripted", cache=False), vlms={"scripted": ScriptedVLM(responder)}
    )
    res = imitate(VIDEO, OBJECTS, tmp_path, pipeline=pipe, keyframes=RECORDED_KEYFRAMES)
    result = json.loads((tmp_path / "Result.json").read_text())
    assert set(result) == {"action_sequences", "code"}
    assert result["code"] == compile_steps([s.atomic() for s in GT])
    assert result["action_sequences"][0].startswith(
        "A hand picks up the green cuboid and then places it in front of"
    )
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["keyframes"]["final"] == RECORDED_KEYFRAMES and len(plan["steps"]) == 3
    trace = json.loads((tmp_path / "trace.json").read_text())
    assert trace["usage"]["calls"] == 7 and trace["budget"]["max_calls"] == 10
    assert {
        "role",
        "backend",
        "model",
        "latency_s",
        "prompt_tokens",
        "request_hash",
        "verdict",
        "changed",
    } <= set(trace["entries"][0])
    sheet = cv2.imdecode(
        np.frombuffer((tmp_path / "keyframes.png").read_bytes(), np.uint8), cv2.IMREAD_COLOR
    )
    assert sheet.shape == (2 * 180, 4 * 320, 3)  # the 8 keyframes the planner saw, 4 per row
    program = (tmp_path / "program.py").read_text()
    from longvil.program.compile import actions_of_text

    located, error = actions_of_text(program)
    assert error is None and [str(la.action) for la in located] == actions(res)


def test_objects_and_task_isolation(tmp_path: Path) -> None:
    poisoned = {"id": "x", "object_list": ["green cuboid", "red cylinder"], "level": 1,
                "action_sequences": ["pick('POISON')"], "code": ["POISON"], "positions": {"POISON": 1}}  # fmt: skip
    path = tmp_path / "s.json"
    path.write_text(json.dumps(poisoned))
    assert read_object_list(path) == ["green cuboid", "red cylinder"]
    path.write_text(json.dumps({"object_list": []}))
    with pytest.raises(ConfigError, match="object_list"):
        read_object_list(path)
    pipe = Pipeline(
        PipelineConfig(backend="scripted", cache=False), vlms={"scripted": ScriptedVLM([])}
    )
    with pytest.raises(ConfigError, match="listed twice"):
        pipe.run(VIDEO, ["a", "A "], keyframes=[0])
    with pytest.raises(ConfigError, match="empty"):
        pipe.run(VIDEO, [], keyframes=[0])


def test_bad_inputs(frames: Any, tmp_path: Path) -> None:
    from longvil.errors import VideoError

    pipe = Pipeline(
        PipelineConfig(backend="scripted", cache=False), vlms={"scripted": ScriptedVLM([])}
    )
    with pytest.raises(VideoError, match="no such video"):
        pipe.run(tmp_path / "missing.mp4", OBJECTS, keyframes=[0])
    with pytest.raises(ConfigError, match="outside the video"):
        pipe.run(VIDEO, OBJECTS, keyframes=[0, 5000], frames=frames)
    bad = Pipeline(PipelineConfig(backend="nonesuch", cache=False))
    with pytest.raises(
        ConfigError,
        match=r"unknown backend 'nonesuch' \(valid for GetPlan: openai, replay, scripted, vision\)",
    ):
        bad.run(VIDEO, OBJECTS, keyframes=[0], frames=frames)


def test_segments() -> None:
    keys = [0, 43, 75, 138, 169]
    assert segment_of(pick_place("a", "left", "b", [43, 75]), keys, 312, 6) == [43, 75]
    assert segment_of(pick_place("a", "left", "b", [75]), keys, 312, 6) == [43, 75, 138]
    assert segment_of(pick_place("a", "left", "b", []), keys, 312, 6, before=43, after=169) == [
        75,
        138,
    ]
    assert segment_of(pick_place("a", "left", "b", list(range(0, 300, 10))), keys, 312, 4) == [
        0,
        100,
        190,
        290,
    ]
    assert segment_of(pick_place("a", "left", "b", [999, 75]), keys, 312, 6) == [43, 75, 138]


def test_relation_round_trip_in_sentences() -> None:
    from longvil.agent.parse import parse_action_sentence

    for rel in Relation:
        ref = "white bowl" if rel is Relation.INTO else "red cylinder"
        step = PlanStep.pick_place("green cuboid", ref, rel, [1, 2], "why")
        back = parse_action_sentence(
            step.sentence(), ["green cuboid", "red cylinder", "white bowl"]
        )
        assert back is not None and back.step == step


def recorded_extractor(video: Path, completion: bool, *args: Any, **kwargs: Any) -> Any:
    """The upstream run's keyframes of the sample video (a picklable extractor)."""
    from longvil.agent.frames import Keyframes

    return Keyframes(
        fps=30.0, frame_count=312, initial=RECORDED_KEYFRAMES, final=RECORDED_KEYFRAMES
    )


@pytest.mark.slow  # the method's own keyframes: from the session's keyframe cache
@pytest.mark.skipif(not SAMPLE_VIDEO.is_file(), reason="../shared sample video absent")
def test_bench_sample_function_passes_only_the_object_list(
    tmp_path: Path, keyframe_cache: Path
) -> None:
    import pickle

    from longvil.bench.dataset import load_benchmark
    from longvil.methods import MethodSample
    from tests.conftest import SAMPLE_DIR

    sample = next(s for s in load_benchmark(SAMPLE_DIR.parent.parent) if s.condition == "clean")
    script = tmp_path / "script.json"
    script.write_text(json.dumps({"GetPlan": [plan_json(GT)]}))
    config = PipelineConfig(backend="scripted", ablation="A", cache_dir=keyframe_cache)
    config.vlm.script = script
    fn = pickle.loads(pickle.dumps(MethodSample("longvil", config)))  # for bench --jobs N
    calls, cost = fn(sample, tmp_path / "out")
    assert (calls, cost) == (1, 0.0)
    result = json.loads((tmp_path / "out" / "Result.json").read_text())
    assert result["code"] == compile_steps([s.atomic() for s in GT])
    trace = json.loads((tmp_path / "out" / "trace.json").read_text())
    assert trace["objects"] == sample.task.object_list


def test_model_reply_errors_in_later_roles_fall_back(frames: Any) -> None:
    wrong = [
        GT[0],
        pick_place("purple triangularprism", "behind", "blue hexagonalprism", [138, 169]),
        GT[2],
    ]

    def responder(r: VLMRequest) -> Any:
        n = steps_of(r)
        if r.role == "GetPlan":
            return plan_json(wrong)
        if r.role == "TemporalVerify":
            return yes(n)
        if r.role == "SpatialVerify":
            return observed(wrong, n, {2: "left"})
        return ModelReplyError(r.role, "unreadable")  # CorrectPlan, GenerateCode, CorrectCode

    res, _ = run(frames, responder, codegen="vlm")
    assert actions(res) == [str(a) for s in GT for a in s.atomic()]
    assert res.blocks == compile_steps([s.atomic() for s in GT])
    assert (
        res.plan.steps[1].correction is not None
        and res.plan.steps[1].correction.by == "SpatialVerify"
    )
    assert any(e.role == "GenerateCode" and e.error for e in res.trace.entries)
