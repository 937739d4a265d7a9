"""What a run writes: ``trace.json`` (every tool call) and ``plan.json`` (the plan's history).

Both are pydantic models.  A trace entry of a model call carries its role, backend, the call's
record (:class:`longvil.harness.records.CallRecord`: model, endpoint — a URL without
credentials —, request hash, latency, tokens, cost, whether the cache answered, the reply text),
the verdict and what changed — so a ``trace.json`` is also a replay
transcript (``--backend replay --replay trace.json``).  No credential is ever part of either:
both are :class:`~longvil.redact.RedactedModel` s, scrubbed of every registered secret (the API
key, the base URL's password), URL credentials and key-shaped strings whenever they are dumped.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field, SerializerFunctionWrapHandler, model_serializer

from longvil.agent.frames import KeyframeOrigin, Keyframes
from longvil.agent.roles import Evidence
from longvil.domain import PlanStep
from longvil.harness.records import CallRecord, UsageSummary, call_fields, summarize_calls
from longvil.redact import RedactedModel

TRACE_VERSION = 1

Stage = Literal["G_plan", "R_plan", "G_code", "R_code"]


class TraceEntry(BaseModel):
    """One step of a run: a role's answer, with the model call it made (``call``), if any.

    Written flat, as the published trace format has it: the call's fields (``model``,
    ``request_hash``, ``reply``, ...) sit in the entry itself, ``null``/zero without a call."""

    seq: int
    stage: Stage
    role: str
    backend: str
    steps: list[int] = Field(default_factory=list)
    verdict: str | None = None
    changed: list[str] = Field(default_factory=list)
    summary: str = ""
    evidence: dict[str, Any] = Field(default_factory=dict)
    call: CallRecord | None = None
    error: str | None = None

    @property
    def is_call(self) -> bool:
        return self.call is not None

    @property
    def request_hash(self) -> str | None:
        return self.call.request_hash if self.call is not None else None

    @model_serializer(mode="wrap")
    def _flat(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        data: dict[str, Any] = handler(self)
        del data["call"]
        error = data.pop("error")
        return {**data, **call_fields(self.call), "error": error}


class Budget(BaseModel):
    steps: int = 0
    max_calls: int = 0
    used: int = 0
    skipped: list[str] = Field(default_factory=list)


class Trace(RedactedModel):
    version: int = TRACE_VERSION
    status: Literal["ok", "failed"] = "ok"
    error: str | None = None
    video: str = ""
    video_sha256: str | None = None
    objects: list[str] = Field(default_factory=list)
    config: dict[str, Any] = Field(default_factory=dict)
    budget: Budget = Field(default_factory=Budget)
    usage: UsageSummary = Field(default_factory=UsageSummary)
    wall_s: float = 0.0
    keyframes: KeyframeOrigin | None = None  # where the keyframes came from
    entries: list[TraceEntry] = Field(default_factory=list)

    def add(
        self,
        stage: Stage,
        role: str,
        backend: str,
        evidence: Evidence | None = None,
        steps: list[int] | None = None,
        verdict: str | None = None,
        changed: list[str] | None = None,
        error: str | None = None,
    ) -> list[TraceEntry]:
        """Append one entry per model call of ``evidence`` (one entry if there was none)."""
        ev = evidence or Evidence()
        calls: list[CallRecord | None] = list(ev.calls) or [None]
        made = []
        for call in calls:
            entry = TraceEntry(
                seq=len(self.entries) + 1,
                stage=stage,
                role=role,
                backend=backend,
                steps=list(steps or []),
                verdict=verdict,
                changed=list(changed or []),
                summary=ev.summary,
                evidence=dict(ev.data),
                call=call,
                error=error,
            )
            self.entries.append(entry)
            made.append(entry)
        return made

    def summarize(self) -> UsageSummary:
        self.usage = summarize_calls((e.role, e.call) for e in self.entries if e.call is not None)
        return self.usage


class TemporalRecord(BaseModel):
    label: str
    explanation: str = ""
    relation: str | None = None
    observed: str | None = None
    problems: list[str] = Field(default_factory=list)


class SpatialRecord(BaseModel):
    frame: int | None = None
    relation: str | None = None
    subject: str | None = None
    reference: str | None = None
    consistent: bool | None = None
    sentence: str = ""
    problems: list[str] = Field(default_factory=list)


class CorrectionRecord(BaseModel):
    by: str
    changes: list[str] = Field(default_factory=list)
    note: str = ""


StepStatus = Literal["kept", "verified", "corrected", "rejected"]


class StepRecord(BaseModel):
    number: int
    source: str
    proposed: PlanStep | None = None
    problems: list[str] = Field(default_factory=list)
    segment: list[int] = Field(default_factory=list)
    temporal: TemporalRecord | None = None
    spatial: SpatialRecord | None = None
    flagged: list[str] = Field(default_factory=list)
    correction: CorrectionRecord | None = None
    final: PlanStep | None = None
    status: StepStatus = "kept"


class PlanDocument(RedactedModel):
    version: int = TRACE_VERSION
    video: str = ""
    objects: list[str] = Field(default_factory=list)
    ablation: str = "D"
    batched: bool = False
    keyframes: Keyframes | None = None
    keyframes_used: list[int] = Field(default_factory=list)
    steps: list[StepRecord] = Field(default_factory=list)
    final: list[PlanStep] = Field(default_factory=list)
    action_sequences: list[str] = Field(default_factory=list)
    code_issues: list[str] = Field(default_factory=list)
