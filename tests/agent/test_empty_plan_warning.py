"""A run that plans nothing says so on stderr, with the reasons (issue J item 18).

Before, zero steps ended with exit 0 and nothing on stderr: the reasons were only in trace.json.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from longvil.cli import main
from longvil.vlm.testing import ChatServer, RoleScript
from tests.agent.support import API_KEY, KEYFRAMES_ARG, VIDEO

pytestmark = pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent")


def test_a_model_naming_only_unknown_objects(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("OPENAI_API_KEY", API_KEY)
    monkeypatch.setenv("LONGVIL_CACHE_DIR", str(tmp_path / "cache"))
    reply = (
        "1. A hand picks up the yellow banana and places it to the left of the white mug "
        "(Frames 43,75) [the banana moves]"
    )
    out = tmp_path / "out"
    with ChatServer(RoleScript({"GetPlan": [reply]})) as server:
        code = main(
            [
                "imitate", str(VIDEO), "--objects", "green cuboid,red cylinder",
                "--out", str(out), "--backend", "openai", "--base-url", server.url,
                "--keyframes", KEYFRAMES_ARG, "--backoff", "0.01", "--no-progress", "--ablation", "A",
            ]
        )  # fmt: skip
    assert code == 0
    err = capsys.readouterr().err
    warnings = [line for line in err.splitlines() if line.startswith("longvil: warning: ")]
    assert len(warnings) == 1, err
    assert "no step was planned" in warnings[0]
    assert "green cuboid, red cylinder" in warnings[0]
    assert "step 1:" in warnings[0]  # the parser's reason for rejecting the model's step


@pytest.mark.slow
def test_the_vision_backend_seeing_none_of_the_names(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    code = main(
        ["imitate", str(VIDEO), "--objects", "yellow banana,white mug", "--out", str(out),
         "--no-progress"]
    )  # fmt: skip
    assert code == 0
    err = capsys.readouterr().err
    assert "longvil: warning: no step was planned" in err
    assert "yellow banana: no yellow region in the first frame" in err


def test_a_run_with_steps_warns_nothing() -> None:
    from longvil.agent.plan_warnings import empty_plan_warning
    from longvil.agent.records import PlanDocument, Trace
    from longvil.domain import PlanStep, Relation

    step = PlanStep.pick_place("green cuboid", "red cylinder", Relation.LEFT)
    assert empty_plan_warning(PlanDocument(final=[step]), Trace()) is None
    assert empty_plan_warning(PlanDocument(objects=["a"]), Trace()) == (
        "no step was planned from the video for the objects a (see trace.json)"
    )
