"""The one record of a model call, and the one summary of a run's usage.

A :class:`CallRecord` is what every method keeps of a call to its VLM: backend, model, endpoint
(a URL without credentials), request hash, the sampling parameters when the method records
them, latency, tokens, cost, whether the cache answered, the images sent and the reply.
LongVIL's ``trace.json`` entries (:class:`longvil.agent.records.TraceEntry`) carry one; a
baseline's entries (:class:`longvil.baselines.records.CallEntry`) are one, with the step it was
made for.  :func:`summarize_calls` is the ``usage`` block of either trace.

:func:`call_fields` lays a record out as the flat fields of a ``trace.json`` entry, so an entry
that holds a record is written exactly as the published trace format has it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from typing import Any, TypeVar

from pydantic import BaseModel, Field

from longvil.vlm.base import VLMReply, VLMRequest

#: the sampling parameters a record may carry (``None``: not recorded)
SAMPLING_FIELDS = ("temperature", "top_p", "max_tokens")

_Record = TypeVar("_Record", bound="CallRecord")


class CallRecord(BaseModel):
    """One model call."""

    backend: str
    model: str
    endpoint: str
    request_hash: str
    temperature: float | None = None
    top_p: float | None = None
    max_tokens: int | None = None
    latency_s: float = 0.0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    cost_usd: float = 0.0
    cached: bool = False
    http_attempts: int = 0
    images: list[str] = Field(default_factory=list)
    reply: str = ""

    @classmethod
    def of(
        cls: type[_Record],
        reply: VLMReply,
        request: VLMRequest,
        endpoint: str,
        *,
        images: Sequence[str] | None = None,
        sampling: bool = False,
        **extra: Any,
    ) -> _Record:
        """The record of ``reply`` to ``request``; ``images`` labels the images sent (default:
        each image's label, else its hash); ``sampling`` records the request's temperature,
        top-p and token limit; ``extra`` fills a subclass's own fields."""
        fields: dict[str, Any] = {}
        if sampling:
            fields = {
                "temperature": request.temperature,
                "top_p": request.top_p,
                "max_tokens": request.max_tokens,
            }
        return cls(
            **extra,
            backend=reply.backend,
            model=reply.model,
            endpoint=endpoint,
            request_hash=reply.request_hash,
            **fields,
            latency_s=round(reply.latency_s, 4),
            prompt_tokens=reply.usage.prompt_tokens,
            completion_tokens=reply.usage.completion_tokens,
            cost_usd=round(reply.cost_usd, 8),
            cached=reply.cached,
            http_attempts=reply.http_attempts,
            images=(
                list(images)
                if images is not None
                else [i.label or i.sha256[:12] for i in request.images]
            ),
            reply=reply.text,
        )


#: how a trace entry without a model call fills the call's fields
NO_CALL: dict[str, Any] = {
    "model": None,
    "endpoint": None,
    "request_hash": None,
    "latency_s": 0.0,
    "prompt_tokens": 0,
    "completion_tokens": 0,
    "cost_usd": 0.0,
    "cached": False,
    "http_attempts": 0,
    "images": [],
    "reply": None,
}


def call_fields(call: CallRecord | None, *, with_backend: bool = False) -> dict[str, Any]:
    """``call``'s fields as a trace entry lays them out (:data:`NO_CALL` for no call); the
    sampling parameters only where recorded, the backend only with ``with_backend``."""
    if call is None:
        return dict(NO_CALL)
    data = call.model_dump(mode="json")
    if not with_backend:
        del data["backend"]
    for name in SAMPLING_FIELDS:
        if data[name] is None:
            del data[name]
    return data


class UsageSummary(BaseModel):
    calls: int = 0
    cached_calls: int = 0
    http_attempts: int = 0
    prompt_tokens: int = 0
    completion_tokens: int = 0
    cost_usd: float = 0.0
    calls_by_role: dict[str, int] = Field(default_factory=dict)


def summarize_calls(calls: Iterable[tuple[str, CallRecord]]) -> UsageSummary:
    """The usage of a run's model calls, given as ``(role, record)`` pairs."""
    pairs = list(calls)
    records = [c for _, c in pairs]
    return UsageSummary(
        calls=len(records),
        cached_calls=sum(1 for c in records if c.cached),
        http_attempts=sum(c.http_attempts for c in records),
        prompt_tokens=sum(c.prompt_tokens for c in records),
        completion_tokens=sum(c.completion_tokens for c in records),
        cost_usd=round(sum(c.cost_usd for c in records), 6),
        calls_by_role=dict(Counter(role for role, _ in pairs)),
    )
