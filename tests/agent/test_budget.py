"""docs/calls.md's table of model calls per video, verified by counting the calls.

Each configuration runs on the real sample video with a scripted model that drives it down its
most expensive paths (every check disagrees / every model-written block is wrong).  The largest
count over the scenarios must equal the table's worst case, and it never exceeds 2T + 4 (5 with
``--batched``).
"""

from __future__ import annotations

import re
from itertools import product
from typing import Any

import pytest

from longvil.agent.pipeline import Pipeline
from longvil.config import PipelineConfig
from longvil.domain import Action, PlanStep
from longvil.vlm.scripted import ScriptedVLM
from tests.agent.support import (
    OBJECTS,
    RECORDED_KEYFRAMES,
    VIDEO,
    pick_place,
    steps_of,
    worst_case_responder,
)
from tests.conftest import REPO

MOVES = [
    ("green cuboid", "left", "red cylinder"),
    ("purple triangularprism", "right", "blue hexagonalprism"),
    ("red cylinder", "front", "green cuboid"),
    ("blue hexagonalprism", "behind", "purple triangularprism"),
]


def plan_of(t: int) -> list[PlanStep]:
    spans = [RECORDED_KEYFRAMES[i : i + 2] for i in range(1, len(RECORDED_KEYFRAMES) - 1, 2)]
    return [pick_place(*MOVES[i % len(MOVES)], spans[i % len(spans)]) for i in range(t)]


def doc_rows() -> list[dict[str, str]]:
    text = (REPO / "docs" / "calls.md").read_text(encoding="utf-8")
    section = text.split("## Calls per video (worst case)", 1)[1]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 5 and cells[0] in "ABCD" and cells[0]:
            rows.append(
                dict(zip(("ablation", "mode", "codegen", "verify", "calls"), cells, strict=True))
            )
    return rows


def formula(expr: str, t: int) -> int:
    m = re.fullmatch(r"(?:(\d*)T)?\s*\+?\s*(\d+)?", expr.replace(" ", ""))
    assert m is not None, expr
    coef = int(m.group(1) or 1) if "T" in expr else 0
    return coef * t + int(m.group(2) or 0)


def count_calls(frames: Any, plan: list[PlanStep], row: dict[str, str], flag: bool, bad: bool,
                objects: list[str] = OBJECTS) -> tuple[int, int]:  # fmt: skip
    reply = worst_case_responder(plan, flag, bad)
    vlm = ScriptedVLM(lambda r: reply(r.role, steps_of(r) or list(range(1, len(plan) + 1))))
    config = PipelineConfig(
        backend="scripted", cache=False, max_side=128, ablation=row["ablation"], batched=row["mode"] == "batched",
        codegen=row["codegen"], code_verify=row["verify"], concurrency=1,
    )  # fmt: skip
    res = Pipeline(config, vlms={"scripted": vlm}).run(
        VIDEO, objects, keyframes=RECORDED_KEYFRAMES, frames=frames
    )
    expected = [a for s in plan for a in s.atomic()]
    assert [str(a) for a in expected] == res.plan.action_sequences  # the plan survives
    if config.preset.code_reflection:
        assert res.plan.code_issues == [] and res.blocks  # and so does the code
    assert res.trace.usage.calls == len(vlm.requests) == res.trace.budget.used
    return len(vlm.requests), res.trace.budget.max_calls


def test_the_table_covers_every_configuration() -> None:
    rows = doc_rows()
    keys = {(r["ablation"], r["mode"], r["codegen"], r["verify"]) for r in rows}
    assert len(keys) == len(rows) == 16
    for abl, mode, codegen, verify in product(
        "CD", ("per-step", "batched"), ("compiler", "vlm"), ("static", "vlm")
    ):
        if abl == "C" and verify == "vlm":
            continue  # C has no code reflection
        assert (abl, mode, codegen, verify) in keys


@pytest.mark.parametrize("row", doc_rows(), ids=lambda r: "-".join(r.values()))
@pytest.mark.parametrize("t", [1, 4])
def test_calls_match_the_table(frames: Any, row: dict[str, str], t: int) -> None:
    plan = plan_of(t)
    counts = [
        count_calls(frames, plan, row, flag, bad)[0]
        for flag, bad in product((False, True), repeat=2)
    ]
    worst = formula(row["calls"], t)
    assert max(counts) == worst, counts
    cap = 5 if row["mode"] == "batched" else 2 * t + 4
    assert worst <= cap


def test_drawer_steps_verify_fewer(frames: Any) -> None:
    objects = [*OBJECTS, "drawer"]
    plan = [
        PlanStep.single(Action.open(), [43]),
        pick_place("green cuboid", "into", "drawer", [75, 138]),
        PlanStep.single(Action.close(), [169]),
    ]
    row = {
        "ablation": "D",
        "mode": "per-step",
        "codegen": "vlm",
        "verify": "static",
        "calls": "2T+4",
    }
    n, cap = count_calls(frames, plan, row, True, True, objects)
    # one SpatialVerify (the only pick-and-place) instead of three
    assert n == 1 + 3 + 1 + 1 + 1 + 1 == 8 and cap == 10


def test_no_steps_means_one_call(frames: Any) -> None:
    vlm = ScriptedVLM(['{"actions": []}'])
    res = Pipeline(PipelineConfig(backend="scripted", cache=False), vlms={"scripted": vlm}).run(
        VIDEO, OBJECTS, keyframes=RECORDED_KEYFRAMES, frames=frames
    )
    assert len(vlm.requests) == 1 and res.result == {"action_sequences": [], "code": []}
