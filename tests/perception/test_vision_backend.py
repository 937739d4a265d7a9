"""The offline vision backend end to end: the real LongVILBench sample and rendered synthetic
videos give the right programs through ``longvil imitate`` (the default backend); the verifiers
catch wrong steps and CorrectPlan repairs them; no ground truth reaches the roles."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any

import pytest
from pydantic import BaseModel

from longvil.agent.parse import Label
from longvil.agent.registry import REGISTRY
from longvil.agent.roles import PlanFlag, Scene, SpatialItem, SpatialVerdict, TemporalItem
from longvil.agent.run_state import RunState
from longvil.cli import main
from longvil.domain import Action, PlanStep, Relation
from longvil.program.compile import actions_of_text
from longvil.video.io import open_video
from tests.conftest import FIXTURES, SAMPLE_ACTIONS, SAMPLE_JSON, SAMPLE_VIDEO

pytest.importorskip("cv2")
from longvil.perception import backend as vision

SYNTH = FIXTURES / "synthetic"
#: the roles called one by one below share one run's state (one analysis of the sample), as the
#: pipeline's roles of one run do
RUN = RunState()
OBJECTS = "blue hexagonalprism,green cuboid,purple triangularprism,red cylinder"


def _predicted(out: Path) -> list[str]:
    plan = json.loads((out / "plan.json").read_text())
    program = (out / "program.py").read_text()
    located, error = actions_of_text(program)
    assert error is None, error
    from_code = [str(la.action) for la in located]
    assert from_code == plan["action_sequences"], "program.py disagrees with the plan"
    return list(plan["action_sequences"])


@pytest.fixture(scope="module")
def sample_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if not SAMPLE_VIDEO.is_file():
        pytest.skip("sample video absent")
    out = tmp_path_factory.mktemp("vision") / "sample"
    env_cache = out.parent / "cache"
    argv = ["imitate", str(SAMPLE_VIDEO), "--objects", OBJECTS, "--out", str(out),
            "--cache-dir", str(env_cache)]  # fmt: skip
    assert main(argv) == 0
    return out


def test_real_sample_all_six_actions_right(sample_run: Path) -> None:
    assert _predicted(sample_run) == SAMPLE_ACTIONS
    trace = json.loads((sample_run / "trace.json").read_text())
    roles = [(e["stage"], e["role"], e["backend"]) for e in trace["entries"]]
    assert ("G_plan", "GetPlan", "vision") in roles
    assert ("R_plan", "TemporalVerify", "vision") in roles
    assert ("R_plan", "SpatialVerify", "vision") in roles
    # evidence reaches the trace: tracked events with their placement margins
    gp = next(e for e in trace["entries"] if e["role"] == "GetPlan")
    events = gp["evidence"]["events"]
    assert [e["placement"]["relation"] for e in events] == ["front", "left", "top"]
    assert all(0.0 < e["placement"]["margin"] <= 1.0 for e in events)
    # the colour cast estimated from the table, and what was done about it
    cast = gp["evidence"]["tracking"]["colour_cast"]
    assert cast["source"] == "table (white patch)" and len(cast["cast_rgb"]) == 3
    assert all(abs(c - 1.0) < 0.1 for c in cast["cast_rgb"])  # the sample is nearly neutral
    plan = json.loads((sample_run / "plan.json").read_text())
    assert [s["status"] for s in plan["steps"]] == ["verified"] * 3
    assert trace["budget"]["used"] == 0


def test_real_sample_keyframes_come_from_the_hand_track(sample_run: Path) -> None:
    """One observation pass: the keyframes are the analysis' hand dwells (no MediaPipe pass),
    within a few frames of the upstream run's MediaPipe keyframes, with the speed plot, the
    contact sheet and the keyframe strip drawn from that hand track."""
    trace = json.loads((sample_run / "trace.json").read_text())
    assert trace["keyframes"]["source"] == "backend"
    assert trace["keyframes"]["by"] == "vision:hand-track"
    entry = trace["entries"][0]
    assert (entry["stage"], entry["role"], entry["backend"]) == ("G_plan", "SelectKeyframes",
                                                                 "vision")  # fmt: skip
    plan = json.loads((sample_run / "plan.json").read_text())
    ks = plan["keyframes"]["initial"]
    upstream = [0, 43, 75, 138, 169, 225, 255, 311]
    assert len(ks) == len(upstream)
    # Within 0.2 s (6 frames at 30 fps) of MediaPipe's: measured on the colour-corrected hand
    # track, [0, 42, 80, 138, 174, 226, 256, 311] (at most 5 frames off).
    assert all(abs(a - b) <= 6 for a, b in zip(ks, upstream, strict=True)), ks
    doc = json.loads((sample_run / "keyframes" / "keyframes.json").read_text())
    assert doc["tracker"] == "vision hand track" and doc["keyframes"] == ks
    for name in ("speed_plot.png", "contact_sheet.png"):
        assert (sample_run / "keyframes" / name).stat().st_size > 10_000
    assert (sample_run / "keyframes.png").stat().st_size > 10_000


@pytest.mark.slow
def test_keyframes_from_hands_keeps_the_plan(tmp_path: Path) -> None:
    """Asked for, the MediaPipe keyframe pass still runs — and gives the same plan."""
    if not SAMPLE_VIDEO.is_file():
        pytest.skip("sample video absent")
    out = tmp_path / "o"
    argv = ["imitate", str(SAMPLE_VIDEO), "--objects", OBJECTS, "--out", str(out),
            "--no-cache", "--keyframes-from", "hands"]  # fmt: skip
    assert main(argv) == 0
    assert _predicted(out) == SAMPLE_ACTIONS
    trace = json.loads((out / "trace.json").read_text())
    assert trace["keyframes"]["source"] == "hands"
    assert trace["keyframes"]["by"].startswith("hands:")


@pytest.mark.parametrize(
    "name,condition",
    [("level2_8_tabletopcleanup_2", "clean"), ("level2_5_vegetablesorting_1", "complex")],
)
def test_rendered_synthetic_videos(name: str, condition: str, tmp_path: Path) -> None:
    """Drawer open/close, into the bowl and the drawer, relations to blocks and vegetables."""
    task = SYNTH / f"{name}.json"
    gt = json.loads(task.read_text())["action_sequences"]
    out = tmp_path / "o"
    argv = ["imitate", str(SYNTH / f"{name}_{condition}.mp4"), "--task", str(task),
            "--out", str(out), "--no-cache"]  # fmt: skip
    assert main(argv) == 0
    assert _predicted(out) == gt


# --------------------------------------------------------------------------------------------
# The roles, one by one, on the real sample


@pytest.fixture(scope="module")
def scene() -> Iterator[Scene]:
    if not SAMPLE_VIDEO.is_file():
        pytest.skip("sample video absent")
    with open_video(SAMPLE_VIDEO) as reader:
        yield Scene(reader, tuple(OBJECTS.split(",")), str(SAMPLE_VIDEO))


def _plan(scene: Scene) -> list[PlanStep]:
    proposal = vision.VisionGetPlan(RUN).get_plan(scene, [0, 43, 75, 138, 169, 224, 255, 311])
    steps = [p.step for p in proposal.steps]
    assert all(s is not None for s in steps)
    return [s for s in steps if s is not None]


def test_temporal_verify_says_no_to_an_object_that_did_not_move(scene: Scene) -> None:
    plan = _plan(scene)
    first = plan[0]
    wrong = PlanStep.pick_place("red cylinder", "blue hexagonalprism", Relation.FRONT, first.frames)
    res = vision.VisionTemporalVerify(RUN).verify(
        scene, [TemporalItem(1, first, first.frames), TemporalItem(2, wrong, first.frames)]
    )
    assert res.verdicts[1].label is Label.YES
    no = res.verdicts[2]
    assert no.label is Label.NO and "did not leave its place" in no.explanation
    assert no.observed is not None and no.observed.atomic() == first.atomic()
    assert "green cuboid" in res.evidence.data["2"]["moved_px"]
    # a drawer action where no drawer moved
    opened = PlanStep.single(Action.open(), first.frames)
    v = vision.VisionTemporalVerify(RUN).verify(scene, [TemporalItem(3, opened, first.frames)])
    assert v.verdicts[3].label is Label.NO


def test_spatial_verify_measures_the_relation_to_the_step_reference(scene: Scene) -> None:
    plan = _plan(scene)
    claimed = [
        PlanStep.pick_place("green cuboid", "blue hexagonalprism", Relation.LEFT, plan[0].frames),
        PlanStep.pick_place("red cylinder", "blue hexagonalprism", Relation.FRONT, plan[2].frames),
        PlanStep.pick_place("purple triangularprism", "green cuboid", Relation.TOP, plan[1].frames),
    ]
    items = [SpatialItem(i + 1, s, s.frames[-1]) for i, s in enumerate(claimed)]
    res = vision.VisionSpatialVerify(RUN).verify(scene, items)
    assert res.verdicts[1].relation is Relation.FRONT  # not left: the plan is wrong
    assert res.verdicts[2].relation is Relation.TOP
    # the prism stands to the left of the cuboid's position, beside it, not on it
    assert res.verdicts[3].relation is Relation.LEFT
    assert res.verdicts[1].reference == "blue hexagonalprism"
    assert res.evidence.data["1"]["margin"] > 0.5


def test_correct_plan_takes_the_evidence(scene: Scene) -> None:
    plan = _plan(scene)
    wrong_rel = PlanStep.pick_place(
        "green cuboid", "blue hexagonalprism", Relation.LEFT, plan[0].frames
    )
    wrong_obj = PlanStep.pick_place("blue hexagonalprism", "red cylinder", Relation.TOP,
                                    plan[2].frames)  # fmt: skip
    tv = vision.VisionTemporalVerify(RUN).verify(
        scene, [TemporalItem(3, wrong_obj, plan[2].frames)]
    )
    sv = vision.VisionSpatialVerify(RUN).verify(
        scene, [SpatialItem(1, wrong_rel, wrong_rel.frames[-1])]
    )
    flags = [
        PlanFlag(1, wrong_rel, "", wrong_rel.frames, spatial=sv.verdicts[1]),
        PlanFlag(3, wrong_obj, "", plan[2].frames, temporal=tv.verdicts[3]),
    ]
    res = vision.VisionCorrectPlan(RUN).correct(scene, [wrong_rel, plan[1], wrong_obj], flags)
    assert res.corrections[1].step is not None and res.corrections[3].step is not None
    assert res.corrections[1].step.atomic() == plan[0].atomic()
    assert res.corrections[3].step.atomic() == plan[2].atomic()
    # a right step that was flagged is kept
    keep = vision.VisionCorrectPlan(RUN).correct(
        scene, plan, [PlanFlag(2, plan[1], "", plan[1].frames, spatial=None)]
    )
    assert keep.corrections == {}


def test_correct_plan_keeps_a_step_measured_more_clearly_than_the_doubt(scene: Scene) -> None:
    """A spatial check that reads another relation, less clearly than GetPlan's own measurement
    at the put-down, does not rewrite the step (a reference moved by the next step, measured
    late, once "corrected" a right step)."""
    proposal = vision.VisionGetPlan(RUN).get_plan(scene, [0, 43, 75, 138, 169, 224, 255, 311])
    second = proposal.steps[1]  # the prism left of the cuboid: measured with margin 0.62
    assert second.step is not None
    acts = second.step.atomic()
    own = vision.analysis_of(scene, RUN).planned[1].judgement
    assert own is not None and 0.3 < own.margin < 0.9
    other = Relation.BEHIND if acts[-1].rel is not Relation.BEHIND else Relation.FRONT
    plan = [p.step for p in proposal.steps]

    def flagged(margin: float) -> PlanFlag:
        doubt = SpatialVerdict(2, other, str(acts[0].obj), str(acts[-1].obj), "", (), margin)
        assert second.step is not None
        return PlanFlag(2, second.step, second.source, second.step.frames, spatial=doubt)

    res = vision.VisionCorrectPlan(RUN).correct(scene, plan, [flagged(own.margin - 0.2)])
    assert res.corrections == {}
    assert "less clear" in res.evidence.data["2"]
    # the same reading, clearer than GetPlan's, is taken
    taken = vision.VisionCorrectPlan(RUN).correct(scene, plan, [flagged(own.margin + 0.2)])
    step = taken.corrections[2].step
    assert step is not None and step.atomic()[-1].rel is other


# --------------------------------------------------------------------------------------------
# No ground truth reaches the roles


def _strings(x: Any, depth: int = 0) -> Iterator[str]:
    """Every string and number reachable from a role's arguments (frames excepted)."""
    if depth > 8:
        return
    if isinstance(x, (str, int, float)):
        yield str(x)
    elif isinstance(x, BaseModel):
        yield from _strings(x.model_dump(), depth + 1)
    elif is_dataclass(x) and not isinstance(x, type):
        for f in fields(x):
            if f.name != "frames" or not isinstance(x, Scene):
                yield from _strings(getattr(x, f.name), depth + 1)
    elif isinstance(x, dict):
        for k, v in x.items():
            yield from _strings(k, depth + 1)
            yield from _strings(v, depth + 1)
    elif isinstance(x, (list, tuple, set)):
        for v in x:
            yield from _strings(v, depth + 1)


def test_no_ground_truth_reaches_the_pipeline(tmp_path: Path) -> None:
    if not SAMPLE_VIDEO.is_file():
        pytest.skip("sample video absent")
    sample = json.loads(SAMPLE_JSON.read_text())
    reduced = tmp_path / "reduced.json"
    reduced.write_text(json.dumps({"object_list": sample["object_list"]}))
    seen: list[tuple[str, Any]] = []

    def spy(cls: type, method: str) -> Any:
        class Spy(cls):  # type: ignore[misc, valid-type]
            pass

        original = getattr(cls, method)

        def wrapped(self: Any, *args: Any) -> Any:
            seen.append((cls.__name__, args))
            return original(self, *args)

        setattr(Spy, method, wrapped)
        return lambda ctx: Spy()

    REGISTRY.register_backend(
        "spyvision",
        {
            "GetPlan": spy(vision.VisionGetPlan, "get_plan"),
            "TemporalVerify": spy(vision.VisionTemporalVerify, "verify"),
            "SpatialVerify": spy(vision.VisionSpatialVerify, "verify"),
            "CorrectPlan": spy(vision.VisionCorrectPlan, "correct"),
        },
    )
    try:
        out = tmp_path / "o"
        argv = ["imitate", str(SAMPLE_VIDEO), "--task", str(reduced), "--out", str(out),
                "--backend", "spyvision", "--no-cache"]  # fmt: skip
        assert main(argv) == 0
    finally:
        REGISTRY.unregister("spyvision")
    assert _predicted(out) == SAMPLE_ACTIONS
    assert {name for name, _ in seen} >= {"VisionGetPlan", "VisionTemporalVerify",
                                          "VisionSpatialVerify"}  # fmt: skip
    forbidden = {str(round(v, 4)) for p in sample["positions"].values() for v in p.values()
                 if isinstance(v, float)}  # fmt: skip
    code = "\n".join(json.dumps(sample.get(k, "")) for k in ("code", "Code", "program"))
    for _, args in seen:
        scene = args[0]
        assert isinstance(scene, Scene)
        assert {f.name for f in fields(scene)} == {"frames", "objects", "video"}
        assert scene.objects == tuple(sample["object_list"])
        texts = set(_strings(args[1:]))
        assert not texts & forbidden, "a ground-truth position reached a role"
        assert not any("getpos" in t or "moveto" in t for t in texts), "code reached a role"
    assert code  # the sample has code, so the check above could fail


def test_vision_is_the_default_and_model_options_imply_openai() -> None:
    from longvil.cli import build_parser
    from longvil.cli.options import config_from_args

    def backend(*argv: str) -> str:
        ns = build_parser().parse_args(["imitate", "v.mp4", "--objects", "a", "--out", "o", *argv])
        return config_from_args(ns).backend

    assert backend() == "vision"
    assert backend("--preset", "gpt-4o") == "openai"
    assert backend("--base-url", "http://127.0.0.1:1/v1") == "openai"
    assert backend("--method", "seedo") == "openai"
    assert backend("--replay", "t.json") == "replay"
    assert backend("--backend", "scripted", "--preset", "gpt-4o") == "scripted"
