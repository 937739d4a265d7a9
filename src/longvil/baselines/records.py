"""What a baseline run writes into ``trace.json``: every model call, the method's variant and
options, and what became of each step.

An entry carries role, backend, model, endpoint (a URL without credentials), request hash,
sampling parameters, latency, tokens, cost, whether the cache answered, the reply and what was
read from it — so a baseline's ``trace.json`` is also a replay transcript
(``--backend replay --replay trace.json``).  No credential is ever part of it.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field, SerializerFunctionWrapHandler, model_serializer

from longvil.harness.records import CallRecord, UsageSummary, summarize_calls
from longvil.redact import RedactedModel

BASELINE_TRACE_VERSION = 1


class CallEntry(CallRecord):
    """A model call of a baseline: the call's record (sampling parameters included), with the
    step it was made for and what the method read from the reply.  Written with ``seq``,
    ``role``, ``step`` and ``frames`` first, as the published trace format has it."""

    seq: int
    role: str
    step: int | None = None
    frames: list[int] = Field(default_factory=list)
    #: what the method read from the reply (an answer, an object name, a parse problem)
    parsed: dict[str, Any] = Field(default_factory=dict)

    @model_serializer(mode="wrap")
    def _layout(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        data: dict[str, Any] = handler(self)
        head = {k: data.pop(k) for k in ("seq", "role", "step", "frames")}
        return {**head, **data}


class StepOutcome(BaseModel):
    """One step the method proposed, and whether it reached the program."""

    number: int
    frames: list[int] = Field(default_factory=list)
    sentence: str = ""
    status: Literal["kept", "rejected", "skipped"] = "kept"
    problems: list[str] = Field(default_factory=list)


class BaselineTrace(RedactedModel):
    version: int = BASELINE_TRACE_VERSION
    method: str
    #: how this re-implementation differs from the original (visual prompt, frame selection ...)
    variant: dict[str, Any] = Field(default_factory=dict)
    status: Literal["ok", "failed"] = "ok"
    error: str | None = None
    video: str = ""
    video_sha256: str | None = None
    objects: list[str] = Field(default_factory=list)
    config: dict[str, Any] = Field(default_factory=dict)
    options: dict[str, Any] = Field(default_factory=dict)
    frames_sent: list[int] = Field(default_factory=list)
    usage: UsageSummary = Field(default_factory=UsageSummary)
    wall_s: float = 0.0
    entries: list[CallEntry] = Field(default_factory=list)
    steps: list[StepOutcome] = Field(default_factory=list)
    notes: list[str] = Field(default_factory=list)

    def summarize(self) -> UsageSummary:
        self.usage = summarize_calls((e.role, e) for e in self.entries)
        return self.usage
