"""What a baseline run writes into ``trace.json``: every model call, the method's variant and
options, and what became of each step.

An entry carries role, backend, model, endpoint (a URL without credentials), request hash,
sampling parameters, latency, tokens, cost, whether the cache answered, the reply and what was
read from it — so a baseline's ``trace.json`` is also a replay transcript
(``--backend replay --replay trace.json``).  No credential is ever part of it.
"""

from __future__ import annotations

from collections import Counter
from typing import Any, Literal

from pydantic import BaseModel, Field

from longvil.agent.records import UsageSummary
from longvil.redact import RedactedModel

BASELINE_TRACE_VERSION = 1


class CallEntry(BaseModel):
    seq: int
    role: str
    step: int | None = None
    frames: list[int] = Field(default_factory=list)
    backend: str
    model: str
    endpoint: str
    request_hash: str
    temperature: float
    top_p: float | None = None
    max_tokens: int
    latency_s: float = 0.0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    cost_usd: float = 0.0
    cached: bool = False
    http_attempts: int = 0
    images: list[str] = Field(default_factory=list)
    reply: str = ""
    #: what the method read from the reply (an answer, an object name, a parse problem)
    parsed: dict[str, Any] = Field(default_factory=dict)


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
        calls = self.entries
        self.usage = UsageSummary(
            calls=len(calls),
            cached_calls=sum(1 for e in calls if e.cached),
            http_attempts=sum(e.http_attempts for e in calls),
            prompt_tokens=sum(e.prompt_tokens for e in calls),
            completion_tokens=sum(e.completion_tokens for e in calls),
            cost_usd=round(sum(e.cost_usd for e in calls), 6),
            calls_by_role=dict(Counter(e.role for e in calls)),
        )
        return self.usage
