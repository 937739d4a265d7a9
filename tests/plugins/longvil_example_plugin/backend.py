"""A role backend (``longvil.backends``): a role table ``{role: factory(BackendContext)}``, or
the older form, a hook called with the registry.  GetPlan here reads the keyframes' pixels."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from longvil.agent.parse import ParsedStep
from longvil.agent.registry import BackendContext, Registry
from longvil.agent.roles import (
    Evidence,
    PlanProposal,
    Scene,
    SpatialItem,
    SpatialResult,
)
from longvil.domain import PlanStep, Relation


class BrightestFramePlan:
    """One pick-and-place whose span is the brightest keyframe."""

    calls_model = False

    def __init__(self, backend: str) -> None:
        self.backend = backend

    def get_plan(self, scene: Scene, keyframes: Sequence[int]) -> PlanProposal:
        brightness = {k: float(scene.frames.read(k).mean()) for k in keyframes}
        best = max(brightness, key=lambda k: brightness[k])
        movable = [o for o in scene.objects if o != "drawer"]
        step = PlanStep.pick_place(
            movable[0], movable[1], Relation.LEFT, [best], f"brightest frame {best}"
        )
        return PlanProposal(
            [ParsedStep("pixels", step)],
            Evidence(
                summary=f"{self.backend}: brightest keyframe {best}",
                data={"brightness": brightness},
            ),
        )


class SpatialOnly:
    """A SpatialVerify: its ``verify`` takes spatial items, so it is no TemporalVerify."""

    def verify(self, scene: Scene, items: Sequence[SpatialItem]) -> SpatialResult:
        return SpatialResult({}, Evidence(summary="nothing observed"))


def _plan(ctx: BackendContext) -> Any:
    return BrightestFramePlan(ctx.backend)


#: the role table form: registered under the entry point's name
ROLES = {
    "GetPlan": _plan,
    "SpatialVerify": lambda ctx: SpatialOnly(),
    # registered for the wrong role on purpose: the registry checks signatures, not names
    "TemporalVerify": lambda ctx: SpatialOnly(),
}


def register(registry: Registry) -> None:
    """The hook form: the entry point is called with the registry and registers itself."""
    registry.register_backend("example-hook", {"GetPlan": _plan})
