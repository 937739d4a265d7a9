"""Every kind of plug-in, added by an entry point alone: the example package
(tests/plugins/longvil_example_plugin) is installed into a temporary site folder as pip would
lay it out (its files and a ``*.dist-info`` with ``entry_points.txt``), and the real command line
runs in a fresh interpreter with that folder on its ``PYTHONPATH``.  Nothing is registered in
code: without the entry points every one of these names is unknown (exit 2)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import FIXTURES
from tests.plugins.dist import install_example_plugin, run_longvil

SAMPLE = "level2_8_tabletopcleanup_2"
TASK = FIXTURES / "synthetic" / f"{SAMPLE}.json"
#: a short synthetic demonstration (130 frames): every run below decodes it in a moment
VIDEO = FIXTURES / "synthetic" / "moved_nearby_complex.mp4"
OBJECTS = ",".join(json.loads(TASK.read_text(encoding="utf-8"))["object_list"])


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return install_example_plugin(tmp_path_factory.mktemp("plugins") / "site")


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("bench") / "data"
    folder = root / "level2" / SAMPLE
    folder.mkdir(parents=True)
    shutil.copy(TASK, folder / TASK.name)
    shutil.copy(VIDEO, folder / f"{SAMPLE}_clean.mp4")
    return root


def ok(proc: Any) -> Any:
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def read(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))


@pytest.mark.slow  # two CLI runs in fresh interpreters
def test_without_the_entry_points_the_names_are_unknown(tmp_path: Path) -> None:
    bare = tmp_path / "site"
    bare.mkdir()
    proc = run_longvil(
        bare, "execute", "--task", TASK, "--program", TASK, "--robot", "example-robot"
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "unknown robot 'example-robot' (valid: panda-sim)" in proc.stderr
    out = tmp_path / "kf"
    proc = run_longvil(bare, "keyframes", VIDEO, "--out", out, "--hands", "example-tracker")
    assert proc.returncode == 2 and not out.exists()  # refused before any work
    assert "unknown hand tracker 'example-tracker' (valid: auto, mediapipe, skin)" in proc.stderr


def test_plugins_lists_every_kind_with_its_distribution(site: Path) -> None:
    from tests.plugins.dist import EXAMPLE_ENTRY_POINTS

    listing = ok(run_longvil(site, "plugins")).stdout
    for group in EXAMPLE_ENTRY_POINTS:
        assert f"(entry points: {group};" in listing
        for name in EXAMPLE_ENTRY_POINTS[group]:
            assert f"  {name}  [longvil-example-plugin]" in listing, (group, name)
    assert "  example-vlm  [longvil-example-plugin]" in listing.split("VLM providers")[0]
    assert "  panda-sim\n" in listing and "  compiler\n" in listing


@pytest.mark.slow  # two CLI runs in fresh interpreters
def test_a_method(site: Path, data: Path, tmp_path: Path) -> None:
    pred = tmp_path / "pred"
    ok(run_longvil(site, "bench", "run", "--data", data, "--out", pred, "--method",
                   "example-method", "--condition", "clean", "--no-progress"))  # fmt: skip
    result = read(pred / f"{SAMPLE}_clean" / "Result.json")
    assert result["action_sequences"][0].startswith("A hand moves the blue hexagonalprism")
    assert result["code"][0].startswith("blue_hexagonalprism_pos=getpos('blue hexagonalprism')")
    assert read(pred / "run.json")["config"]["method"] == "example-method"
    wrong = run_longvil(site, "bench", "run", "--data", data, "--out", tmp_path / "p2",
                        "--method", "no-such-method")  # fmt: skip
    assert wrong.returncode == 2
    assert "unknown method 'no-such-method' (valid: example-method, gpt4v, longvil, seedo)" in (
        wrong.stderr
    )


def _imitate(site: Path, out: Path, *extra: str) -> dict[str, Any]:
    ok(run_longvil(site, "imitate", VIDEO, "--objects", OBJECTS, "--out", out, "--ablation", "A",
                   "--keyframes", "0,30,60", "--no-progress", "--no-cache", *extra))  # fmt: skip
    trace: dict[str, Any] = read(out / "trace.json")
    return trace


def test_a_role_backend(site: Path, tmp_path: Path) -> None:
    trace = _imitate(site, tmp_path / "out", "--backend", "example-backend")
    plan = [e for e in trace["entries"] if e["role"] == "GetPlan"]
    assert len(plan) == 1 and plan[0]["backend"] == "example-backend"
    assert plan[0]["summary"].startswith("example-backend: brightest keyframe")
    assert set(plan[0]["evidence"]["brightness"]) == {"0", "30", "60"}
    assert read(tmp_path / "out" / "Result.json")["code"][0].startswith("blue_hexagonalprism_pos")


def test_a_vlm_provider(site: Path, tmp_path: Path) -> None:
    trace = _imitate(site, tmp_path / "out", "--backend", "example-vlm", "--model", "tiny-1")
    plan = next(e for e in trace["entries"] if e["role"] == "GetPlan")
    assert plan["backend"] == "example-vlm" and plan["model"] == "tiny-1"
    assert plan["endpoint"] == "in-process example model"
    assert plan["images"] == ["Frame 0", "Frame 30", "Frame 60"] and plan["prompt_tokens"] > 0
    result = read(tmp_path / "out" / "Result.json")
    assert result["code"] == [
        "blue_hexagonalprism_pos=getpos('blue hexagonalprism')\nmoveto(blue_hexagonalprism_pos)\n"
        "pick()\norange_cube_behind=getpos('orange cube','behind')\nmoveto(orange_cube_behind)\n"
        "place()"
    ]


@pytest.mark.slow  # two CLI runs in fresh interpreters
def test_a_hand_tracker(site: Path, tmp_path: Path) -> None:
    out = tmp_path / "kf"
    ok(run_longvil(site, "keyframes", VIDEO, "--out", out, "--hands", "example-tracker",
                   "--no-progress"))  # fmt: skip
    keyframes = read(out / "keyframes.json")
    assert keyframes["tracker"] == "example-tracker", sorted(keyframes)
    assert keyframes["tracks"]["details"] == {"darkest_fraction": 0.01}
    assert list(keyframes["minima_per_hand"]) == ["dark"] and len(keyframes["keyframes"]) >= 2
    assert keyframes["frame_count"] == 130
    bad = run_longvil(site, "keyframes", VIDEO, "--out", tmp_path / "k2", "--hands",
                      "example-tracker", "--detect-every", "2")  # fmt: skip
    assert bad.returncode == 2
    assert "hand tracker 'example-tracker' takes no option detect_every" in bad.stderr


@pytest.mark.slow  # SeeDo in a fresh interpreter: hand tracking, then 1 + 4N model calls
def test_an_outline_provider(site: Path, tmp_path: Path) -> None:
    n = 40
    script = tmp_path / "seedo.json"
    script.write_text(json.dumps({
        "seedo.objects": ["Number: 2\nObjects: blue hexagonal prism, orange cube"],
        "seedo.relevance": ["Hand is manipulating an object"] * n,
        "seedo.pick": ["Object Picked: blue hexagonal prism"] * n,
        "seedo.reference": ["Reference Object: orange cube"] * n,
        "seedo.relation": ["Drop blue hexagonal prism to the left of the orange cube"] * n,
    }), encoding="utf-8")  # fmt: skip
    out = tmp_path / "seedo"
    ok(run_longvil(site, "imitate", VIDEO, "--objects", OBJECTS, "--out", out, "--method",
                   "seedo", "--backend", "scripted", "--script", script, "--hands",
                   "example-tracker", "--method-option", "outlines=example-outlines",
                   "--no-progress"))  # fmt: skip
    trace = read(out / "trace.json")
    assert trace["variant"]["visual_prompt"].startswith("example-outlines: one box around")
    assert trace["entries"], "SeeDo asked its model nothing"


@pytest.mark.slow  # two CLI runs in fresh interpreters
def test_a_robot(site: Path, tmp_path: Path) -> None:
    task = read(TASK)
    program = tmp_path / "Result.json"
    program.write_text(json.dumps({"action_sequences": [], "code": task["code"]}), "utf-8")
    out = tmp_path / "execution.json"
    # without the sim extra: PyBullet is for the simulated Panda only
    proc = ok(run_longvil(site, "execute", "--task", TASK, "--program", program, "--robot",
                          "example-robot", "--json", out, "--no-progress", block="pybullet"))  # fmt: skip
    result = read(out)
    assert result["ok"] is True and result["matches_symbolic"] is True, result
    assert "kinematic example robot: no physics" in result["warnings"]
    assert "ok=true matches_symbolic=true" in proc.stdout
    video = run_longvil(site, "execute", "--task", TASK, "--program", program, "--robot",
                        "example-robot", "--video", tmp_path / "run.mp4")  # fmt: skip
    assert video.returncode == 2 and "only of the simulated Panda" in video.stderr
    panda = run_longvil(site, "execute", "--task", TASK, "--program", program, block="pybullet")
    assert panda.returncode == 2 and "pip install 'longvil[sim]'" in panda.stderr, panda.stderr


@pytest.mark.slow  # two CLI runs in fresh interpreters
def test_a_metric(site: Path, data: Path, tmp_path: Path) -> None:
    pred = tmp_path / "pred"
    ok(run_longvil(site, "bench", "run", "--data", data, "--out", pred, "--method",
                   "example-method", "--condition", "clean", "--no-progress"))  # fmt: skip
    report = tmp_path / "eval.json"
    proc = ok(run_longvil(site, "eval", "--data", data, "--pred", pred, "--condition", "clean",
                          "--json", report))  # fmt: skip
    scores = read(report)
    # the ground truth has 20 code lines, the example method writes one block of 6
    assert scores["summary"]["overall"]["LINES"] == pytest.approx(6 / 20)
    assert "LINES" in proc.stdout
