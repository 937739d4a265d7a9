"""The reply parsers on every reply of the recorded GPT-4o transcripts, and on hand-written forms."""

from __future__ import annotations

import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from longvil.agent import parse
from longvil.agent.parse import Label, resolve_mention
from longvil.domain import CATALOG, Relation
from longvil.errors import ModelReplyError
from tests.agent.support import OBJECTS, recorded, recorded_getplan_reply, tool_output
from tests.conftest import FIXTURES


def descriptions(steps: list[parse.ParsedStep]) -> list[str | None]:
    return [s.step.description if s.step is not None else None for s in steps]


GT_PLAN = [
    "A hand picks up the green cuboid and then places it in front of the purple triangularprism.",
    "A hand picks up the purple triangularprism and then places it to the left of the blue hexagonalprism.",
    "A hand picks up the red cylinder and then places it on top of the blue hexagonalprism.",
]


def test_recorded_getplan_reply_is_three_pick_and_places() -> None:
    steps = parse.parse_plan(recorded_getplan_reply(), None, OBJECTS)
    assert descriptions(steps) == GT_PLAN
    assert [s.step.frames for s in steps if s.step] == [[43, 75], [138, 169], [225, 255]]
    assert steps[0].step is not None
    assert steps[0].step.explanation.startswith("The green cuboid and the purple triangularprism")
    assert [str(a) for s in steps if s.step for a in s.step.atomic()] == [
        "pick('green cuboid')",
        "place('purple triangularprism','front')",
        "pick('purple triangularprism')",
        "place('blue hexagonalprism','left')",
        "pick('red cylinder')",
        "place('blue hexagonalprism','top')",
    ]


# Every assistant / tool message of Planlogs.json read as a plan: the expected steps
# (None = rejected), or an error when the message holds no action at all.
PLAN_EXPECT: dict[int, list[str | None] | type[Exception]] = {
    2: ModelReplyError,  # the agent's plan of work: no action sentence
    3: ModelReplyError,  # AddFrames' output: a list of frame numbers
    4: ModelReplyError,
    5: GT_PLAN,
    # the agent's restatement invents an "orange cube": those two steps are rejected
    6: [
        None,
        None,
        "A hand picks up the purple triangularprism and then places it to the left of the blue hexagonalprism.",
        "A hand picks up the red cylinder and then places it to the right of the blue hexagonalprism.",
    ],
    7: ModelReplyError,  # a file-not-found error
    8: ModelReplyError,  # only questions ("Did a hand pick up ...?")
    9: [None, None],  # TemporalVerify output: "places it near ..." has no relation
    10: ModelReplyError,
    11: ModelReplyError,  # SpatialVerify output: no action
    12: GT_PLAN,
    13: ModelReplyError,
    14: GT_PLAN,
    15: ModelReplyError,
    16: GT_PLAN,  # final_answer([...]) in a code block
    17: GT_PLAN,  # its printed Python list
}


def test_every_planlog_message_has_an_expectation() -> None:
    log = recorded("Planlogs")
    replies = {i for i, m in enumerate(log) if m["role"] in ("assistant", "tool-response")}
    assert replies == set(PLAN_EXPECT)


@pytest.mark.parametrize("index", sorted(PLAN_EXPECT))
def test_planlog_message_as_plan(index: int) -> None:
    text = recorded("Planlogs")[index]["content"]
    expect = PLAN_EXPECT[index]
    if isinstance(expect, type):
        with pytest.raises(expect, match="no JSON plan and no action sentence"):
            parse.parse_plan(text, None, OBJECTS)
        return
    steps = parse.parse_plan(text, None, OBJECTS)
    assert descriptions(steps) == expect
    for s in steps:
        if s.step is None:
            assert s.problems  # a rejection always says why
        else:
            for a in s.step.atomic():
                assert a.obj is None or a.obj in OBJECTS


def test_invented_object_is_rejected_with_reason() -> None:
    steps = parse.parse_plan(recorded("Planlogs")[6]["content"], None, OBJECTS)
    assert "orange cube" in steps[0].problems[0]
    assert "not an object of this scene" in steps[0].problems[0]


def test_recorded_temporal_verify_outputs() -> None:
    """Message 9 holds three TemporalVerify outputs printed together."""
    text = tool_output(recorded("Planlogs")[9])
    out = parse.parse_temporal_batch(text, None, OBJECTS, [1, 2, 3])
    assert out[1].label is Label.UNCLEAR and out[1].relation is Relation.LEFT
    assert out[2].label is Label.UNCLEAR and out[2].relation is Relation.FRONT
    assert "not clearly in front of" in out[1].explanation
    # the third output has no "Query Answer:" and is merged into the second segment
    assert 3 not in out


def test_single_temporal_reply_from_the_upstream_prompt_example() -> None:
    log = recorded("Planlogs")
    system = log[0]["content"]
    start = system.index("verification_action_4 Video Summary:")
    end = system.index("verification_action_5 Video Summary:")
    reply = parse.parse_temporal(system[start:end], None, [*OBJECTS, "orange cube"])
    assert reply.label is Label.NO
    assert reply.observed is not None and reply.observed.step is not None
    assert reply.observed.step.description.endswith("to the right of the green cuboid.")
    assert reply.relation is Relation.RIGHT


def test_recorded_spatial_verify_outputs() -> None:
    text = tool_output(recorded("Planlogs")[11])
    pairs = {
        1: ("green cuboid", "purple triangularprism"),
        2: ("purple triangularprism", "blue hexagonalprism"),
    }
    out = parse.parse_spatial_batch(text, None, OBJECTS, [1, 2], pairs)
    # "The green block is in front of the blue block." — unique colours name the objects
    assert (out[1].subject, out[1].relation, out[1].reference) == (
        "green cuboid",
        Relation.FRONT,
        "blue hexagonalprism",
    )
    assert (out[2].subject, out[2].relation, out[2].reference) == (
        "purple triangularprism",
        Relation.LEFT,
        "blue hexagonalprism",
    )


def test_spatial_single_sentence_and_inside() -> None:
    objs = ["carrot", "white bowl", "drawer"]
    r = parse.parse_spatial("The carrot is inside the white bowl.", None, objs)
    assert (r.subject, r.relation, r.reference) == ("carrot", Relation.INTO, "white bowl")
    r = parse.parse_spatial(
        "The purple triangular is to the right of the green cuboid.", None, OBJECTS
    )
    assert (r.subject, r.relation, r.reference) == (
        "purple triangularprism",
        Relation.RIGHT,
        "green cuboid",
    )
    r = parse.parse_spatial("I cannot tell.", None, objs)
    assert r.relation is None and r.problems


# Codelogs.json: GenerateCode output (3), CodeVerify output (5), other messages.
def test_recorded_generate_code_output() -> None:
    blocks = parse.extract_code_blocks(tool_output(recorded("Codelogs")[3]))
    assert len(blocks) == 3
    assert blocks[0].split("\n")[0] == "green_cuboid_pos = getpos('green cuboid')"
    assert (
        blocks[2].split("\n")[3] == "blue_hexagonalprism_top = getpos('blue hexagonalprism', 'top')"
    )
    from longvil.program.check import check_blocks

    assert check_blocks(blocks, OBJECTS).ok


def test_recorded_code_verify_output() -> None:
    text = tool_output(recorded("Codelogs")[5])
    verdicts = parse.parse_code_verdicts(text, None, 3)
    assert [v.ok for v in verdicts] == [True, True, False]
    assert "Used 'top' instead of 'front'" in verdicts[2].reason
    blocks = parse.extract_code_blocks(text)
    assert len(blocks) == 4  # the three quoted blocks and the correction
    assert "getpos('blue hexagonalprism', 'front')" in blocks[-1]


def test_every_codelog_reply_is_covered() -> None:
    log = recorded("Codelogs")
    replies = {i for i, m in enumerate(log) if m["role"] in ("assistant", "tool-response")}
    # 3: GenerateCode output, 5: CodeVerify output (tests above); 2/4/6/8 and 7/9 below
    assert replies == {2, 3, 4, 5, 6, 7, 8, 9}


@pytest.mark.parametrize("index", [2, 4, 6, 8])
def test_codelog_agent_messages_hold_code(index: int) -> None:
    """The agent's own messages: their code is tool calls, not robot programs."""
    from longvil.program.check import check_blocks

    text = recorded("Codelogs")[index]["content"]
    blocks = parse.extract_code_blocks(text)
    assert blocks
    report = check_blocks(blocks, OBJECTS)
    if index in (6, 8):
        # messages 6 and 8 carry the final (corrected) code list as Python literals
        assert any("getpos('red cylinder')" in b for b in blocks)
    else:
        assert not report.ok  # GenerateCode(...) / CodeVerify(...) calls are not robot language


@pytest.mark.parametrize("index", [7, 9])
def test_codelog_execution_messages_are_not_code_verdicts(index: int) -> None:
    text = recorded("Codelogs")[index]["content"]
    assert all(v.ok is None for v in parse.parse_code_verdicts(text, None, 3))


def test_recorded_result_json_sentences() -> None:
    data = json.loads((FIXTURES / "recorded_gpt4o_Result.json").read_text())
    steps = [parse.parse_action_sentence(s, OBJECTS) for s in data["action_sequences"]]
    assert [s.step.description if s and s.step else None for s in steps] == [
        "A hand picks up the green cuboid and then places it in front of the blue hexagonalprism.",
        "A hand picks up the purple triangularprism and then places it to the left of the blue hexagonalprism.",
        "A hand picks up the red cylinder and then places it to the right of the purple triangularprism.",
    ]


# ---------------------------------------------------------------------------------------------
# Hand-written forms

DRAWER_OBJECTS = [
    "banana",
    "white bowl",
    "drawer",
    "chili",
    "carrot",
    "blue box",
    "blue hexagonalprism",
]


@pytest.mark.parametrize(
    ("sentence", "actions", "frames"),
    [
        ("A hand opens the drawer. (Frame 9) [No spatial relationship reasoning is needed for drawer actions.]",
         ["open()"], [9]),
        ("A hand closes the drawer. (Frames 40,52) [x]", ["close()"], [40, 52]),
        ("A hand picks up banana and then places it into white bowl. (Frames 2,5) [container]",
         ["pick('banana')", "place('white bowl','into')"], [2, 5]),
        ("Pick up the chili and place the chili into the drawer.",
         ["pick('chili')", "place('drawer','into')"], []),
        ("2) **A hand picks up the carrot and then places it on the top of the white bowl.** (Frames 10-33)",
         ["pick('carrot')", "place('white bowl','top')"], [10, 33]),
        ("- A hand picks up the blue block and then places it to the right of the banana. (Frames 1, 2)",
         ["pick('blue hexagonalprism')", "place('banana','right')"], [1, 2]),
    ],
)  # fmt: skip
def test_sentence_forms(sentence: str, actions: list[str], frames: list[int]) -> None:
    parsed = parse.parse_action_sentence(sentence, DRAWER_OBJECTS)
    assert parsed is not None and parsed.step is not None, parsed
    assert [str(a) for a in parsed.step.atomic()] == actions
    assert parsed.step.frames == frames


@pytest.mark.parametrize(
    ("sentence", "problem"),
    [
        (
            "A hand picks up the carrot and then places it behind and to the right of the white bowl.",
            "compound",
        ),
        (
            "A hand picks up the carrot and then places it near the white bowl.",
            "no spatial relation",
        ),
        (
            "A hand picks up the eggplant and then places it into the white bowl.",
            "'the eggplant' is not an object",
        ),
        (
            "A hand picks up the carrot and then places it into the red bowl.",
            "'the red bowl' is not an object",
        ),
        (
            "A hand picks up the carrot and then places it on top of the carrot.",
            "relative to itself",
        ),
    ],
)
def test_sentences_rejected(sentence: str, problem: str) -> None:
    parsed = parse.parse_action_sentence(sentence, DRAWER_OBJECTS)
    assert parsed is not None and parsed.step is None
    assert any(problem in p for p in parsed.problems), parsed.problems


def test_drawer_action_without_a_drawer_is_rejected() -> None:
    parsed = parse.parse_action_sentence("A hand opens the drawer. (Frame 9)", OBJECTS)
    assert parsed is not None and parsed.step is None
    assert "no drawer" in parsed.problems[0]


def test_json_plan_with_aliases_and_sentences() -> None:
    reply = json.dumps(
        {
            "actions": [
                {"type": "pick_place", "object": "the Green Cuboid", "relation": "in front of",
                 "reference": "blue hexagonal prism", "frames": [43, 75], "reason": "r"},
                {"sentence": "A hand picks up the red cylinder and then places it on top of the blue hexagonalprism.",
                 "frames": "225, 255"},
                {"type": "pick_place", "object": "orange cube", "relation": "left", "reference": "red cylinder"},
                {"type": "pick_place", "object": "red cylinder", "relation": "beside", "reference": "green cuboid"},
            ]
        }
    )  # fmt: skip
    steps = parse.parse_plan(reply, None, OBJECTS)
    assert [str(a) for a in steps[0].step.atomic()] == [  # type: ignore[union-attr]
        "pick('green cuboid')",
        "place('blue hexagonalprism','front')",
    ]
    assert steps[1].step is not None and steps[1].step.frames == [225, 255]
    assert steps[2].step is None and "orange cube" in steps[2].problems[0]
    assert steps[3].step is None and "unknown relation 'beside'" in steps[3].problems[0]


def test_fenced_json_and_no_actions() -> None:
    fenced = "Here you go:\n```json\n" + json.dumps({"actions": []}) + "\n```"
    assert parse.parse_plan(fenced, None, OBJECTS) == []
    assert parse.parse_plan("No actions are visible in these frames.", None, OBJECTS) == []
    with pytest.raises(ModelReplyError):
        parse.parse_plan("The image is too dark to say.", None, OBJECTS)


def test_code_blocks_forms() -> None:
    blocks = parse.extract_code_blocks('{"blocks": [{"block": 1, "code": "open()"}]}')
    assert blocks == ["open()"]
    assert parse.numbered_code_blocks('{"blocks": [{"block": 2, "code": "close()"}]}') == {
        2: "close()"
    }
    fenced = "```python\na_pos=getpos('a')\nmoveto(a_pos)\npick()\n```"
    assert parse.extract_code_blocks(fenced) == ["a_pos=getpos('a')\nmoveto(a_pos)\npick()"]
    program = "a=getpos('x')\nmoveto(a)\npick()\nb=getpos('y','left')\nmoveto(b)\nplace()\nopen()"
    assert parse.split_program(program) == [
        "a=getpos('x')\nmoveto(a)\npick()\nb=getpos('y','left')\nmoveto(b)\nplace()",
        "open()",
    ]


# ---------------------------------------------------------------------------------------------
# resolve_mention


def test_resolve_mention_examples() -> None:
    assert resolve_mention("the green cuboid", OBJECTS) == "green cuboid"
    assert resolve_mention("purple triangular prism", OBJECTS) == "purple triangularprism"
    assert resolve_mention("the green block", OBJECTS) == "green cuboid"
    assert resolve_mention("the red one", OBJECTS) == "red cylinder"
    assert resolve_mention("orange cube", OBJECTS) is None
    assert resolve_mention("the red one", ["red cylinder", "tomato"]) is None  # two red objects
    assert (
        resolve_mention("the blue block", ["blue box", "blue hexagonalprism"])
        == "blue hexagonalprism"
    )
    assert resolve_mention("", OBJECTS) is None


NAMES = sorted(CATALOG)


@given(st.lists(st.sampled_from(NAMES), min_size=1, max_size=6, unique=True), st.text(max_size=40))
def test_resolve_mention_never_invents(objects: list[str], mention: str) -> None:
    got = resolve_mention(mention, objects)
    assert got is None or got in objects


@given(st.lists(st.sampled_from(NAMES), min_size=1, max_size=8, unique=True), st.data())
def test_resolve_mention_exact_names(objects: list[str], data: st.DataObject) -> None:
    name = data.draw(st.sampled_from(objects))
    assert resolve_mention(name, objects) == name
    assert resolve_mention(f"the {name.upper()}", objects) == name
