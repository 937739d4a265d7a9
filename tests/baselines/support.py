"""Scripted answers for the baselines' roles, shaped like a model's, and result helpers."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from longvil.vlm.testing import RecordedRequest

#: The demonstration of the shared sample, as SeeDo would describe its three drops.
SEEDO_DROPS = [
    ("green cuboid", "in front of", "blue hexagonal prism"),
    ("purple triangular prism", "to the left of", "blue hexagonal prism"),
    ("red cylinder", "on top of", "blue hexagonal prism"),
]
GT_ACTIONS = [
    "pick('green cuboid')", "place('blue hexagonalprism','front')",
    "pick('purple triangularprism')", "place('blue hexagonalprism','left')",
    "pick('red cylinder')", "place('blue hexagonalprism','top')",
]  # fmt: skip


class SeeDoResponder:
    """Answers SeeDo's chain: ``drops`` in order; relevance answers from ``relevant`` (in order,
    default yes)."""

    def __init__(
        self, drops: list[tuple[str, str, str]] | None = None, relevant: list[bool] | None = None
    ) -> None:
        self.drops = list(drops if drops is not None else SEEDO_DROPS)
        self.relevant = list(relevant or [])
        self.current: tuple[str, str, str] | None = None

    def __call__(self, req: RecordedRequest) -> str:
        role = req.role
        if role == "seedo.objects":
            return (
                "Number: 4\nObjects: blue hexagonal prism, green block, purple prism, red cylinder"
            )
        if role == "seedo.relevance":
            yes = self.relevant.pop(0) if self.relevant else True
            return "Hand is manipulating an object" if yes else "Hand is not manipulating an object"
        if role == "seedo.pick":
            self.current = (
                self.drops.pop(0) if self.drops else ("green cuboid", "on top of", "red cylinder")
            )
            return f"Object Picked: {self.current[0]}"
        assert self.current is not None
        if role == "seedo.reference":
            return f"Reference Object: {self.current[2]}"
        if role == "seedo.relation":
            obj, rel, ref = self.current
            return f"Drop {obj} {rel} the {ref}"
        raise AssertionError(f"unexpected role {role}")


INSTRUCTION = (
    "Put the green block in front of the blue prism, the purple prism to its left, "
    "and stack the red cylinder on the blue prism."
)
SCENE = """```python
{
    "objects": ["<green_cuboid>", "<blue_hexagonalprism>", "<purple_triangularprism>", "<red_cylinder>"],
    "object_properties": {"<green_cuboid>": ["GRABBABLE"], "<blue_hexagonalprism>": ["GRABBABLE"],
                          "<purple_triangularprism>": ["GRABBABLE"], "<red_cylinder>": ["GRABBABLE"]},
    "spatial_relations": {"<green_cuboid>": [], "<blue_hexagonalprism>": [],
                          "<purple_triangularprism>": [], "<red_cylinder>": []},
    "your_explanation": "All four blocks are handled."
}
```"""
TASK_SEQUENCE = [
    'MoveHand("near the green_cuboid")', "Grab(<green_cuboid>)", "PickUp(<green_cuboid>)",
    'MoveHand("in front of the blue_hexagonalprism")', "Put(<green_cuboid>, <blue_hexagonalprism>)",
    "Release(<green_cuboid>)",
    'MoveHand("near the purple_triangularprism")', "Grab(<purple_triangularprism>)",
    "PickUp(<purple_triangularprism>)", 'MoveHand("left of the blue_hexagonalprism")',
    "Release(<purple_triangularprism>)",
    "Grab(<red_cylinder>)", "PickUp(<red_cylinder>)", 'MoveHand("above the blue_hexagonalprism")',
    "Put(<red_cylinder>, <blue_hexagonalprism>)", "Release(<red_cylinder>)",
]  # fmt: skip
#: What the mapping makes of TASK_SEQUENCE: left/front cannot be expressed, so they are "top".
GPT4V_ACTIONS = [
    "pick('green cuboid')", "place('blue hexagonalprism','top')",
    "pick('purple triangularprism')", "place('blue hexagonalprism','top')",
    "pick('red cylinder')", "place('blue hexagonalprism','top')",
]  # fmt: skip


def planner_reply(seq: list[str] | None = None) -> str:
    plan = {
        "task_cohesion": {
            "task_sequence": seq if seq is not None else TASK_SEQUENCE,
            "step_instructions": ["..."] * len(seq if seq is not None else TASK_SEQUENCE),
        },
        "environment_after": {},
        "instruction_summary": "arrange the blocks",
    }
    return "Here is the plan.\n```python\n" + json.dumps(plan, indent=2) + "\n```"


def gpt4v_responder(req: RecordedRequest) -> str:
    if req.role == "gpt4v.video":
        return INSTRUCTION
    if req.role == "gpt4v.scene":
        return SCENE
    if req.role == "gpt4v.planner":
        return planner_reply()
    raise AssertionError(f"unexpected role {req.role}")


def result_actions(out: Path) -> list[str]:
    from longvil.program.compile import actions_of_text
    from longvil.program.dsl import join_blocks

    located, error = actions_of_text(
        join_blocks(json.loads((out / "Result.json").read_text())["code"])
    )
    assert error is None
    return [str(la.action) for la in located]


def read_json(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))
