"""Where the keyframes come from: the planning backend's SelectKeyframes role where it has one
(``keyframes_from="auto"``), the hand-speed extractor where it has none or where asked
(``"hands"``), an error where the backend is demanded and lacks it; the source in
``trace.json``; each backend's RunState fresh for every run."""

from __future__ import annotations

import itertools
import json
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest

from longvil.agent import pipeline as pipeline_module
from longvil.agent.frames import Keyframes, open_frames
from longvil.agent.parse import ParsedStep
from longvil.agent.pipeline import Pipeline, imitate
from longvil.agent.run_state import RunState
from longvil.agent.tools import (
    REGISTRY,
    BackendContext,
    Evidence,
    KeyframeRequest,
    KeyframeSelection,
    PlanProposal,
    Scene,
)
from longvil.config import PipelineConfig
from longvil.domain import PlanStep, Relation
from longvil.errors import ConfigError
from longvil.vlm.scripted import ScriptedVLM
from tests.agent.support import OBJECTS, VIDEO

BACKEND = "stillest-frames"


class _Analysis:
    """The backend's one look at the video: the mean absolute change between each frame and
    the next, over every fourth frame (computed once per run, in the run's state)."""

    def __init__(self, scene: Scene) -> None:
        idx = list(range(0, scene.frames.frame_count, 4))
        small = [scene.frames.read(i)[::8, ::8].astype(np.int16) for i in idx]
        self.frames = idx
        self.change = [float(np.abs(b - a).mean()) for a, b in itertools.pairwise(small)]


class _Role:
    # each analysis made (one per run), kept alive so that no two can share an id()
    analyses: ClassVar[list[_Analysis]] = []

    def __init__(self, ctx: BackendContext) -> None:
        self.state = ctx.state

    def analysis(self, scene: Scene) -> _Analysis:
        def make() -> _Analysis:
            a = _Analysis(scene)
            _Role.analyses.append(a)
            return a

        return self.state.memo(("analysis", scene), make)


class StillestFrames(_Role):
    """SelectKeyframes: the first and last frame and the three stillest analysed frames."""

    def select_keyframes(self, scene: Scene, request: KeyframeRequest) -> KeyframeSelection:
        a = self.analysis(scene)
        order = sorted(range(len(a.change)), key=lambda i: a.change[i])[:3]
        n = scene.frames.frame_count
        ks = sorted({0, n - 1, *(a.frames[i] for i in order)})
        kf = Keyframes(fps=scene.frames.fps, frame_count=n, initial=ks, final=ks,
                       source=f"{BACKEND}:change")  # fmt: skip
        return KeyframeSelection(kf, Evidence(summary=f"{len(ks)} stillest frames"))


class PlanOverKeyframes(_Role):
    """GetPlan: one step spanning the keyframes it was given."""

    seen: ClassVar[list[list[int]]] = []

    def get_plan(self, scene: Scene, keyframes: Sequence[int]) -> PlanProposal:
        self.analysis(scene)
        PlanOverKeyframes.seen.append(list(keyframes))
        a, b = scene.objects[0], scene.objects[1]
        step = PlanStep.pick_place(a, b, Relation.LEFT, [min(keyframes), max(keyframes)], "span")
        return PlanProposal([ParsedStep("keyframes", step)], Evidence())


@pytest.fixture
def backend() -> Iterator[str]:
    if not VIDEO.is_file():
        pytest.skip("../shared sample video absent")
    REGISTRY.register_backend(
        BACKEND, {"GetPlan": PlanOverKeyframes, "SelectKeyframes": StillestFrames}
    )
    PlanOverKeyframes.seen.clear()
    _Role.analyses.clear()
    yield BACKEND
    REGISTRY.unregister(BACKEND)


@pytest.fixture
def hand_speed(monkeypatch: pytest.MonkeyPatch) -> list[Path]:
    """The default extractor, counted (it stands for the MediaPipe pass; its keyframes are the
    upstream run's of the sample)."""
    calls: list[Path] = []

    def extractor(video: Path, completion: bool, *args: Any, **kwargs: Any) -> Keyframes:
        calls.append(video)
        ks = [0, 43, 75, 138, 169, 225, 255, 311]
        return Keyframes(fps=30.0, frame_count=312, initial=ks, final=ks, source="hands:auto")

    monkeypatch.setattr(pipeline_module, "extract_with_hands", extractor)
    return calls


def _config(**kw: Any) -> PipelineConfig:
    return PipelineConfig(backend=BACKEND, ablation="A", cache=False, **kw)


def test_auto_takes_the_backends_keyframes_and_skips_hand_speed(
    backend: str, hand_speed: list[Path], tmp_path: Path
) -> None:
    res = imitate(VIDEO, OBJECTS, tmp_path, _config())
    assert hand_speed == []  # the hand-speed pass never ran
    got = PlanOverKeyframes.seen[-1]
    assert got[0] == 0 and got[-1] == 311 and 3 <= len(got) <= 5
    assert got != [0, 43, 75, 138, 169, 225, 255, 311]
    assert res.plan.keyframes is not None and res.plan.keyframes.source == f"{BACKEND}:change"
    assert res.plan.keyframes.initial == got
    trace = json.loads((tmp_path / "trace.json").read_text())
    assert trace["keyframes"] == {"source": "backend", "by": f"{BACKEND}:change",
                                  "initial": len(got), "final": len(got), "cached": False}  # fmt: skip
    first = trace["entries"][0]
    assert (first["stage"], first["role"], first["backend"]) == (
        "G_plan",
        "SelectKeyframes",
        BACKEND,
    )
    assert (tmp_path / "keyframes.png").is_file()
    # one analysis served both roles of the run
    assert len(_Role.analyses) == 1


def test_hands_asks_for_the_hand_speed_pass(
    backend: str, hand_speed: list[Path], tmp_path: Path
) -> None:
    imitate(VIDEO, OBJECTS, tmp_path, _config(keyframes_from="hands"))
    assert hand_speed == [VIDEO]
    assert PlanOverKeyframes.seen[-1] == [0, 43, 75, 138, 169, 225, 255, 311]
    trace = json.loads((tmp_path / "trace.json").read_text())
    assert trace["keyframes"]["source"] == "hands"
    assert trace["keyframes"]["by"] == "hands:auto"
    assert all(e["role"] != "SelectKeyframes" for e in trace["entries"])


def test_a_model_backend_keeps_the_hand_speed_keyframes(
    hand_speed: list[Path], tmp_path: Path
) -> None:
    if not VIDEO.is_file():
        pytest.skip("../shared sample video absent")
    vlm = ScriptedVLM(['{"actions": []}'])
    pipe = Pipeline(PipelineConfig(backend="scripted", ablation="A", cache=False),
                    vlms={"scripted": vlm})  # fmt: skip
    assert pipe.keyframe_source() == "hands"
    res = imitate(VIDEO, OBJECTS, tmp_path, pipeline=pipe)
    assert hand_speed == [VIDEO]
    assert res.plan.keyframes_used == [0, 43, 75, 138, 169, 225, 255, 311]
    assert res.trace.keyframes is not None and res.trace.keyframes.source == "hands"
    assert [e.role for e in res.trace.entries][:1] == ["GetPlan"]  # no new entry before it


def test_backend_demanded_where_it_has_no_keyframes_is_a_config_error() -> None:
    pipe = Pipeline(PipelineConfig(backend="scripted", keyframes_from="backend"))
    with pytest.raises(ConfigError, match="does not provide SelectKeyframes"):
        pipe.check_backends()


def test_given_keyframes_win(backend: str, hand_speed: list[Path], tmp_path: Path) -> None:
    res = imitate(VIDEO, OBJECTS, tmp_path, _config(), keyframes=[0, 100, 311])
    assert hand_speed == []
    assert PlanOverKeyframes.seen[-1] == [0, 100, 311]
    assert res.trace.keyframes is not None and res.trace.keyframes.source == "given"
    assert all(e.role != "SelectKeyframes" for e in res.trace.entries)


def test_every_run_gets_a_fresh_state(backend: str, hand_speed: list[Path], tmp_path: Path) -> None:
    pipe = Pipeline(_config())
    with open_frames(VIDEO) as frames:
        pipe.run(VIDEO, OBJECTS, frames=frames)
        pipe.run(VIDEO, OBJECTS, frames=frames)
    first, second = _Role.analyses
    assert first is not second


def test_run_state_computes_once_and_not_after_a_failure() -> None:
    state = RunState()
    calls: list[int] = []

    def boom() -> int:
        calls.append(0)
        raise ValueError("no")

    with pytest.raises(ValueError):
        state.memo("k", boom)
    assert "k" not in state
    assert state.memo("k", lambda: 7) == 7
    assert state.memo("k", lambda: 8) == 7
    assert len(state) == 1 and calls == [0]
