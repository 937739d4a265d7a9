"""``--vision-config FILE.json`` end to end: a bad file is one line and exit 2 before any work;
a changed field reaches the run's records (``trace.json`` of ``imitate``, ``run.json`` of
``bench run``) and changes what the vision backend sees."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import FIXTURES

SYNTH = FIXTURES / "synthetic"
DRAWER_VIDEO = SYNTH / "drawer_untouched_complex.mp4"
OBJECTS = "tomato,chili,blue box,drawer,carrot,eggplant"
#: the box's into-radius shrunk to 1 mm: the carrot put into it is no longer inside
TIGHT_BOX = {"scene": {"relations": {"into_radius_square_m": 0.001}}}


def _longvil(*args: str | Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "LONGVIL_NO_PROGRESS": "1"}
    return subprocess.run(
        [sys.executable, "-m", "longvil", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )


def _write(path: Path, data: Any) -> Path:
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"scene": {"detect": {"max_cost": "high"}}}, "scene.detect.max_cost"),
        ({"scene": {"relations": {"top_near_cm": 6.8}}}, "scene.relations.top_near_cm"),
        ({"scene": {"analysis": {"fps": 15, "max_side_px": 0.5}}}, "scene.analysis.max_side_px"),
    ],
)
def test_a_bad_vision_config_is_one_line_naming_the_file_and_the_field(
    tmp_path: Path, data: Any, field: str
) -> None:
    bad = _write(tmp_path / "bad.json", data)
    out = tmp_path / "out"
    r = _longvil(
        "imitate", DRAWER_VIDEO, "--objects", OBJECTS, "--out", out, "--vision-config", bad
    )
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert str(bad) in lines[0] and field in lines[0]
    assert "Traceback" not in r.stderr
    assert not (out / "Result.json").exists()


def _plan(out: Path) -> list[str]:
    code = json.loads((out / "Result.json").read_text(encoding="utf-8"))["code"]
    return [line for block in code for line in block.splitlines()]


@pytest.mark.slow
def test_a_changed_field_is_recorded_and_changes_the_plan(tmp_path: Path) -> None:
    """The default places the carrot into the box; with the box's into-radius shrunk the same
    video reads as behind it — and the trace records the value used."""
    base, tight = tmp_path / "base", tmp_path / "tight"
    cfg = _write(tmp_path / "tight.json", TIGHT_BOX)
    r = _longvil("imitate", DRAWER_VIDEO, "--objects", OBJECTS, "--out", base, "--no-cache")
    assert r.returncode == 0, r.stderr
    r = _longvil(
        "imitate", DRAWER_VIDEO, "--objects", OBJECTS, "--out", tight, "--no-cache",
        "--vision-config", cfg,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "blue_box_into=getpos('blue box','into')" in _plan(base)
    assert "blue_box_into=getpos('blue box','into')" not in _plan(tight)
    for out, radius in ((base, 0.085), (tight, 0.001)):
        trace = json.loads((out / "trace.json").read_text(encoding="utf-8"))
        assert trace["config"]["vision"]["scene"]["relations"]["into_radius_square_m"] == radius


@pytest.mark.slow
def test_bench_run_records_the_vision_config_in_run_json(tmp_path: Path) -> None:
    sid = "level2_8_tabletopcleanup_2"
    folder = tmp_path / "data" / "level2" / sid
    folder.mkdir(parents=True)
    shutil.copy(SYNTH / f"{sid}.json", folder / f"{sid}.json")
    shutil.copy(SYNTH / f"{sid}_clean.mp4", folder / f"{sid}_clean.mp4")
    cfg = _write(tmp_path / "v.json", {"scene": {"verify": {"min_margin": 0.2}}})
    pred = tmp_path / "pred"
    r = _longvil(
        "bench", "run", "--data", tmp_path / "data", "--out", pred, "--condition", "clean",
        "--no-progress", "--no-cache", "--vision-config", cfg,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert (pred / f"{sid}_clean" / "Result.json").is_file()
    run = json.loads((pred / "run.json").read_text(encoding="utf-8"))
    assert run["config"]["pipeline"]["vision"]["scene"]["verify"]["min_margin"] == 0.2
