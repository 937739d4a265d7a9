"""One :class:`Pipeline`, two videos at once: each run's roles, trace and budget are its own
(a :class:`~longvil.agent.run_context.RunContext`), so runs in threads give what they give one
after the other."""

from __future__ import annotations

import json
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pytest

from longvil.agent.parse import Label
from longvil.agent.pipeline import Pipeline
from longvil.agent.registry import BackendContext
from longvil.agent.roles import Evidence, TemporalItem, TemporalResult, TemporalVerdict
from longvil.agent.tools import REGISTRY, Scene
from longvil.config import PipelineConfig
from longvil.vlm.base import VLMRequest
from longvil.vlm.scripted import ScriptedVLM
from tests.agent.support import OBJECTS, RECORDED_KEYFRAMES, VIDEO, pick_place, plan_json, steps_of

GT = [
    pick_place("green cuboid", "front", "blue hexagonalprism", [43, 75]),
    pick_place("purple triangularprism", "left", "blue hexagonalprism", [138, 169]),
    pick_place("red cylinder", "top", "blue hexagonalprism", [225, 255]),
]
#: the second video's plan is wrong in step 2: its reflection flags and corrects it
WRONG = [GT[0], pick_place("purple triangularprism", "behind", "blue hexagonalprism"), GT[2]]
SHORT = RECORDED_KEYFRAMES[:6]  # the second run's keyframes (its GetPlan sees 6 images)


class Meeting:
    """The video's frames, but the first read waits for the other run to arrive: both runs are
    inside the pipeline at the same moment."""

    def __init__(self, frames: Any, barrier: threading.Barrier | None) -> None:
        self._frames, self._barrier = frames, barrier
        self.fps, self.frame_count = frames.fps, frames.frame_count

    def read(self, index: int) -> Any:
        if self._barrier is not None:
            self._barrier.wait(timeout=60)
            self._barrier = None
        return self._frames.read(index)


def responder() -> Any:
    def answer(r: VLMRequest) -> str:
        n = steps_of(r)
        if r.role == "GetPlan":
            return plan_json(GT if len(r.images) == len(RECORDED_KEYFRAMES) else WRONG)
        if r.role == "TemporalVerify":
            verdicts = [{"step": i, "answer": "yes", "explanation": "ok"} for i in n]
            return json.dumps({"verdicts": verdicts})
        if r.role == "SpatialVerify":
            rel = [
                {"step": i, "object": a[0].obj, "reference": a[1].obj, "relation": str(a[1].rel)}
                for i in n
                for a in [GT[i - 1].atomic()]
            ]
            return json.dumps({"relations": rel})
        return "no"  # CorrectPlan: unusable, so the observed relation is used

    return answer


class FirstSceneTemporal:
    """TemporalVerify by a backend that remembers, in its per-run state, the first object list
    it was shown (as a backend's cached scene analysis is remembered): a run that got another
    run's state says so in every explanation."""

    def __init__(self, ctx: BackendContext) -> None:
        self.state = ctx.state

    def verify(self, scene: Scene, items: list[TemporalItem]) -> TemporalResult:
        first = self.state.memo("objects", lambda: ",".join(scene.objects))
        verdicts = {it.number: TemporalVerdict(it.number, Label.YES, first) for it in items}
        return TemporalResult(verdicts, Evidence(summary=f"first scene: {first}"))


@pytest.fixture
def run_memo() -> Any:
    REGISTRY.register("run-memo", "TemporalVerify", FirstSceneTemporal)
    yield "run-memo"
    REGISTRY.unregister("run-memo")


def outcome(res: Any) -> Any:
    entries = [
        (e.stage, e.role, e.backend, e.steps, e.verdict, e.changed, e.request_hash, e.error)
        for e in res.trace.entries
    ]
    budget = res.trace.budget.model_dump()
    return res.result, res.plan.model_dump(mode="json"), entries, budget, res.trace.status


def test_two_runs_of_one_pipeline_in_threads_equal_the_sequential_runs(
    frames: Any, run_memo: str
) -> None:
    roles = {"TemporalVerify": run_memo}  # a backend with per-run state
    config = PipelineConfig(backend="scripted", roles=roles, cache=False, concurrency=2)
    runs = [(OBJECTS, RECORDED_KEYFRAMES), (list(reversed(OBJECTS)), SHORT)]

    def run_all(parallel: bool) -> list[Any]:
        pipe = Pipeline(config, vlms={"scripted": ScriptedVLM(responder())})
        barrier = threading.Barrier(2) if parallel else None

        def one(run: tuple[list[str], list[int]]) -> Any:
            return pipe.run(VIDEO, run[0], keyframes=run[1], frames=Meeting(frames, barrier))

        if not parallel:
            return [outcome(one(r)) for r in runs]
        with ThreadPoolExecutor(max_workers=2) as pool:
            return [outcome(r) for r in pool.map(one, runs)]

    sequential = run_all(parallel=False)
    concurrent = run_all(parallel=True)
    assert concurrent == sequential
    first, second = sequential
    assert first != second  # two different runs, not one twice
    assert first[1]["action_sequences"] == [str(a) for s in GT for a in s.atomic()]
    assert any(r["status"] == "corrected" for r in second[1]["steps"])
    assert first[4] == second[4] == "ok"
    explained = [{r["temporal"]["explanation"] for r in run[1]["steps"]} for run in sequential]
    assert explained == [{",".join(OBJECTS)}, {",".join(reversed(OBJECTS))}]  # its own state
