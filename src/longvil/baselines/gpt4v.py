"""GPT-4V for Robotics (Wake et al. 2023, "GPT-4V(ision) for Robotics: Multimodal Task Planning
from Human Demonstration"), re-implemented under LongVIL's harness.

Exactly three model calls (more only when the planner's answer cannot be read):

1. **video analyzer** — five frames spaced evenly over the video, the first and the last
   included, each scaled so its short side is at most 768 (and its long side at most 2000)
   pixels → one instruction sentence;
2. **scene analyzer** — the first frame and that sentence → the environment as a dictionary
   (objects, properties, on()/inside() relations);
3. **task planner** — text only, few-shot → a JSON task sequence over Grab, MoveHand, Release,
   PickUp, Put, SlideOpen, RotateOpen; an unreadable answer is asked again, up to 10 times.

The task sequence is mapped onto the robot language by
:func:`longvil.baselines.gpt4v_plan.map_task_sequence` (Grab+PickUp → pick, MoveHand+Put+Release
→ place on top / into, SlideOpen → open; left/right/front/behind cannot be expressed).

Sampling as published: the analyzers leave the temperature at the API default (1.0) with 200
tokens; the planner uses temperature 2.0, top_p 0.5, 500 tokens.  All are options
(:class:`GPT4VOptions`) and are recorded per call in ``trace.json``.
"""

from __future__ import annotations

import json
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field

from longvil.baselines.gpt4v_plan import (
    ACTIONS,
    map_task_sequence,
    read_dict,
    scene_object_names,
    task_sequence,
)
from longvil.baselines.options import read_options
from longvil.baselines.pictures import tile_sheet
from longvil.baselines.prompting import render_turns
from longvil.baselines.records import StepOutcome
from longvil.baselines.session import Session, SessionMethod
from longvil.config import PipelineConfig
from longvil.domain import PlanStep, variable_stem
from longvil.errors import ModelReplyError
from longvil.vlm.base import VLM, ImagePart


class GPT4VOptions(BaseModel):
    """GPT-4V for Robotics' options; the defaults are the published ones."""

    model_config = ConfigDict(extra="forbid")

    frames: int = Field(5, ge=2, le=32)
    short_side: int = Field(768, ge=64, le=4096)
    long_side: int = Field(2000, ge=64, le=8192)
    analyzer_temperature: float = Field(1.0, ge=0, le=2)
    analyzer_max_tokens: int = Field(200, ge=16)
    planner_temperature: float = Field(2.0, ge=0, le=2)
    planner_top_p: float = Field(0.5, gt=0, le=1)
    planner_max_tokens: int = Field(500, ge=16)
    planner_retries: int = Field(10, ge=0, le=50)
    #: the scene analyzer is told the benchmark's object names (given) or not (detected)
    objects: Literal["given", "detected"] = "given"


def uniform_frames(frame_count: int, n: int) -> list[int]:
    """``n`` frame indices spaced evenly from the first to the last frame (fewer if the video is
    shorter than ``n`` frames)."""
    if frame_count <= 0:
        return []
    return sorted({round(k * (frame_count - 1) / max(n - 1, 1)) for k in range(n)})


def fit_short_side(
    rgb: npt.NDArray[np.uint8], short_side: int, long_side: int
) -> npt.NDArray[np.uint8]:
    """Downscale (never up) so the short side is at most ``short_side`` and the long side at
    most ``long_side``, keeping the aspect ratio."""
    import cv2

    h, w = rgb.shape[:2]
    scale = min(1.0, short_side / min(h, w), long_side / max(h, w))
    if scale >= 1.0:
        return rgb
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    return np.asarray(cv2.resize(rgb, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)


class GPT4VMethod(SessionMethod):
    name = "gpt4v"
    options: GPT4VOptions

    def __init__(self, config: PipelineConfig, *, vlm: VLM | None = None) -> None:
        self.config = config
        self.options = read_options(GPT4VOptions, self.name, config.method_options)
        self._vlm = vlm

    def describe(self) -> dict[str, Any]:
        o = self.options
        return {
            "summary": "GPT-4V for Robotics (Wake et al. 2023), re-implemented; three calls",
            "frames": (
                f"{o.frames} evenly spaced, first and last included; short side <= {o.short_side}"
            ),
            "object_names": o.objects,
            "relations": "Put -> top (into for a container); left/right/front/behind inexpressible",
            "sampling": {
                "video_analyzer": {
                    "temperature": o.analyzer_temperature,
                    "max_tokens": o.analyzer_max_tokens,
                },
                "scene_analyzer": {
                    "temperature": o.analyzer_temperature,
                    "max_tokens": o.analyzer_max_tokens,
                },
                "task_planner": {
                    "temperature": o.planner_temperature,
                    "top_p": o.planner_top_p,
                    "max_tokens": o.planner_max_tokens,
                    "retries": o.planner_retries,
                },
            },
            "options": o.model_dump(mode="json"),
        }

    def _run(self, s: Session) -> tuple[list[PlanStep], list[StepOutcome]]:
        o = self.options
        indices = uniform_frames(s.frames.frame_count, o.frames)
        s.trace.frames_sent = list(indices)
        s.frames.prefetch(indices)
        scaled = {i: fit_short_side(s.frames.read(i), o.short_side, o.long_side) for i in indices}
        s.pictures["frames.png"] = tile_sheet(
            [(f"Frame {i}", scaled[i]) for i in indices], columns=len(indices), thumb_width=300
        )

        def image(i: int) -> ImagePart:
            return s.image(scaled[i], 0)  # already scaled (0: no further downscaling)

        # 1. video analyzer: the frames -> one instruction sentence
        reply, entry = s.ask(
            "gpt4v.video",
            render_turns("gpt4v_video.md"),
            [image(i) for i in indices],
            temperature=o.analyzer_temperature,
            max_tokens=o.analyzer_max_tokens,
            frames=indices,
        )
        instruction = " ".join(reply.text.split())
        entry.parsed = {"instruction": instruction}
        if not instruction:
            raise ModelReplyError("gpt4v.video", "the video analyzer gave no instruction", "")

        # 2. scene analyzer: the first frame and the sentence -> the environment
        hint = ""
        if o.objects == "given":
            names = ", ".join(f"<{variable_stem(n)}>" for n in s.objects)
            hint = f"The objects on the table are: {names}. Use these names."
        reply, entry = s.ask(
            "gpt4v.scene",
            render_turns("gpt4v_scene.md", instruction=instruction, object_hint=hint),
            [image(indices[0])],
            temperature=o.analyzer_temperature,
            max_tokens=o.analyzer_max_tokens,
            frames=indices[:1],
        )
        scene = read_dict(reply.text)
        if scene is None or not scene_object_names(scene):
            if o.objects != "given":
                raise ModelReplyError(
                    "gpt4v.scene", "the scene analyzer's answer holds no object dictionary",
                    reply.text[:500],
                )  # fmt: skip
            s.trace.notes.append(
                "the scene analyzer's answer holds no object dictionary; "
                "the planner gets the object list instead"
            )
            scene = {
                "objects": [f"<{variable_stem(n)}>" for n in s.objects],
                "object_properties": {f"<{variable_stem(n)}>": ["GRABBABLE"] for n in s.objects},
            }
        entry.parsed = {"environment": scene}
        environment = {k: v for k, v in scene.items() if k != "your_explanation"}

        # 3. task planner: text only, few-shot; unreadable answers are asked again
        turns = render_turns(
            "gpt4v_planner.md", environment=json.dumps(environment), instruction=instruction
        )
        seq: list[str] | None = None
        plan: dict[str, Any] | None = None
        for attempt in range(o.planner_retries + 1):
            left = s.calls_left()
            if attempt and left is not None and left < 1:
                s.trace.notes.append("--max-calls reached while retrying the planner")
                break
            reply, entry = s.ask(
                "gpt4v.planner",
                turns,
                temperature=o.planner_temperature,
                top_p=o.planner_top_p,
                max_tokens=o.planner_max_tokens,
                step=attempt + 1,
                fresh=attempt > 0,  # a cached unreadable answer would only repeat itself
            )
            plan = read_dict(reply.text)
            seq = task_sequence(plan) if plan is not None else None
            entry.parsed = {"attempt": attempt + 1, "task_sequence": seq}
            if seq is not None:
                break
            entry.parsed["problem"] = "no readable task_cohesion.task_sequence"
        if seq is None:
            raise ModelReplyError(
                "gpt4v.planner",
                f"no readable task sequence after {len(s.trace.entries) - 2} answer(s)",
                reply.text[:500],
            )
        mapped = map_task_sequence(seq, s.objects)
        s.trace.notes.extend(mapped.notes)
        s.files["gpt4v_plan.json"] = {
            "instruction": instruction,
            "environment": scene,
            "task_plan": plan,
            "actions": list(ACTIONS),
            "mapping": mapped.log,
        }
        outcomes = [
            StepOutcome(number=n, sentence=st.sentence())
            for n, st in enumerate(mapped.steps, start=1)
        ]
        return mapped.steps, outcomes


__all__ = ["GPT4VMethod", "GPT4VOptions", "fit_short_side", "uniform_frames"]
