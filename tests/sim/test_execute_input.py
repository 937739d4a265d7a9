"""``execute``'s task is read strictly and its result says what it can know (issue J 14-16):
non-finite positions and control characters are refused, overlapping objects are an impossible
scene (exit 2, not a program scattered by physics), a program ending with an object in the hand
matches the strict world that also holds it, and a program that never ran is ``ok=false``,
``matches_symbolic=null`` with the reason."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from longvil.errors import DatasetError
from longvil.jsonio import parse_json
from longvil.sim.execute import (
    _finite,
    execute_program,
    execution_differences,
    load_execution_task,
    scene_problem,
)
from longvil.world.strict import Support, WorldState
from tests.conftest import FIXTURES, SAMPLE_JSON
from tests.sim.support import BLOCKS, write_task


def _variant(tmp: Path, text: str) -> Path:
    path = tmp / "variant.json"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        ('"x": 0.1,', '"x": NaN,', "'NaN' is not a JSON number"),
        ('"x": 0.1,', '"x": Infinity,', "'Infinity' is not a JSON number"),
        ('"x": 0.1,', '"x": 1e400,', "out of range"),
        ('"red cylinder", "orange', '"red cylinder\\nimport os", "orange', "control character"),
    ],
)
def test_bad_task_files_are_refused(tmp_path: Path, old: str, new: str, words: str) -> None:
    text = json.dumps(BLOCKS)
    assert old in text
    with pytest.raises(DatasetError, match=words):
        load_execution_task(_variant(tmp_path, text.replace(old, new, 1)))


def test_a_bom_is_fine(tmp_path: Path) -> None:
    path = _variant(tmp_path, "\ufeff" + json.dumps(BLOCKS))
    assert load_execution_task(path).id == BLOCKS["id"]


def test_overlapping_objects_are_an_impossible_scene(tmp_path: Path) -> None:
    data = json.loads(json.dumps(BLOCKS))
    data["positions"]["green cuboid"] = {"x": -0.115, "y": -0.485, "z": 0.0}  # on the cylinder
    with pytest.raises(
        DatasetError, match=r"impossible: 'green cuboid' .* and 'red cylinder' .* overlap"
    ):
        load_execution_task(write_task(tmp_path, data))
    # side by side, touching, is a scene
    data["positions"]["green cuboid"] = {"x": -0.12 + 0.07, "y": -0.48, "z": 0.0}
    assert scene_problem(load_execution_task(write_task(tmp_path, data))) is None


def test_real_and_synthetic_scenes_are_possible(tmp_path: Path) -> None:
    files = [*FIXTURES.glob("synthetic/*.json"), FIXTURES / "level2_6_blockmanipulation_5.json"]
    if SAMPLE_JSON.is_file():
        files.append(SAMPLE_JSON)
    assert files
    for f in files:
        assert scene_problem(load_execution_task(f)) is None, f


def _state(held: str | None, **supports: Support) -> WorldState:
    return WorldState(supports, held, {})


def test_ending_with_the_same_object_in_hand_is_a_match() -> None:
    table = Support("table", None, 0.1, -0.45)
    physical = _state(
        "orange cube", **{"orange cube": Support("on", "the gripper"), "red cylinder": table}
    )
    symbolic = _state(
        "orange cube", **{"orange cube": Support("table", None, 0.0, -0.5), "red cylinder": table}
    )
    assert execution_differences(physical, symbolic) == []
    other = _state(None, **{"orange cube": table, "red cylinder": table})
    assert (
        execution_differences(physical, other)[0]
        == "the arm holds orange cube, the strict world nothing"
    )


def test_the_json_holds_no_nan() -> None:
    value = _finite({"a": [math.nan, 1.5, {"b": math.inf}], "c": (-math.inf, 2)})
    assert value == {"a": [None, 1.5, {"b": None}], "c": [None, 2]}
    parse_json(json.dumps(value, allow_nan=False))


def test_a_program_that_ends_holding_an_object_matches_the_strict_world(tmp_path: Path) -> None:
    task = load_execution_task(write_task(tmp_path))
    res = execute_program(task, "a=getpos('orange cube')\nmoveto(a)\npick()\n")
    assert res.physical.held == "orange cube" and res.symbolic.held == "orange cube"
    assert res.ok and res.matches_symbolic is True, res.differences


@pytest.mark.parametrize(
    ("program", "words"),
    [("", "empty"), ("# nothing\n\n", "empty"), ("import os\nos.system('true')\n", "line 1")],
)
def test_a_program_that_never_ran_is_not_compared(tmp_path: Path, program: str, words: str) -> None:
    task = load_execution_task(write_task(tmp_path))
    res = execute_program(task, program)
    assert res.ok is False and res.matches_symbolic is None
    assert res.reason is not None and words in res.reason
    out = res.to_json()
    assert out["matches_symbolic"] is None and out["reason"] == res.reason
