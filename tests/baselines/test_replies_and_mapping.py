"""Reading the baselines' answers and mapping GPT-4V's actions onto the robot language."""

from __future__ import annotations

import pytest

from longvil.baselines.gpt4v import fit_short_side, uniform_frames
from longvil.baselines.gpt4v_plan import map_task_sequence, parse_call, read_dict, task_sequence
from longvil.baselines.prompting import parse_turns, render_turns
from longvil.baselines.seedo_replies import (
    drop_reply,
    is_manipulating,
    labelled_value,
    object_list_reply,
)
from longvil.domain import Relation
from longvil.errors import ConfigError

OBJECTS = ["blue hexagonalprism", "green cuboid", "white bowl", "red cylinder", "drawer"]


@pytest.mark.parametrize(
    ("text", "obj", "rel", "ref"),
    [
        ("Drop green cuboid to the left of the blue hexagonal prism", "green cuboid", "left", "blue hexagonalprism"),
        ("Drop red cylinder in the white bowl", "red cylinder", "into", "white bowl"),
        ("Drop the red cylinder on top of the blue hexagonalprism.", "red cylinder", "top", "blue hexagonalprism"),
        ("Drop green cuboid at the back of the red cylinder", "green cuboid", "behind", "red cylinder"),
        ("**Drop** green block (ID:3) in front of the red cylinder (ID:2)", "green cuboid", "front", "red cylinder"),
        ("Sure.\nDrop green cuboid to the right of the white bowl", "green cuboid", "right", "white bowl"),
    ],
)  # fmt: skip
def test_drop_replies(text: str, obj: str, rel: str, ref: str) -> None:
    d = drop_reply(text, OBJECTS)
    assert (d.obj, d.relation, d.reference, d.problems) == (obj, Relation(rel), ref, ())


def test_drop_reply_problems() -> None:
    d = drop_reply("Drop orange cube to the left of the red cylinder", OBJECTS)
    assert d.obj is None and d.reference == "red cylinder" and "orange cube" in d.problems[0]
    assert drop_reply("I cannot tell.", OBJECTS).relation is None


def test_labelled_answers() -> None:
    assert labelled_value("Object Picked: red block.", "Object Picked") == "red block"
    assert (
        labelled_value("reference object:  White Bowl (ID: 1)\nbecause", "Reference Object")
        == "White Bowl"
    )
    assert labelled_value("the red one", "Object Picked") is None
    assert object_list_reply("Number: 3\nObjects: a, b and c") == (3, ["a", "b", "c"])
    assert is_manipulating("Hand is manipulating an object.")
    assert not is_manipulating("Hand is not manipulating an object")


def test_parse_calls_and_dicts() -> None:
    assert parse_call("Put(<green_cuboid>, <white_bowl>)") == (
        "Put",
        ["green cuboid", "white bowl"],
    )
    assert parse_call('MoveHand("near the cup, left side")') == (
        "MoveHand",
        ["near the cup, left side"],
    )
    assert parse_call("Release()") == ("Release", [])
    assert parse_call("just some text") is None
    d = read_dict(
        "ok\n```python\n{'task_cohesion': {'task_sequence': ['Grab(<a>)']}, 'x': True}\n```"
    )
    assert d is not None and task_sequence(d) == ["Grab(<a>)"] and d["x"] is True
    assert read_dict("```python\n__import__('os').system('echo no')\n```") is None  # never run
    assert task_sequence({"task_cohesion": {"task_sequence": "Grab"}}) is None


def actions(seq: list[str]) -> list[str]:
    return [str(a) for st in map_task_sequence(seq, OBJECTS).steps for a in st.atomic()]


def test_mapping_rules() -> None:
    # Grab+PickUp -> one pick; Put on a block -> top; into a container -> into
    assert actions(["Grab(<green_cuboid>)", "PickUp(<green_cuboid>)", "MoveHand(\"above the bowl\")",
                    "Put(<green_cuboid>, <white_bowl>)", "Release(<green_cuboid>)",
                    "Grab(<red_cylinder>)", "Put(<red_cylinder>, <green_cuboid>)", "Release(<red_cylinder>)"]) == [
        "pick('green cuboid')", "place('white bowl','into')",
        "pick('red cylinder')", "place('green cuboid','top')",
    ]  # fmt: skip
    # Release without Put: MoveHand's destination; its direction words cannot be expressed
    assert actions(["Grab(<green_cuboid>)", 'MoveHand("to the left of the red_cylinder")',
                    "Release(<green_cuboid>)"]) == ["pick('green cuboid')", "place('red cylinder','top')"]  # fmt: skip
    # no destination named, or still held at the end: the pick is left out
    plan = map_task_sequence(["Grab(<green_cuboid>)", 'MoveHand("up")', "Release(<green_cuboid>)",
                              "Grab(<red_cylinder>)"], OBJECTS)  # fmt: skip
    assert plan.steps == [] and len(plan.notes) == 2
    # the drawer: grasping its handle is no pick; SlideOpen/RotateOpen -> open
    assert actions(["MoveHand(\"near the drawer\")", "Grab(<drawer_handle>)", "SlideOpen(<drawer_handle>)",
                    "Release(<drawer_handle>)", "Grab(<drawer>)", "RotateOpen(<drawer>)", "Release(<drawer>)"]) == [
        "open()", "open()",
    ]  # fmt: skip
    # a second Put of the same grab moves the place
    assert actions(["Grab(<green_cuboid>)", "Put(<green_cuboid>, <red_cylinder>)",
                    "Put(<green_cuboid>, <white_bowl>)", "Release(<green_cuboid>)"]) == [
        "pick('green cuboid')", "place('white bowl','into')",
    ]  # fmt: skip
    # invented objects and unknown verbs never reach the plan
    plan = map_task_sequence(["Grab(<orange_cube>)", "Put(<orange_cube>, <white_bowl>)", "Release(<orange_cube>)",
                              "Grab(<green_cuboid>)", "Put(<green_cuboid>, <table>)", "SlideClose(<drawer>)"], OBJECTS)  # fmt: skip
    assert plan.steps == []
    assert any("orange cube" in n for n in plan.notes) and any(
        "SlideClose" in n for n in plan.notes
    )


def test_frame_selection_and_scaling() -> None:
    import numpy as np

    assert uniform_frames(312, 5) == [0, 78, 156, 233, 311]
    assert uniform_frames(3, 5) == [0, 1, 2]
    assert uniform_frames(1, 5) == [0]
    big = np.zeros((1080, 1920, 3), np.uint8)
    assert fit_short_side(big, 768, 2000).shape == (768, 1365, 3)
    assert fit_short_side(np.zeros((400, 3000, 3), np.uint8), 768, 2000).shape == (267, 2000, 3)
    small = np.zeros((540, 960, 3), np.uint8)
    assert fit_short_side(small, 768, 2000) is small


def test_prompt_files() -> None:
    for name in ("seedo_objects.md", "seedo_relevance.md"):
        turns = render_turns(name)
        assert [t.speaker for t in turns] == ["system", "user"]
    turns = render_turns("seedo_relation.md", objects="['a']", picked="x", reference="y")
    assert "relative to the y" in turns[1].text and "$" not in turns[1].text
    planner = render_turns("gpt4v_planner.md", environment='{"objects": []}', instruction="do it")
    assert planner[0].speaker == "system" and planner[-1].speaker == "user"
    assert '{"instruction": "do it"}' in planner[-1].text
    with pytest.raises(ConfigError, match="cannot fill"):
        render_turns("seedo_pick.md")
    with pytest.raises(ConfigError, match="needs at least one"):
        parse_turns("## system\nonly a system message")
