"""Helpers shared by the pipeline, parser and CLI tests (real video, real recorded replies)."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from longvil.domain import PlanStep, Relation
from longvil.program.compile import compile_steps
from longvil.vlm.base import VLMRequest
from tests.conftest import FIXTURES, RECORDED, SAMPLE_JSON, SAMPLE_VIDEO

VIDEO = SAMPLE_VIDEO
TASK = SAMPLE_JSON
OBJECTS = ["blue hexagonalprism", "green cuboid", "purple triangularprism", "red cylinder"]
OBJECTS_ARG = ",".join(OBJECTS)
#: The keyframes the upstream agent extracted from this very video (Planlogs.json, message 1).
RECORDED_KEYFRAMES = [0, 43, 75, 138, 169, 225, 255, 311]
KEYFRAMES_ARG = ",".join(str(k) for k in RECORDED_KEYFRAMES)
#: A fake key with a distinctive body, grepped for in everything a run writes.
API_KEY = "sk-test-longvil-SECRET-7f3a9c2e1b5d"


def recorded(name: str) -> list[dict[str, Any]]:
    """A recorded GPT-4o transcript (``Planlogs`` / ``Codelogs``) from ../shared or tests/fixtures."""
    path = RECORDED / f"{name}.json"
    if not path.is_file():
        path = FIXTURES / f"recorded_gpt4o_{name}.json"
    data: list[dict[str, Any]] = json.loads(path.read_text(encoding="utf-8"))
    return data


def tool_output(message: dict[str, Any]) -> str:
    """The tool's own output inside a recorded ``tool-response`` message."""
    text = str(message["content"])
    return text.split("Print outputs:\n", 1)[1] if "Print outputs:\n" in text else text


def recorded_getplan_reply() -> str:
    """GPT-4o's GetPlan reply on this video (Planlogs.json message 5)."""
    return tool_output(recorded("Planlogs")[5])


def pick_place(obj: str, rel: str, ref: str, frames: Sequence[int] = ()) -> PlanStep:
    return PlanStep.pick_place(obj, ref, Relation(rel), frames, "")


def plan_json(steps: Sequence[PlanStep]) -> str:
    actions = []
    for s in steps:
        acts = s.atomic()
        if len(acts) == 2:
            actions.append(
                {
                    "type": "pick_place",
                    "object": acts[0].obj,
                    "relation": acts[1].rel.value if acts[1].rel else None,
                    "reference": acts[1].obj,
                    "frames": s.frames,
                    "reason": "scripted",
                }
            )
        else:
            actions.append(
                {"type": f"{acts[0].op.value}_drawer", "frames": s.frames, "reason": "scripted"}
            )
    return json.dumps({"actions": actions})


def steps_of(request: VLMRequest) -> list[int]:
    tag = request.tags.get("steps", "")
    return [int(t) for t in tag.split(",") if t]


def steps_header(headers_steps: str) -> list[int]:
    return [int(t) for t in headers_steps.split(",") if t]


def wrong_relation(rel: Relation | None) -> Relation:
    order = [Relation.LEFT, Relation.RIGHT, Relation.FRONT, Relation.BEHIND, Relation.TOP]
    if rel is None or rel not in order:
        return Relation.LEFT
    return order[(order.index(rel) + 1) % len(order)]


def worst_case_responder(
    plan: Sequence[PlanStep], flag_plan: bool, bad_code: bool
) -> Callable[[str, list[int]], str]:
    """Replies per role that drive the pipeline down its most expensive path.

    ``flag_plan``: every verification disagrees (so CorrectPlan runs); ``bad_code``: the model's
    code has the wrong relation and its CodeVerify calls every block wrong (so CorrectCode runs).
    """

    def reply(role: str, numbers: list[int]) -> str:
        if role == "GetPlan":
            return plan_json(plan)
        if role == "TemporalVerify":
            ans = "no" if flag_plan else "yes"
            return json.dumps(
                {
                    "verdicts": [
                        {"step": n, "answer": ans, "explanation": "scripted"} for n in numbers
                    ]
                }
            )
        if role == "SpatialVerify":
            out = []
            for n in numbers:
                acts = plan[n - 1].atomic()
                rel = wrong_relation(acts[1].rel) if flag_plan else acts[1].rel
                out.append(
                    {
                        "step": n,
                        "object": acts[0].obj,
                        "reference": acts[1].obj,
                        "relation": str(rel),
                    }
                )
            return json.dumps({"relations": out})
        if role == "CorrectPlan":
            out = []
            for n in numbers:
                acts = plan[n - 1].atomic()
                if len(acts) == 2:
                    out.append(
                        {
                            "step": n,
                            "type": "pick_place",
                            "object": acts[0].obj,
                            "relation": str(acts[1].rel),
                            "reference": acts[1].obj,
                        }
                    )
                else:
                    out.append({"step": n, "type": f"{acts[0].op.value}_drawer"})
            return json.dumps({"steps": out})
        if role in ("GenerateCode", "CorrectCode"):
            blocks = []
            for n in numbers:
                step = plan[n - 1]
                acts = step.atomic()
                if bad_code and role == "GenerateCode" and len(acts) == 2:
                    step = PlanStep.pick_place(
                        str(acts[0].obj), str(acts[1].obj), wrong_relation(acts[1].rel)
                    )
                blocks.append({"block": n, "code": compile_steps([step.atomic()])[0]})
            return json.dumps({"blocks": blocks})
        if role == "CodeVerify":
            return json.dumps(
                {
                    "verdicts": [
                        {"block": n, "correct": not bad_code, "reason": "scripted"} for n in numbers
                    ]
                }
            )
        raise AssertionError(f"unexpected role {role}")

    return reply


def files_under(*roots: Path) -> list[Path]:
    return [p for r in roots if r.exists() for p in sorted(r.rglob("*")) if p.is_file()]
