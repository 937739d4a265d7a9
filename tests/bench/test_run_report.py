"""The per-run report.html: plan with verdicts and corrections, ground-truth diff, pictures — and it
renders in a real headless browser."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from longvil.cli import main
from longvil.vlm.testing import ChatServer, RecordedRequest
from tests.agent.support import (
    API_KEY,
    KEYFRAMES_ARG,
    OBJECTS_ARG,
    TASK,
    VIDEO,
    pick_place,
    plan_json,
    steps_header,
)
from tests.browser import colourful_fraction, has_table_grid, image_region, needs_browser, render

pytestmark = pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent")

# GetPlan gets step 1's relation wrong; SpatialVerify sees the right one, so reflection corrects it.
PROPOSED = [
    pick_place("green cuboid", "left", "blue hexagonalprism", [43, 75]),
    pick_place("purple triangularprism", "left", "blue hexagonalprism", [138, 169]),
    pick_place("red cylinder", "right", "purple triangularprism", [225, 255]),
]
OBSERVED = {1: ("front", "blue hexagonalprism"), 3: ("top", "blue hexagonalprism")}


def responder(req: RecordedRequest) -> str:
    if req.role == "GetPlan":
        return plan_json(PROPOSED)
    numbers = steps_header(req.steps)
    if req.role == "TemporalVerify":
        return json.dumps(
            {
                "verdicts": [
                    {"step": n, "answer": "yes", "explanation": "the hand moves it"}
                    for n in numbers
                ]
            }
        )
    if req.role == "SpatialVerify":
        rows = []
        for n in numbers:
            acts = PROPOSED[n - 1].atomic()
            rel, ref = OBSERVED.get(n, (str(acts[1].rel), str(acts[1].obj)))
            rows.append({"step": n, "object": acts[0].obj, "reference": ref, "relation": rel})
        return json.dumps({"relations": rows})
    if req.role == "CorrectPlan":
        rows = []
        for n in numbers:
            acts = PROPOSED[n - 1].atomic()
            rel, ref = OBSERVED[n]
            rows.append(
                {
                    "step": n,
                    "type": "pick_place",
                    "object": acts[0].obj,
                    "relation": rel,
                    "reference": ref,
                }
            )
        return json.dumps({"steps": rows})
    raise AssertionError(f"unexpected role {req.role}")


def run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("OPENAI_API_KEY", API_KEY)
    monkeypatch.setenv("LONGVIL_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "run"
    with ChatServer(responder) as server:
        argv = ["imitate", str(VIDEO), "--task", str(TASK), "--out", str(out), "--backend", "openai",
                "--base-url", server.url, "--keyframes", KEYFRAMES_ARG, "--ablation", "C"]  # fmt: skip
        assert main(argv) == 0
    return out


def test_run_report_shows_plan_corrections_and_diff(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = run(tmp_path, monkeypatch)
    html = (out / "report.html").read_text()
    assert "Plan, verdicts and corrections" in html and "Against the ground truth" in html
    assert "corrected" in html  # step 1's relation was fixed by reflection
    assert "pick(&#x27;green cuboid&#x27;)" in html  # the diff lists atomic actions
    assert "Strict: EMA <b>1</b>" in html  # the corrected plan is right
    assert html.count("data:image/png;base64,") >= 1  # the keyframe strip is inlined
    assert API_KEY not in html
    assert OBJECTS_ARG.split(",")[0] in html


def test_run_report_explains_the_strip_and_the_diff(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = run(tmp_path, monkeypatch)
    html = (out / "report.html").read_text()
    strip = html.split("Keyframes the planner saw", 1)[1].split("<h2>", 1)[0]
    assert "<b>Frame N +</b>: a frame added by keyframe completion" in strip
    diff = html.split("Against the ground truth", 1)[1].split("<h2>", 1)[0]
    assert (
        '<span class="swatch good"></span>' in diff and '<span class="swatch bad"></span>' in diff
    )
    assert "shaded red even when its action matches" in diff
    assert f'<p class="sub">{out}</p>' in html  # the report names the published folder


@needs_browser
def test_run_report_renders_in_chromium(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = run(tmp_path, monkeypatch)
    page = render(out / "report.html")
    assert page.tables >= 3
    assert page.images and all(i["complete"] and i["w"] > 200 for i in page.images)
    assert "Against the ground truth" in page.text and "green cuboid" in page.text
    assert "Frame N +: a frame added by keyframe completion" in page.text
    assert "shaded red even when its action matches" in page.text
    assert has_table_grid(page.screenshot)
    # The keyframe strip is really drawn: its on-screen pixels vary like video frames with
    # coloured blocks, not like an empty box.
    strip = image_region(page, 0)
    assert strip.size > 0 and strip.std() > 20
    assert colourful_fraction(strip) > 0.002
