"""A scripted model for tests and demos: replies come from a callable, a list, or a list per role.

Every request is kept in :attr:`ScriptedVLM.requests`, so a test can look at what was asked
(the images included).  Running out of replies is a :class:`~longvil.errors.BackendError` naming
the role, never a silent default.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping, Sequence

from longvil.errors import BackendError
from longvil.vlm.base import Usage, VLMReply, VLMRequest, extract_json

ScriptItem = str | VLMReply | BaseException
Script = (
    Callable[[VLMRequest], ScriptItem] | Sequence[ScriptItem] | Mapping[str, Sequence[ScriptItem]]
)


class ScriptedVLM:
    def __init__(self, script: Script, model: str = "scripted", name: str = "scripted") -> None:
        self._model = model
        self._name = name
        self._lock = threading.Lock()
        self.requests: list[VLMRequest] = []
        self._fn: Callable[[VLMRequest], ScriptItem] | None = None
        self._queue: list[ScriptItem] = []
        self._by_role: dict[str, list[ScriptItem]] = {}
        if callable(script):
            self._fn = script
        elif isinstance(script, Mapping):
            self._by_role = {str(k): list(v) for k, v in script.items()}
        else:
            self._queue = list(script)

    @property
    def backend(self) -> str:
        return self._name

    @property
    def model(self) -> str:
        return self._model

    @property
    def endpoint(self) -> str:
        return "scripted"

    def _next(self, request: VLMRequest) -> ScriptItem:
        if self._fn is not None:
            return self._fn(request)
        if self._by_role:
            queue = self._by_role.get(request.role)
            if not queue:
                raise BackendError(f"scripted model: no reply left for role {request.role}")
            return queue.pop(0)
        if not self._queue:
            raise BackendError(f"scripted model: no reply left for role {request.role}")
        return self._queue.pop(0)

    def complete(self, request: VLMRequest) -> VLMReply:
        started = time.monotonic()
        with self._lock:
            self.requests.append(request)
            item = self._next(request)
        if isinstance(item, BaseException):
            raise item
        rhash = request.hash(self._model)
        if isinstance(item, VLMReply):
            return item
        text = str(item)
        return VLMReply(
            text=text,
            model=self._model,
            backend=self._name,
            request_hash=rhash,
            json=extract_json(text) if request.json_schema is not None else None,
            usage=Usage(sum(len(m.text()) for m in request.messages) // 4, len(text) // 4),
            latency_s=time.monotonic() - started,
            http_attempts=0,
        )
