"""Writing synthetic tasks in the published LongVILBench format.

``ROOT/level{L}/<id>/<id>.json`` with exactly the published fields, in the published order:
``id, object_list, level`` (a string), ``action_sequences, class, positions`` ({x, y, z}),
``pre_action_sequences`` (``null``, or ``["open()"]`` when the drawer starts open), ``code`` (the
published variable naming), ``task_horizon`` (the number of atomic actions), ``clean, complex``
(``./<id>_<condition>.mp4``, or ``null`` for a condition that was not rendered).  Indented by four
spaces like the published files; the same task always gives the same bytes.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from longvil.bench.synth.sampler import SynthTask
from longvil.io_utils import atomic_write_text
from longvil.program.compile import compile_actions
from longvil.program.dsl import render_lines

#: What ``pre_action_sequences`` holds when the drawer starts open.
DRAWER_OPEN_PRE_ACTIONS = ["open()"]


def task_dir(root: str | Path, task: SynthTask) -> Path:
    return Path(root) / f"level{task.level}" / task.id


def video_name(task: SynthTask, condition: str) -> str:
    return f"{task.id}_{condition}.mp4"


def dwell_name(task: SynthTask, condition: str) -> str:
    """The side file with the rendered plan's dwell frames (kept out of the sample JSON)."""
    return f"{task.id}_{condition}.dwells.json"


def task_json(task: SynthTask, conditions: Iterable[str] = ()) -> dict[str, Any]:
    """The published JSON object of a task; ``conditions`` name the videos that exist."""
    rendered = set(conditions)
    return {
        "id": task.id,
        "object_list": list(task.object_list),
        "level": str(task.level),
        "action_sequences": [str(a) for a in task.actions],
        "class": task.task_class,
        "positions": {
            name: {"x": p[0], "y": p[1], "z": p[2]} for name, p in task.positions.items()
        },
        "pre_action_sequences": list(DRAWER_OPEN_PRE_ACTIONS) if task.drawer_open else None,
        "code": render_lines(compile_actions(task.actions)),
        "task_horizon": task.horizon,
        "clean": f"./{video_name(task, 'clean')}" if "clean" in rendered else None,
        "complex": f"./{video_name(task, 'complex')}" if "complex" in rendered else None,
    }


def dumps(obj: Any) -> str:
    return json.dumps(obj, indent=4, ensure_ascii=False) + "\n"


def write_task(root: str | Path, task: SynthTask, conditions: Iterable[str] = ()) -> Path:
    """Write ``ROOT/level{L}/<id>/<id>.json``; returns its path."""
    path = task_dir(root, task) / f"{task.id}.json"
    atomic_write_text(path, dumps(task_json(task, conditions)))
    return path
