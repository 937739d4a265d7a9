"""The seven tool roles: their typed inputs and outputs, and one :class:`typing.Protocol` each.

Every method takes the :class:`Scene` — the video's frames and the object list, nothing else
about the task — and typed items, and returns a typed result whose :class:`Evidence` lands in
``trace.json``.  See :mod:`longvil.agent.tools` for the table and docs/backends.md for a guide.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, Field

from longvil.agent.frames import Keyframes
from longvil.domain import Op, PlanStep, Relation
from longvil.harness.frames import FrameSource
from longvil.harness.records import CallRecord

# --------------------------------------------------------------------------------------------
# Shared inputs and outputs


@dataclass(frozen=True)
class Scene:
    """Everything a role may look at: the video's frames and the object list.  No ground truth
    (actions, positions, code) ever reaches a role — :class:`Scene` has no place for it."""

    frames: FrameSource
    objects: tuple[str, ...]
    video: str = ""


class Label(StrEnum):
    """A verification's answer."""

    YES = "yes"
    NO = "no"
    UNCLEAR = "unclear"


@dataclass(frozen=True)
class ParsedStep:
    """A step read from a reply: ``step`` is ``None`` when the reply's action was rejected."""

    source: str
    step: PlanStep | None
    problems: tuple[str, ...] = ()
    mentions: Mapping[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.step is not None


#: one model call a role made (the harness's one call record)
CallInfo = CallRecord


class Evidence(BaseModel):
    """Why a role answered as it did: a summary, structured data, and the model calls it made."""

    summary: str = ""
    data: dict[str, Any] = Field(default_factory=dict)
    calls: list[CallInfo] = Field(default_factory=list)


@dataclass(frozen=True)
class PlanProposal:
    """GetPlan's answer: the steps in order (rejected ones keep their problems)."""

    steps: list[ParsedStep]
    evidence: Evidence


@dataclass(frozen=True)
class TemporalItem:
    """Verify plan step ``number`` (1-based) on the frames of its span."""

    number: int
    step: PlanStep
    frames: list[int]


@dataclass(frozen=True)
class TemporalVerdict:
    number: int
    label: Label
    explanation: str
    relation: Relation | None = None
    observed: PlanStep | None = None
    problems: tuple[str, ...] = ()


@dataclass(frozen=True)
class TemporalResult:
    verdicts: dict[int, TemporalVerdict]
    evidence: Evidence


@dataclass(frozen=True)
class SpatialItem:
    """Observe, on ``frame`` (the last of the span), where the picked object is relative to the
    step's reference."""

    number: int
    step: PlanStep
    frame: int

    @property
    def obj(self) -> str:
        return str(self.step.atomic()[0].obj)

    @property
    def reference(self) -> str:
        return str(self.step.atomic()[-1].obj)

    @property
    def relation(self) -> Relation | None:
        return self.step.atomic()[-1].rel


@dataclass(frozen=True)
class SpatialVerdict:
    number: int
    relation: Relation | None
    subject: str | None
    reference: str | None
    explanation: str = ""
    problems: tuple[str, ...] = ()
    margin: float | None = None  # how clear the relation is (0-1), where the backend measures it


@dataclass(frozen=True)
class SpatialResult:
    verdicts: dict[int, SpatialVerdict]
    evidence: Evidence


@dataclass(frozen=True)
class PlanFlag:
    """A doubtful step for CorrectPlan: the step (``None`` when its proposal was rejected), what
    the verifiers said, and the problems found."""

    number: int
    step: PlanStep | None
    source: str
    frames: list[int]
    temporal: TemporalVerdict | None = None
    spatial: SpatialVerdict | None = None
    problems: tuple[str, ...] = ()

    def describe(self) -> str:
        parts = [f"Step {self.number}: {self.step.sentence() if self.step else self.source}"]
        for p in self.problems:
            parts.append(f"  - problem: {p}")
        if self.temporal is not None:
            t = self.temporal
            rel = f" (observed relation: {t.relation.prose})" if t.relation else ""
            parts.append(f"  - temporal check: {t.label.value}{rel}: {t.explanation[:400]}")
            if t.observed is not None:
                parts.append(f"  - the temporal check saw: {t.observed.description}")
        if self.spatial is not None:
            s = self.spatial
            if s.relation is not None:
                parts.append(
                    f"  - spatial check on the last frame: the {s.subject or '?'} is "
                    f"{s.relation.prose} the {s.reference or '?'}"
                )
            else:
                parts.append(f"  - spatial check: no relation ({'; '.join(s.problems)})")
        return "\n".join(parts)


@dataclass(frozen=True)
class PlanCorrection:
    """CorrectPlan's answer: a corrected step per flagged step number it answered for."""

    corrections: dict[int, ParsedStep]
    evidence: Evidence


@dataclass(frozen=True)
class CodeResult:
    """Code blocks by step number (1-based)."""

    blocks: dict[int, str]
    evidence: Evidence


@dataclass(frozen=True)
class CodeItem:
    number: int
    step: PlanStep
    block: str


@dataclass(frozen=True)
class CodeJudgement:
    number: int
    ok: bool | None
    reason: str


@dataclass(frozen=True)
class CodeVerifyResult:
    verdicts: dict[int, CodeJudgement]
    evidence: Evidence


@dataclass(frozen=True)
class CodeFix:
    """A block to correct, the step it must implement and the exact errors found."""

    number: int
    step: PlanStep
    block: str
    errors: tuple[str, ...]


@dataclass(frozen=True)
class KeyframeRequest:
    """What the pipeline asks of SelectKeyframes: completion on or off, the condition (it picks
    the default completion gap Δ) and Δ in frames where the user set it."""

    completion: bool = True
    condition: str = "clean"
    delta_frames: int | None = None


@dataclass(frozen=True)
class KeyframeSelection:
    """SelectKeyframes' answer: the keyframes (``source`` says whose), the evidence, small
    copies of frames the backend kept from its own pass over the video (by frame number, for
    the run's pictures without decoding the video again), and a writer of the keyframe files
    (``keyframes.json``, speed plot, contact sheet) into a folder."""

    keyframes: Keyframes
    evidence: Evidence
    images: Mapping[int, npt.NDArray[np.uint8]] = field(default_factory=dict)
    write_files: Callable[[Path], dict[str, Path]] | None = None


# --------------------------------------------------------------------------------------------
# The role protocols


@runtime_checkable
class GetPlan(Protocol):
    def get_plan(self, scene: Scene, keyframes: Sequence[int]) -> PlanProposal: ...


@runtime_checkable
class TemporalVerify(Protocol):
    def verify(self, scene: Scene, items: Sequence[TemporalItem]) -> TemporalResult: ...


@runtime_checkable
class SpatialVerify(Protocol):
    def verify(self, scene: Scene, items: Sequence[SpatialItem]) -> SpatialResult: ...


@runtime_checkable
class CorrectPlan(Protocol):
    def correct(
        self, scene: Scene, plan: Sequence[PlanStep | None], flags: Sequence[PlanFlag]
    ) -> PlanCorrection: ...


@runtime_checkable
class GenerateCode(Protocol):
    def generate(self, scene: Scene, steps: Sequence[PlanStep]) -> CodeResult: ...


@runtime_checkable
class CodeVerify(Protocol):
    def verify(self, scene: Scene, items: Sequence[CodeItem]) -> CodeVerifyResult: ...


@runtime_checkable
class CorrectCode(Protocol):
    def correct(self, scene: Scene, fixes: Sequence[CodeFix]) -> CodeResult: ...


@runtime_checkable
class SelectKeyframes(Protocol):
    """Optional: keyframes from the backend's own look at the video (the pipeline otherwise
    takes them from hand speed, :mod:`longvil.video.keyframes`)."""

    def select_keyframes(self, scene: Scene, request: KeyframeRequest) -> KeyframeSelection: ...


ROLE_PROTOCOLS: dict[str, type] = {
    "GetPlan": GetPlan,
    "TemporalVerify": TemporalVerify,
    "SpatialVerify": SpatialVerify,
    "CorrectPlan": CorrectPlan,
    "GenerateCode": GenerateCode,
    "CodeVerify": CodeVerify,
    "CorrectCode": CorrectCode,
    "SelectKeyframes": SelectKeyframes,
}


def is_pick_place(step: PlanStep) -> bool:
    acts = step.atomic()
    return len(acts) == 2 and acts[0].op is Op.PICK and acts[1].op is Op.PLACE
