"""Small hand-made tasks (published sample layout, with positions) for the executor tests."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from longvil.bench.dataset import TaskSample, load_task

#: Three blocks in easy reach; the ground truth stacks one and puts one beside another.
BLOCKS: dict[str, Any] = {
    "id": "level1_2_blockmanipulation_test",
    "level": "1",
    "class": "blockmanipulation",
    "object_list": ["red cylinder", "orange cube", "green cuboid"],
    "positions": {
        "red cylinder": {"x": -0.12, "y": -0.48, "z": 0.03},
        "orange cube": {"x": 0.1, "y": -0.45, "z": 0.025},
        "green cuboid": {"x": 0.02, "y": -0.6, "z": 0.022},
    },
    "action_sequences": [
        "pick('orange cube')",
        "place('red cylinder','top')",
        "pick('green cuboid')",
        "place('red cylinder','right')",
    ],
    "code": [
        "orange_cube_pos=getpos('orange cube')\nmoveto(orange_cube_pos)\npick()",
        "red_cylinder_top=getpos('red cylinder','top')\nmoveto(red_cylinder_top)\nplace()",
        "green_cuboid_pos=getpos('green cuboid')\nmoveto(green_cuboid_pos)\npick()",
        "red_cylinder_right=getpos('red cylinder','right')\nmoveto(red_cylinder_right)\nplace()",
    ],
    "task_horizon": 2,
}


def write_task(tmp: Path, data: dict[str, Any] | None = None) -> Path:
    path = tmp / "task.json"
    path.write_text(json.dumps(data or BLOCKS), encoding="utf-8")
    return path


def blocks_task(tmp: Path) -> TaskSample:
    return load_task(write_task(tmp))


def blocks_and_box_task(tmp: Path) -> TaskSample:
    """The three blocks with the blue box standing at (0.25, -0.6)."""
    data = {
        **BLOCKS,
        "object_list": ["red cylinder", "orange cube", "green cuboid", "blue box"],
        "positions": {**BLOCKS["positions"], "blue box": {"x": 0.25, "y": -0.6, "z": 0.035}},
    }
    return load_task(write_task(tmp, data))
