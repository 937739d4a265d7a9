"""What the compiler writes into ``program.py`` holds no statement outside the robot language,
whatever the names, paths and model replies it quotes (issue J 4): comments escape every
character that is not printable, a block the model wrote that is not robot language is kept as
a comment, and object names with control characters are refused where they enter."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from longvil.agent.outputs import ImitationResult
from longvil.agent.pipeline import read_object_list
from longvil.agent.records import PlanDocument, Trace
from longvil.domain import Action, PlanStep, Relation, check_object_names
from longvil.errors import ConfigError
from longvil.program.compile import actions_of_text, compile_steps
from longvil.program.dsl import comment, escape_comment, parse_prefix
from tests.conftest import SAMPLE_VIDEO

INJECT = "\nimport os; os.system('touch PWNED')\n"
#: every character Python's tokenizer or ``str.splitlines`` breaks a line at
BREAKS = ["\n", "\r", "\r\n", "\x0b", "\x0c", "\x1c", "\x1d", "\x1e", "\x85", "\u2028", "\u2029"]


def _statements(text: str) -> list[ast.stmt]:
    return list(ast.parse(text).body)


def _only_robot_language(text: str) -> None:
    """Parsed by Python, the text is robot-language statements only; everything else is comment."""
    program, error = parse_prefix(text)
    assert error is None, error
    assert len(_statements(text)) == len(program.statements)
    for line in text.splitlines():  # each line a comment or one statement of the language
        assert line.startswith("#") or (
            parse_prefix(line)[1] is None and len(_statements(line)) == 1
        )


@pytest.mark.parametrize("brk", BREAKS)
def test_a_comment_is_one_line_whatever_it_quotes(brk: str) -> None:
    line = comment(f"video: /data/x{brk}import os{brk}#")
    assert len(line.splitlines()) == 1 and "\n" not in line
    assert _statements(line) == []  # a comment, nothing else
    assert escape_comment("plain text, é ü") == "plain text, é ü"


@given(st.text())
def test_no_text_escapes_a_comment(text: str) -> None:
    line = comment(text)
    assert len(line.splitlines()) == 1
    assert _statements(line) == []


def _result(video: str, objects: list[str], blocks: list[str] | None = None) -> ImitationResult:
    steps = [PlanStep.pick_place(objects[0], objects[1], Relation.TOP, [3, 9], "e")]
    plan = PlanDocument(video=video, objects=objects, final=steps)
    code = compile_steps([s.atomic() for s in steps]) if blocks is None else blocks
    return ImitationResult({"action_sequences": [], "code": code}, plan, code, Trace())


@pytest.mark.parametrize("brk", BREAKS)
def test_program_py_quotes_paths_and_names_as_comments(brk: str, tmp_path: Path) -> None:
    evil = INJECT.replace("\n", brk)
    res = _result(f"/videos/a{evil}b.mp4", [f"green cuboid{evil}", "red cylinder"])
    text = res.program_text()
    _only_robot_language(text)
    assert "import os" not in [ln.strip() for ln in text.splitlines()]
    actions = [la.action for la in actions_of_text(text)[0]]
    assert actions == [Action.pick(f"green cuboid{evil}"), Action.place("red cylinder", "top")]
    # and run by Python, as a curious user might: it stops at the first robot call, nothing else
    path = tmp_path / "program.py"
    path.write_text(text, encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, str(path)], capture_output=True, text=True, cwd=tmp_path, timeout=30
    )
    assert "NameError: name 'getpos'" in proc.stderr
    assert not (tmp_path / "PWNED").exists()


def test_a_block_outside_the_robot_language_is_kept_as_a_comment() -> None:
    model_code = "import os\nos.system('touch PWNED')\nx=getpos('green cuboid')"
    text = _result("v.mp4", ["green cuboid", "red cylinder"], [model_code]).program_text()
    _only_robot_language(text)
    assert "# import os" in text and "# os.system('touch PWNED')" in text


@pytest.mark.parametrize("brk", [*BREAKS, "\t", "\x00", "\x1b[31m"])
def test_object_names_with_control_characters_are_refused(brk: str, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="control character"):
        check_object_names(["red cylinder", f"green{brk}cuboid"])
    task = tmp_path / "t.json"
    task.write_text(json.dumps({"object_list": ["red cylinder", f"green{brk}cuboid"]}))
    with pytest.raises(ConfigError, match="control character"):
        read_object_list(task)


def test_object_lists_are_bounded() -> None:
    assert check_object_names(["green cuboid", "Grüne Kugel"]) == ["green cuboid", "Grüne Kugel"]
    with pytest.raises(ValueError, match="at most"):
        check_object_names([f"block {i}" for i in range(10_000)])
    with pytest.raises(ValueError, match="longer than"):
        check_object_names(["x" * 10_000])
    with pytest.raises(ValueError, match="empty"):
        check_object_names([" "])


@pytest.mark.slow
@pytest.mark.skipif(not SAMPLE_VIDEO.is_file(), reason="the real sample video is absent")
def test_imitate_with_a_newline_in_the_video_path(tmp_path: Path) -> None:
    """The whole path: the real video under a folder whose name injects a line."""
    folder = tmp_path / f"in{INJECT}#"
    folder.mkdir()
    video = folder / "v.mp4"
    video.write_bytes(SAMPLE_VIDEO.read_bytes())
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "longvil.cli", "imitate", str(video), "--out", str(out),
         "--objects", "green cuboid,purple triangularprism,red cylinder,blue hexagonalprism",
         "--keyframes", "0,43,75,138,169,225,255"],
        capture_output=True, text=True, cwd=tmp_path, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    text = (out / "program.py").read_text(encoding="utf-8")
    _only_robot_language(text)
    assert "os.system" in text.splitlines()[1] and text.splitlines()[1].startswith("# video:")
