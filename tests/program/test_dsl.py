from __future__ import annotations

import pytest

from longvil.domain import Action, Relation
from longvil.errors import ProgramError
from longvil.program.compile import compile_blocks, interpret, parse_atomic_action
from longvil.program.dsl import GetPos, MoveTo, parse_prefix, parse_program, render_program

PROGRAM = """green_cuboid_pos=getpos('green cuboid')   # where it is
moveto(green_cuboid_pos)
pick()
blue_hexagonalprism_front=getpos('blue hexagonalprism','front')
moveto(blue_hexagonalprism_front)
place()
open()
close()
"""


def test_parse_and_interpret() -> None:
    prog = parse_program(PROGRAM)
    assert prog.statements[0] == GetPos("green_cuboid_pos", "green cuboid")
    assert prog.statements[3] == GetPos(
        "blue_hexagonalprism_front", "blue hexagonalprism", Relation.FRONT
    )
    assert interpret(prog) == [
        Action.pick("green cuboid"),
        Action.place("blue hexagonalprism", "front"),
        Action.open(),
        Action.close(),
    ]
    assert render_program(prog) == PROGRAM.replace("   # where it is", "").strip()


@pytest.mark.parametrize(
    "text, line, reason",
    [
        ("pick()\nfly()", 2, "unknown function 'fly'"),
        ("x=getpos('a')\nos.system('ls')", 2, "only calls of the six robot functions"),
        ("import os", 1, "Import statements are not allowed"),
        ("pick(1)", 1, "pick() takes 0 argument(s), 1 given"),
        ("x=getpos('a','b','c')", 1, "getpos() takes 1 or 2 argument(s)"),
        ("x=getpos(obj='a')", 1, "no keyword arguments"),
        ("x=getpos(name)", 1, "must be a string literal"),
        ("x=getpos(f'{a}')", 1, "must be a string literal"),
        ("x=getpos('a','sideways')", 1, "unknown relation 'sideways'"),
        ("\n\nx=getpos('a'", 3, "syntax error"),
        ("x=1", 1, "only getpos(...) may be assigned"),
        ("x, y = getpos('a')", 1, "single variable name"),
        ("pick = getpos('a')", 1, "robot function name"),
        ("getpos('a')", 1, "must be assigned"),
        ("moveto('a')", 1, "moveto() takes a variable"),
        ("'docstring'", 1, "Expr statements are not allowed"),
        ("for i in range(3):\n    pick()", 1, "For statements are not allowed"),
    ],
)
def test_errors_name_line_and_reason(text: str, line: int, reason: str) -> None:
    with pytest.raises(ProgramError) as info:
        parse_program(text)
    assert info.value.line == line
    assert reason in info.value.reason


@pytest.mark.parametrize(
    "text, reason",
    [
        ("pick()", "pick() before any moveto"),
        ("moveto(x)", "undefined variable 'x'"),
        ("a=getpos('a','top')\nmoveto(a)\npick()", "pick needs the object's own position"),
        ("a=getpos('a')\nmoveto(a)\nplace()", "place needs a relation"),
    ],
)
def test_interpretation_errors(text: str, reason: str) -> None:
    with pytest.raises(ProgramError) as info:
        interpret(parse_program(text))
    assert reason in info.value.reason


def test_prefix_before_syntax_error() -> None:
    prog, err = parse_prefix("a=getpos('a')\nmoveto(a)\npick(\n")
    assert err is not None and len(prog) == 2


def test_earliest_error_wins() -> None:
    prog, err = parse_prefix("a=getpos('a')\nimport os\nmoveto(a)\npick(\n")
    assert err is not None and err.line == 2 and len(prog) == 1


def test_pathological_input_is_a_program_error() -> None:
    for text in ["(" * 10_000, "\x00", "x" * 300_000, "pick()" + "\n" * 5 + "+" * 1000]:
        with pytest.raises(ProgramError):
            parse_program(text)


def test_compile_uses_published_naming() -> None:
    blocks = compile_blocks(
        [Action.pick("green cuboid"), Action.place("blue hexagonalprism", "top"), Action.open()]
    )
    assert blocks == [
        "green_cuboid_pos=getpos('green cuboid')\nmoveto(green_cuboid_pos)\npick()\n"
        "blue_hexagonalprism_top=getpos('blue hexagonalprism','top')\nmoveto(blue_hexagonalprism_top)\nplace()",
        "open()",
    ]


def test_inline_moveto_round_trips() -> None:
    prog = parse_program("moveto(getpos('x','left'))")
    assert prog.statements[0] == MoveTo(None, "x", Relation.LEFT)
    assert parse_program(render_program(prog)) == prog


def test_atomic_actions() -> None:
    assert parse_atomic_action("place('blue hexagonalprism','front')") == Action.place(
        "blue hexagonalprism", "front"
    )
    assert parse_atomic_action("open()") == Action.open()
    with pytest.raises(ProgramError):
        parse_atomic_action("place('x','near')")
