"""Keeping secrets out of everything longvil records: one module every writer goes through.

What counts as a secret:

* the **user info** of a URL (``http://user:pass@host/v1``) and the **value of a secret-looking
  query parameter** (``?api-key=…``, ``token``, ``secret``, ``password``, ``sig``, ``auth`` …);
* every **value registered** with :func:`register_secret` — the API key an
  :class:`~longvil.vlm.openai_compat.OpenAICompatVLM` reads from its environment variable, the
  password and secret query values of its base URL — and the values of the well-known key
  variables (``OPENAI_API_KEY``, ``HF_TOKEN`` …) of this process's environment;
* anything shaped like a provider key (``sk-…``, ``AIza…``).

:func:`redact_text` scrubs a string, :func:`redact_url` a URL, :func:`redact_argv` a command
line and :func:`redact_json` any JSON-able value (keys and strings, recursively).
:class:`RedactingFilter` does the same for log records, and a :class:`RedactedModel` (what
``trace.json`` and ``plan.json`` are) is scrubbed whenever it is dumped.  A redacted value
reads ``***``.
"""

from __future__ import annotations

import logging
import os
import re
import threading
from collections.abc import Iterable, Mapping, Sequence
from typing import Any
from urllib.parse import parse_qsl, quote, urlsplit, urlunsplit

from pydantic import BaseModel, SerializerFunctionWrapHandler, model_serializer

MASK = "***"

#: Environment variables that hold keys in every process (their values are always scrubbed).
KEY_VARIABLES: tuple[str, ...] = (
    "OPENAI_API_KEY",
    "DASHSCOPE_API_KEY",
    "GEMINI_API_KEY",
    "VLLM_API_KEY",
    "OLLAMA_API_KEY",
    "LMSTUDIO_API_KEY",
    "HF_TOKEN",
    "HUGGING_FACE_HUB_TOKEN",
)

#: The shortest value treated as a secret: shorter ones (``""``, ``"x"``) would mangle every text.
MIN_SECRET_LEN = 6
#: Placeholder keys local servers are given (``OPENAI_API_KEY=EMPTY`` for vLLM): not secrets, and
#: masking them would mangle every text that says "none" or "empty".
PLACEHOLDERS = frozenset(
    {"empty", "none", "null", "dummy", "not-needed", "no-key", "nokey", "ollama", "lm-studio",
     "lmstudio", "changeme", "placeholder", "api-key", "apikey", "secret", "password", "token"}
)  # fmt: skip


def _is_secret_value(value: str) -> bool:
    return len(value) >= MIN_SECRET_LEN and value.strip().lower() not in PLACEHOLDERS


_SECRET_PARAM_RE = re.compile(
    r"key|token|secret|passw|pwd|sig|auth|credential|session|bearer", re.IGNORECASE
)
_KEYLIKE_RE = re.compile(r"\b(sk-[A-Za-z0-9_\-*.]{6,}|AIza[0-9A-Za-z_\-]{10,})")
# a URL's user info, wherever a URL sits in a text: scheme://USERINFO@
_USERINFO_RE = re.compile(r"(?P<scheme>\b[A-Za-z][A-Za-z0-9+.\-]*://)(?P<info>[^\s/?#@]+)@")
# a secret-looking query parameter inside a text: ?api-key=VALUE or &token=VALUE
_QUERY_RE = re.compile(r"(?P<sep>[?&])(?P<name>[^=&\s#?]+)=(?P<value>[^&\s#\"'<>]*)")

_lock = threading.Lock()
_registered: set[str] = set()


def register_secret(value: str | None) -> None:
    """Scrub ``value`` from everything recorded by this process from now on."""
    if value and _is_secret_value(value):
        with _lock:
            _registered.add(value)


def registered_secrets() -> tuple[str, ...]:
    """The registered values and those of :data:`KEY_VARIABLES`, longest first."""
    with _lock:
        values = set(_registered)
    for var in KEY_VARIABLES:
        v = os.environ.get(var, "")
        if _is_secret_value(v):
            values.add(v)
    return tuple(sorted(values, key=len, reverse=True))


def is_secret_param(name: str) -> bool:
    """Whether a query parameter's name looks like it carries a credential."""
    return bool(_SECRET_PARAM_RE.search(name))


def url_secrets(url: str) -> list[str]:
    """The credential values a URL carries: its password and its secret query values."""
    try:
        parts = urlsplit(url)
        pairs = parse_qsl(parts.query, keep_blank_values=True)
    except ValueError:
        return []
    out = [parts.password] if parts.password else []
    out += [v for k, v in pairs if v and is_secret_param(k)]
    return out


def public_endpoint(url: str) -> str:
    """A URL without user info, query or fragment (``scripted`` and file names pass unchanged):
    the endpoint as the trace and the cache key name it."""
    if "://" not in url:
        return url
    try:
        parts = urlsplit(url)
        host = parts.hostname or ""
        port = parts.port
    except ValueError:
        return redact_text(url)
    if ":" in host:
        host = f"[{host}]"
    netloc = f"{host}:{port}" if port is not None else host
    return urlunsplit((parts.scheme, netloc, parts.path.rstrip("/"), "", ""))


def redact_url(url: str) -> str:
    """``url`` with its user info dropped and secret query values masked (the rest kept)."""
    try:
        parts = urlsplit(url)
        pairs = parse_qsl(parts.query, keep_blank_values=True)
        host = parts.hostname or ""
        port = parts.port
    except ValueError:
        return redact_text(url)
    if ":" in host:
        host = f"[{host}]"
    netloc = f"{host}:{port}" if port is not None else host
    if parts.username or parts.password:
        netloc = f"{MASK}@{netloc}"
    query = "&".join(
        f"{quote(k, safe='-_.~')}={MASK if is_secret_param(k) and v else quote(v, safe='-_.~')}"
        for k, v in pairs
    )
    out = urlunsplit((parts.scheme, netloc, parts.path, query, parts.fragment))
    return redact_text(out)


def redact_text(text: str, extra: Iterable[str] = ()) -> str:
    """``text`` with every secret (registered, ``extra``, URL credentials, key-shaped) masked."""
    return _scrub(text, _secrets(extra))


def _secrets(extra: Iterable[str]) -> tuple[str, ...]:
    values = {s for s in extra if s and _is_secret_value(s)} | set(registered_secrets())
    return tuple(sorted(values, key=len, reverse=True))


def _scrub(text: str, secrets: tuple[str, ...]) -> str:
    if not text:
        return text
    for secret in secrets:
        if secret in text:
            text = text.replace(secret, MASK)
    if "://" in text:
        text = _USERINFO_RE.sub(lambda m: f"{m.group('scheme')}{MASK}@", text)
    if "=" in text and ("?" in text or "&" in text):
        text = _QUERY_RE.sub(_mask_query, text)
    if "sk-" in text or "AIza" in text:
        text = _KEYLIKE_RE.sub(MASK, text)
    return text


def _mask_query(m: re.Match[str]) -> str:
    if m.group("value") and is_secret_param(m.group("name")):
        return f"{m.group('sep')}{m.group('name')}={MASK}"
    return m.group(0)


def redact_argv(argv: Sequence[str]) -> list[str]:
    """A command line fit for a record: every URL and every secret in it masked."""
    return [redact_url(a) if "://" in a and " " not in a else redact_text(a) for a in argv]


def redact_json(value: Any, extra: Iterable[str] = ()) -> Any:
    """A copy of a JSON-able value with every string (and key) passed through :func:`redact_text`."""
    return _scrub_json(value, _secrets(extra))


def _scrub_json(value: Any, secrets: tuple[str, ...]) -> Any:
    if isinstance(value, str):
        return _scrub(value, secrets)
    if isinstance(value, Mapping):
        return {
            (_scrub(k, secrets) if isinstance(k, str) else k): _scrub_json(v, secrets)
            for k, v in value.items()
        }
    if isinstance(value, (list, tuple)):
        return [_scrub_json(v, secrets) for v in value]
    return value


class RedactedModel(BaseModel):
    """A pydantic model whose every dump (``model_dump``, ``model_dump_json``) is scrubbed."""

    @model_serializer(mode="wrap")
    def _redacted(self, handler: SerializerFunctionWrapHandler) -> Any:
        return redact_json(handler(self))


class RedactingFilter(logging.Filter):
    """Masks secrets in every log record a handler emits (message and arguments rendered)."""

    def filter(self, record: logging.LogRecord) -> bool:
        try:
            message = record.getMessage()
        except (TypeError, ValueError):
            return True
        clean = redact_text(message)
        if clean != message:
            record.msg, record.args = clean, None
        return True


def install_log_filter(handlers: Iterable[logging.Handler] | None = None) -> None:
    """Add a :class:`RedactingFilter` to ``handlers`` (default: the root logger's)."""
    for handler in logging.getLogger().handlers if handlers is None else handlers:
        if not any(isinstance(f, RedactingFilter) for f in handler.filters):
            handler.addFilter(RedactingFilter())
