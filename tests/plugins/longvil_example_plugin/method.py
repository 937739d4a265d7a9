"""A method (``longvil.methods``): ``(PipelineConfig) -> Method``.  This one looks at the video's
first and last frames and moves the object list's first object next to the second, on the
side the picture got brighter on — a real, if crude, computation over the frames."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from longvil.agent.frames import open_frames
from longvil.config import PipelineConfig
from longvil.domain import Action, Relation
from longvil.io_utils import atomic_write_json
from longvil.methods import MethodRun
from longvil.program.compile import compile_steps


class ExampleMethod:
    name = "example-method"

    def __init__(self, config: PipelineConfig) -> None:
        self.config = config

    def describe(self) -> dict[str, object]:
        return {"variant": "first/last frame brightness"}

    def imitate(
        self, video: Path, objects: Sequence[str], out_dir: Path, progress: bool = False
    ) -> MethodRun:
        frames = open_frames(video)
        first, last = frames.read(0), frames.read(frames.frame_count - 1)
        half = first.shape[1] // 2
        gain_left = float(last[:, :half].mean()) - float(first[:, :half].mean())
        gain_right = float(last[:, half:].mean()) - float(first[:, half:].mean())
        rel = Relation.LEFT if gain_left >= gain_right else Relation.RIGHT
        movable = [o for o in objects if o != "drawer"]
        obj, ref = movable[0], movable[1]
        step = [Action.pick(obj), Action.place(ref, rel)]
        sentence = f"A hand moves the {obj} {rel.prose} the {ref}."
        out_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_json(
            out_dir / "Result.json",
            {"action_sequences": [sentence], "code": compile_steps([step])},
        )
        return MethodRun(action_sequences=[sentence], notes=[f"example-method: {rel.value}"])
