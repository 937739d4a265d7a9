"""Property tests: the parser round-trips, and nothing but ProgramError ever escapes."""

from __future__ import annotations

import keyword

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from longvil.bench.dataset import validate_task
from longvil.bench.metrics import reference_of, score_strict_blocks
from longvil.domain import Relation
from longvil.errors import ProgramError
from longvil.program.compile import actions_of_text, interpret_prefix
from longvil.program.dsl import (
    FUNCTIONS,
    Call,
    GetPos,
    MoveTo,
    Program,
    parse_prefix,
    parse_program,
    render_program,
)
from longvil.world.strict import StrictWorld

OBJECTS = ["red cylinder", "green cuboid", "white bowl", "drawer", "blue box", "tomato"]

identifiers = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,12}", fullmatch=True).filter(
    lambda s: not keyword.iskeyword(s) and s not in FUNCTIONS and s not in ("True", "False", "None")
)
names = st.one_of(
    st.sampled_from(OBJECTS),
    st.text(min_size=1, max_size=20).filter(lambda s: s.strip() != "" and "\x00" not in s),
)
relations = st.one_of(st.none(), st.sampled_from(list(Relation)))

statements = st.one_of(
    st.builds(GetPos, identifiers, names, relations),
    st.builds(MoveTo, identifiers),
    st.builds(lambda o, r: MoveTo(None, o, r), names, relations),
    st.builds(Call, st.sampled_from(["pick", "place", "open", "close"])),
)
programs = st.lists(statements, max_size=30).map(lambda xs: Program(tuple(xs)))


@given(programs)
@settings(max_examples=300)
def test_parse_of_render_is_identity(program: Program) -> None:
    text = render_program(program)
    assert parse_program(text) == program
    assert render_program(parse_program(text)) == text


def _noisy(text: str, draw: st.DrawFn) -> str:
    out = []
    for line in text.split("\n"):
        if draw(st.booleans()):
            line = line.replace("=", " = ", 1).replace("','", "', '")
        if draw(st.booleans()):
            line = line + "  # note"
        out.append(line)
        if draw(st.booleans()):
            out.append("# comment line")
    return "\n".join(out)


known_statements = st.one_of(
    st.builds(GetPos, identifiers, st.sampled_from(OBJECTS), relations),
    st.builds(MoveTo, identifiers),
    st.builds(Call, st.sampled_from(["pick", "place", "open", "close"])),
)


@given(st.lists(known_statements, max_size=30).map(lambda xs: Program(tuple(xs))), st.data())
@settings(max_examples=200)
def test_render_of_parse_ignores_spacing_and_comments(
    program: Program, data: st.DataObject
) -> None:
    noisy = _noisy(render_program(program), data.draw)
    assert parse_program(noisy) == program


line_pool = st.one_of(
    statements.map(lambda s: render_program(Program((s,)))),
    st.sampled_from(
        [
            "import os",
            "x = 1",
            "pick(1)",
            "moveto()",
            "place('a')",
            "getpos('a')",
            "(",
            "while True: pass",
            "__import__('os').system('true')",
            "open('/etc/passwd')",
            "def f(): pass",
            "  pick()",
            "\t",
            "moveto(x.y)",
        ]
    ),
    st.text(max_size=30),
)


@given(st.lists(line_pool, max_size=25))
@settings(max_examples=400, suppress_health_check=[HealthCheck.too_slow])
def test_only_program_errors_escape(lines: list[str]) -> None:
    text = "\n".join(lines)
    located, error = actions_of_text(text)
    assert error is None or isinstance(error, ProgramError)
    world = StrictWorld(OBJECTS, {o: (0.1 * i, -0.4) for i, o in enumerate(OBJECTS)})
    for i, la in enumerate(located):
        try:
            world.apply(la.action, i, la.line)
        except ProgramError:
            break
    prog, err = parse_prefix(text)
    assert err is None or isinstance(err, ProgramError)
    interpret_prefix(prog)


@given(st.lists(statements, max_size=40))
@settings(max_examples=300)
def test_strict_world_raises_only_program_errors(stmts: list[object]) -> None:
    program = Program(tuple(stmts))  # type: ignore[arg-type]
    located, _ = interpret_prefix(program)
    world = StrictWorld(
        OBJECTS, {o: (0.1 * i, -0.4) for i, o in enumerate(OBJECTS)}, drawer_open=True
    )
    for i, la in enumerate(located):
        try:
            world.apply(la.action, i, la.line)
        except ProgramError:
            continue  # keep going: the world must stay consistent after a refused action
    state = world.state()
    assert set(state.supports) == set(OBJECTS)


TASK = validate_task(
    {
        "id": "level1_0_tabletopcleanup_1",
        "object_list": OBJECTS,
        "level": 1,
        "positions": {
            o: {"x": 0.1 * i - 0.25, "y": -0.4, "z": 0.03} for i, o in enumerate(OBJECTS)
        },
        "code": [
            "t=getpos('tomato')",
            "moveto(t)",
            "pick()",
            "b=getpos('white bowl','into')",
            "moveto(b)",
            "place()",
        ],
    }
)
REF = reference_of(TASK)


@given(st.lists(line_pool, max_size=25))
@settings(max_examples=200, suppress_health_check=[HealthCheck.too_slow])
def test_scores_are_always_defined(lines: list[str]) -> None:
    out = score_strict_blocks(TASK, ["\n".join(lines)], REF)
    assert out.status in ("ok", "invalid")
    assert 0.0 <= out.SMS <= 1.0 and out.EMA in (0.0, 1.0) and out.FSA in (0.0, 1.0)
    if out.status == "invalid":
        assert out.EMA == 0.0 and out.FSA == 0.0
