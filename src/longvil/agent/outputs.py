"""A finished run and the files it writes."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from longvil.agent.records import PlanDocument, Trace
from longvil.harness.outputs import write_run_files
from longvil.program.dsl import comment, parse_prefix


@dataclass
class ImitationResult:
    """A finished run: ``result`` is ``Result.json``'s content."""

    result: dict[str, list[str]]
    plan: PlanDocument
    blocks: list[str]
    trace: Trace
    keyframe_outputs: dict[str, Path] = field(default_factory=dict)
    keyframes_png: Callable[[], bytes] | None = None  # rendered when the outputs are written

    def program_text(self) -> str:
        """``program.py``: the code blocks, each under a comment naming its step.  Everything a
        comment quotes (video path, object names, step descriptions) is escaped, and a block that
        is not a program of the robot language is written commented out, so the file holds no
        statement outside the language."""
        lines = [
            comment("longvil imitate — robot program (parsed, never executed, by longvil's tools)"),
            comment(f"video: {self.plan.video}"),
            comment(f"objects: {', '.join(self.plan.objects)}"),
        ]
        for i, (step, block) in enumerate(zip(self.plan.final, self.blocks, strict=False), start=1):
            lines.append(comment(f"step {i}: {step.description}"))
            if not block:
                lines.append(comment("(no code for this step)"))
            elif parse_prefix(block)[1] is not None:
                lines.append(comment("(not valid in the robot language, kept as a comment:)"))
                lines.extend(comment(line) for line in block.split("\n"))
            else:
                lines.extend(block.split("\n"))
        return "\n".join(lines) + "\n"


def write_outputs(res: ImitationResult, out_dir: Path) -> dict[str, Path]:
    """Write ``Result.json``, ``plan.json``, ``program.py``, ``trace.json`` and ``keyframes.png``
    (the frames the planner saw) into ``out_dir`` (:func:`longvil.harness.outputs.write_run_files`)."""
    pictures = {} if res.keyframes_png is None else {"keyframes.png": res.keyframes_png}
    paths = write_run_files(
        out_dir,
        result=res.result,
        plan=res.plan,
        program=res.program_text(),
        trace=res.trace,
        pictures=pictures,
    )
    if "keyframes.png" in paths:
        paths["keyframes_png"] = paths.pop("keyframes.png")
    return {**paths, **res.keyframe_outputs}
