"""Replay recorded replies: keyed by role and request hash; a miss fails loudly, naming the role.

A transcript is either a ``trace.json`` written by ``longvil imitate`` (its entries carry role,
model, endpoint, request hash and reply) or a JSON list / JSON-lines file of
``{"role", "request_hash", "text", "model"?, "endpoint"?}``.  An entry whose ``request_hash`` is
``"*"`` answers any request of its role (consumed in order) — for hand-written scripts.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from longvil.errors import BackendError, ConfigError
from longvil.jsonio import JsonInputError, parse_json
from longvil.vlm.base import Usage, VLMReply, VLMRequest, extract_json


class ReplayEntry:
    __slots__ = (
        "completion_tokens",
        "endpoint",
        "model",
        "prompt_tokens",
        "request_hash",
        "role",
        "text",
    )

    def __init__(self, data: Mapping[str, Any]) -> None:
        self.role = str(data["role"])
        self.request_hash = str(data.get("request_hash") or "*")
        self.text = str(data["text"] if "text" in data else data["reply"])
        self.model = str(data.get("model") or "")
        self.endpoint = str(data.get("endpoint") or "")
        self.prompt_tokens = int(data.get("prompt_tokens") or 0)
        self.completion_tokens = int(data.get("completion_tokens") or 0)


def load_transcript(path: str | Path) -> list[ReplayEntry]:
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(
            f"{path}: cannot read the replay transcript ({exc.strerror or exc})"
        ) from None
    data: Any
    try:
        data = parse_json(raw)
    except JsonInputError as whole:
        lines = [ln for ln in raw.decode("utf-8", "replace").splitlines() if ln.strip()]
        if len(lines) < 2:
            raise ConfigError(f"{path}: not a usable replay transcript ({whole.reason})") from None
        try:
            data = [parse_json(line) for line in lines]
        except JsonInputError as exc:
            raise ConfigError(
                f"{path}: a replay transcript must be JSON or JSON lines ({exc.reason})"
            ) from None
    if isinstance(data, dict) and isinstance(data.get("entries"), list):
        data = data["entries"]
    if not isinstance(data, list):
        raise ConfigError(f"{path}: expected a list of recorded replies")
    entries: list[ReplayEntry] = []
    for i, item in enumerate(data):
        if not isinstance(item, dict):
            raise ConfigError(f"{path}: entry {i} is not an object")
        if "text" not in item and not isinstance(item.get("reply"), str):
            continue  # a trace entry of a non-model role (compiler, static checker)
        try:
            entries.append(ReplayEntry(item))
        except (KeyError, TypeError, ValueError):
            raise ConfigError(f"{path}: entry {i} needs 'role' and 'text'") from None
    return entries


class ReplayVLM:
    def __init__(
        self, source: str | Path | Iterable[ReplayEntry], model: str | None = None
    ) -> None:
        if isinstance(source, (str, Path)):
            self._where = str(source)
            entries = load_transcript(source)
        else:
            self._where = "<transcript>"
            entries = list(source)
        self._exact: dict[tuple[str, str], ReplayEntry] = {}
        self._any: dict[str, list[ReplayEntry]] = {}
        self._models: set[str] = set()
        for e in entries:
            if e.request_hash == "*":
                self._any.setdefault(e.role, []).append(e)
            else:
                self._exact[(e.role, e.request_hash)] = e
                self._models.add(e.model)
        first = next((e.model for e in entries if e.model), "")
        self._model = model or first or "replay"
        self._models.add(self._model)
        self._lock = threading.Lock()

    @property
    def backend(self) -> str:
        return "replay"

    @property
    def model(self) -> str:
        return self._model

    @property
    def endpoint(self) -> str:
        return "replay"

    def complete(self, request: VLMRequest) -> VLMReply:
        found: ReplayEntry | None = None
        for model in sorted(self._models):
            h = request.hash(model)
            if (request.role, h) in self._exact:
                found = self._exact[(request.role, h)]
                break
        if found is None:
            with self._lock:
                queue = self._any.get(request.role)
                if queue:
                    found = queue.pop(0)
        if found is None:
            raise BackendError(
                f"replay: no recorded reply for role {request.role} "
                f"(request {request.hash(self._model)[:12]}) in {self._where}"
            )
        return VLMReply(
            text=found.text,
            model=found.model or self._model,
            backend="replay",
            request_hash=request.hash(found.model or self._model),
            json=extract_json(found.text) if request.json_schema is not None else None,
            usage=Usage(found.prompt_tokens, found.completion_tokens),
        )
