"""A plug-in module as a third-party backend would write it: importing it registers roles."""

from __future__ import annotations

from collections.abc import Sequence

from longvil.agent.parse import ParsedStep
from longvil.agent.tools import REGISTRY, Evidence, PlanProposal, Scene
from longvil.domain import PlanStep, Relation


class BrightestFramePlan:
    """GetPlan from pixels: one step whose span is the brightest keyframe (a real, if silly,
    computation over the frames — enough to show that a backend gets the video)."""

    def get_plan(self, scene: Scene, keyframes: Sequence[int]) -> PlanProposal:
        brightness = {k: float(scene.frames.read(k).mean()) for k in keyframes}
        best = max(brightness, key=lambda k: brightness[k])
        a, b = scene.objects[0], scene.objects[1]
        step = PlanStep.pick_place(a, b, Relation.LEFT, [best], f"brightest frame {best}")
        return PlanProposal(
            [ParsedStep("pixels", step)],
            Evidence(summary=f"brightest keyframe {best}", data={"brightness": brightness}),
        )


REGISTRY.register_backend("example-plugin", {"GetPlan": lambda ctx: BrightestFramePlan()})
