"""The static checker: every issue kind with its block, line and message."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from longvil.domain import Action, Relation
from longvil.program.check import IssueKind, check_blocks, infer_drawer_open
from longvil.program.compile import compile_steps

OBJECTS = ["blue hexagonalprism", "green cuboid", "purple triangularprism", "red cylinder"]
DRAWER = ["carrot", "white bowl", "drawer"]


def pp(obj: str, rel: str, ref: str) -> list[Action]:
    return [Action.pick(obj), Action.place(ref, Relation(rel))]


def block(obj: str, rel: str, ref: str) -> str:
    return compile_steps([pp(obj, rel, ref)])[0]


def kinds(
    blocks: list[str], objects: list[str], expected: list[list[Action]] | None = None
) -> list[tuple[int, str, int | None]]:
    report = check_blocks(blocks, objects, expected)
    return [(i.block, i.kind.value, i.line) for i in report.issues]


def test_compiled_plan_passes() -> None:
    steps = [
        pp("green cuboid", "front", "blue hexagonalprism"),
        pp("red cylinder", "top", "green cuboid"),
    ]
    report = check_blocks(compile_steps(steps), OBJECTS, steps)
    assert report.ok, report.summary()
    assert report.blocks[1].actions == steps[1]


def test_unknown_object_names_the_intended_one() -> None:
    b = "p=getpos('purple triangular prism')\nmoveto(p)\npick()\nq=getpos('red cylinder','left')\nmoveto(q)\nplace()"
    report = check_blocks([b], OBJECTS)
    (issue,) = [i for i in report.issues if i.kind is IssueKind.OBJECT]
    assert issue.line == 1
    assert "did you mean 'purple triangularprism'" in issue.message
    assert str(issue).startswith("block 1, line 1: ")


def test_invented_object_has_no_suggestion() -> None:
    b = block("orange cube", "left", "red cylinder")
    report = check_blocks([b], OBJECTS)
    msgs = [i.message for i in report.issues if i.kind is IssueKind.OBJECT]
    assert (
        msgs
        and "did you mean" not in msgs[0]
        and "'orange cube' is not in the object list" in msgs[0]
    )


def test_unknown_relation() -> None:
    b = "a=getpos('green cuboid')\nmoveto(a)\npick()\nb=getpos('red cylinder','on')\nmoveto(b)\nplace()"
    assert kinds([b], OBJECTS) == [(0, "relation", 4)]


def test_order_errors() -> None:
    place_first = "b=getpos('red cylinder','left')\nmoveto(b)\nplace()"
    assert (0, "order", 3) in kinds([place_first], OBJECTS)
    no_moveto = "pick()"
    assert kinds([no_moveto], OBJECTS) == [(0, "order", 1)]
    pick_at_relation = "b=getpos('red cylinder','left')\nmoveto(b)\npick()"
    assert kinds([pick_at_relation], OBJECTS)[0][1] == "order"
    held = "a=getpos('green cuboid')\nmoveto(a)\npick()"
    report = check_blocks([held], OBJECTS)
    assert [i.kind for i in report.issues] == [IssueKind.ORDER]
    assert "still holding 'green cuboid'" in report.issues[0].message


def test_language_errors() -> None:
    assert kinds(["import os"], OBJECTS)[0][1] == "language"
    assert kinds(["moveto(x"], OBJECTS)[0][1] == "language"
    assert kinds([""], OBJECTS) == [(0, "language", None)]


def test_drawer_must_be_open_before_into() -> None:
    into = block("carrot", "into", "drawer")
    # the first drawer event is "into": it is assumed to start open
    assert check_blocks([into], DRAWER).ok
    report = check_blocks(["close()", into], DRAWER)
    assert [(i.block, i.kind) for i in report.issues] == [(1, IssueKind.DRAWER)]
    assert "closed" in report.issues[0].message
    assert check_blocks(["open()", into, "close()"], DRAWER).ok
    twice = check_blocks(["open()", "open()"], DRAWER)
    assert [(i.block, i.kind) for i in twice.issues] == [(1, IssueKind.DRAWER)]
    assert check_blocks(["open()"], OBJECTS).issues[0].kind is IssueKind.DRAWER  # no drawer at all


def test_drawer_state_can_be_given() -> None:
    into = block("carrot", "into", "drawer")
    assert not check_blocks([into], DRAWER, drawer_open=False).ok
    assert check_blocks([into], DRAWER, drawer_open=True).ok


def test_precondition_in_the_strict_world() -> None:
    stack = [
        block("red cylinder", "top", "green cuboid"),
        block("green cuboid", "left", "blue hexagonalprism"),
    ]
    report = check_blocks(stack, OBJECTS)
    assert [(i.block, i.kind) for i in report.issues] == [(1, IssueKind.PRECONDITION)]
    assert "'red cylinder' is on top of it" in report.issues[0].message
    not_container = check_blocks([block("green cuboid", "into", "red cylinder")], OBJECTS)
    assert "not a container" in not_container.issues[0].message


def test_conformance_to_the_plan() -> None:
    steps = [pp("green cuboid", "front", "blue hexagonalprism")]
    wrong = [block("green cuboid", "behind", "blue hexagonalprism")]
    report = check_blocks(wrong, OBJECTS, steps)
    assert [i.kind for i in report.issues] == [IssueKind.CONFORMANCE]
    assert "place('blue hexagonalprism','behind')" in report.issues[0].message
    assert "place('blue hexagonalprism','front')" in report.issues[0].message
    missing = check_blocks([], OBJECTS, steps)
    assert missing.issues[0].message == "no code block for plan step 1"


def test_infer_drawer_open() -> None:
    assert infer_drawer_open([Action.open()], DRAWER) is False
    assert infer_drawer_open([Action.close()], DRAWER) is True
    assert (
        infer_drawer_open([Action.pick("carrot"), Action.place("drawer", "into")], DRAWER) is True
    )
    assert infer_drawer_open([], DRAWER) is False


@pytest.mark.parametrize("rel", [r.value for r in Relation if r.is_horizontal or r is Relation.TOP])
def test_every_relation_block_passes(rel: str) -> None:
    steps = [pp("green cuboid", rel, "red cylinder")]
    assert check_blocks(compile_steps(steps), OBJECTS, steps).ok


@given(st.lists(st.tuples(st.sampled_from(OBJECTS), st.sampled_from(["left", "right", "front", "behind"]),
                          st.sampled_from(OBJECTS)), min_size=1, max_size=6))  # fmt: skip
def test_compiled_table_moves_always_pass(moves: list[tuple[str, str, str]]) -> None:
    steps = [pp(o, r, ref) for o, r, ref in moves if o != ref]
    if not steps:
        return
    report = check_blocks(compile_steps(steps), OBJECTS, steps)
    assert report.ok, report.summary()
