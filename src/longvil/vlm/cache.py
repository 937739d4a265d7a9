"""A persistent request cache: sqlite under ``$LONGVIL_CACHE_DIR`` (default ``~/.cache/longvil``).

Entries are keyed by the endpoint (its URL without credentials or query,
:attr:`~longvil.vlm.base.VLM.endpoint`), the model name and the canonical request with every image
replaced by its SHA-256 (:meth:`~longvil.vlm.base.VLMRequest.hash`) — so two servers that serve
different weights under one model name never answer for each other (a local server that comes
back on another port is another endpoint).  A value is the reply text (scrubbed of every secret
by :mod:`longvil.redact`), the model that answered and its token usage — never the request,
never a key.
Calls with ``temperature > 0`` are not cached (each sample should be fresh) unless the request
sets ``force_cache``.

The same file holds other small JSON values under their own namespace (the pipeline keeps
keyframe selections there, keyed by the video's hash and the extraction parameters).  Several
processes may share one cache (``bench run --jobs N``): every access is one short transaction.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sqlite3
import threading
import time
from collections.abc import Iterator
from contextvars import ContextVar
from dataclasses import replace
from pathlib import Path
from typing import Any

from longvil.errors import ConfigError
from longvil.redact import public_endpoint, redact_json
from longvil.vlm.base import VLM, Usage, VLMReply, VLMRequest, extract_json

CACHE_FILE = "cache.sqlite"
_SCHEMA = """
CREATE TABLE IF NOT EXISTS entries (
    namespace TEXT NOT NULL,
    key TEXT NOT NULL,
    value TEXT NOT NULL,
    created REAL NOT NULL,
    PRIMARY KEY (namespace, key)
)
"""


#: ``(namespace, key, value)`` of one cache entry, as :func:`journal` records it.
CacheEntry = tuple[str, str, Any]

_journal: ContextVar[list[CacheEntry] | None] = ContextVar("longvil_cache_journal", default=None)


@contextlib.contextmanager
def journal() -> Iterator[list[CacheEntry]]:
    """Record every entry any :class:`Cache` serves (a hit) or stores inside the block: what a
    remote worker returns so that the driver's cache can be seeded with it."""
    entries: list[CacheEntry] = []
    token = _journal.set(entries)
    try:
        yield entries
    finally:
        _journal.reset(token)


def _note(namespace: str, key: str, value: Any) -> None:
    entries = _journal.get()
    if entries is not None:
        entries.append((namespace, key, value))


def default_cache_dir() -> Path:
    env = os.environ.get("LONGVIL_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    return Path("~/.cache/longvil").expanduser()


class Cache:
    """A namespaced JSON key-value store in one sqlite file."""

    def __init__(self, directory: str | Path | None = None) -> None:
        self.directory = (
            Path(directory).expanduser() if directory is not None else default_cache_dir()
        )
        self.path = self.directory / CACHE_FILE
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            with self._connect() as con:
                con.execute(_SCHEMA)
        except (OSError, sqlite3.Error) as exc:
            raise ConfigError(f"cannot use the cache at {self.path}: {exc}") from None
        self._lock = threading.Lock()

    def _connect(self) -> sqlite3.Connection:
        con = sqlite3.connect(self.path, timeout=30.0)
        con.execute("PRAGMA journal_mode=WAL")
        return con

    def get(self, namespace: str, key: str) -> Any:
        with self._lock, self._connect() as con:
            row = con.execute(
                "SELECT value FROM entries WHERE namespace=? AND key=?", (namespace, key)
            ).fetchone()
        if row is None:
            return None
        value = json.loads(row[0])
        _note(namespace, key, value)
        return value

    def put(self, namespace: str, key: str, value: Any) -> None:
        text = json.dumps(value, ensure_ascii=False, sort_keys=True)
        with self._lock, self._connect() as con:
            con.execute(
                "INSERT OR REPLACE INTO entries (namespace, key, value, created) VALUES (?,?,?,?)",
                (namespace, key, text, time.time()),
            )
        _note(namespace, key, value)

    def count(self, namespace: str | None = None) -> int:
        with self._lock, self._connect() as con:
            if namespace is None:
                row = con.execute("SELECT COUNT(*) FROM entries").fetchone()
            else:
                row = con.execute(
                    "SELECT COUNT(*) FROM entries WHERE namespace=?", (namespace,)
                ).fetchone()
        return int(row[0])


VLM_NAMESPACE = "vlm"


class CachedVLM:
    """Wraps a :class:`~longvil.vlm.base.VLM`; serves repeated deterministic requests from disk."""

    def __init__(self, inner: VLM, cache: Cache) -> None:
        self.inner = inner
        self.cache = cache
        self.hits = 0
        self.misses = 0

    @property
    def backend(self) -> str:
        return self.inner.backend

    @property
    def model(self) -> str:
        return self.inner.model

    @property
    def endpoint(self) -> str:
        return self.inner.endpoint

    @staticmethod
    def cacheable(request: VLMRequest) -> bool:
        return request.temperature <= 0 or request.force_cache

    def key(self, request: VLMRequest) -> str:
        """The cache key of ``request``: endpoint (no credentials), model and request."""
        return cache_key(self.inner.endpoint, request.hash(self.inner.model))

    def complete(self, request: VLMRequest) -> VLMReply:
        if not self.cacheable(request):
            return self.inner.complete(request)
        rhash = request.hash(self.inner.model)
        key = cache_key(self.inner.endpoint, rhash)
        hit = self.cache.get(VLM_NAMESPACE, key)
        if isinstance(hit, dict) and isinstance(hit.get("text"), str):
            self.hits += 1
            text = str(hit["text"])
            return VLMReply(
                text=text,
                model=str(hit.get("model") or self.inner.model),
                backend=self.inner.backend,
                request_hash=rhash,
                json=extract_json(text) if request.json_schema is not None else None,
                usage=Usage(int(hit.get("prompt_tokens", 0)), int(hit.get("completion_tokens", 0))),
                latency_s=0.0,
                cost_usd=0.0,
                cached=True,
                http_attempts=0,
            )
        self.misses += 1
        reply = self.inner.complete(request)
        if reply.request_hash != rhash:
            reply = replace(reply, request_hash=rhash)
        if reply.text.strip():  # an empty answer is a glitch worth asking again, not a reply
            self.cache.put(VLM_NAMESPACE, key, redact_json(reply.to_record()))
        return reply


def cache_key(endpoint: str, request_hash: str) -> str:
    """SHA-256 of the endpoint (credentials and query dropped, whatever it is given) and the
    request hash (which covers the model and the canonical request)."""
    text = f"{public_endpoint(endpoint)}\n{request_hash}"
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
