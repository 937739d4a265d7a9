"""Any OpenAI-compatible chat-completions endpoint, through the official ``openai`` SDK.

Presets set the base URL, the default model, the environment variable that holds the key, how to
ask for JSON, and a price table (USD per million tokens, list prices at the time of writing;
override with ``price=`` / ``--price IN,OUT``):

=============  ====================================================  ==================  ===========
preset         base URL                                              key variable        model
=============  ====================================================  ==================  ===========
gpt-4o         https://api.openai.com/v1                             OPENAI_API_KEY      gpt-4o
qwen-vl-max    https://dashscope-intl.aliyuncs.com/compatible-mode/v1 DASHSCOPE_API_KEY  qwen-vl-max
gemini         https://generativelanguage.googleapis.com/v1beta/openai/ GEMINI_API_KEY   gemini-2.5-flash
vllm           http://localhost:8000/v1                              VLLM_API_KEY        (``--model``)
ollama         http://localhost:11434/v1                             OLLAMA_API_KEY      qwen2.5vl:7b
lmstudio       http://localhost:1234/v1                              LMSTUDIO_API_KEY    (``--model``)
=============  ====================================================  ==================  ===========

The key is read from the environment when the client is built and lives only inside the SDK
client: it is never part of a request hash, a cache entry, the trace or an error message.  It is
registered with :mod:`longvil.redact` (with the password and secret query values of the base
URL), and every reply text and server error is scrubbed of it before anything else sees it — a
server that echoes the key writes ``***`` into the trace and the cache.

Each attempt is bounded as a whole (:mod:`longvil.vlm.limits`): connect, send and the entire
reply within ``timeout_s``, the reply body within ``max_reply_bytes``.  Retries: 429, 5xx,
timeouts, connection errors, an HTTP 200 whose body is not JSON and one without ``choices`` are
retried with exponential backoff and full jitter, honouring ``Retry-After`` / ``retry-after-ms``
up to ``RetryPolicy.retry_after_cap_s`` (a longer wait is cut to the cap and said so on stderr);
other HTTP errors and an oversized reply fail at once.  After the last attempt a
:class:`~longvil.errors.BackendError` names the status and the attempts made.
"""

from __future__ import annotations

import email.utils
import logging
import os
import random
import re
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any, Literal
from urllib.parse import parse_qsl, urlsplit, urlunsplit

from longvil.errors import BackendError, ConfigError
from longvil.jsonio import JsonInputError, parse_json
from longvil.redact import public_endpoint, redact_text, register_secret, url_secrets
from longvil.vlm.base import ImagePart, TextPart, Usage, VLMReply, VLMRequest, extract_json

log = logging.getLogger(__name__)

JsonMode = Literal["schema", "object", "none"]


@dataclass(frozen=True)
class Price:
    """USD per million input / output tokens."""

    input_per_mtok: float = 0.0
    output_per_mtok: float = 0.0

    def cost(self, usage: Usage) -> float:
        return (
            usage.prompt_tokens * self.input_per_mtok
            + usage.completion_tokens * self.output_per_mtok
        ) / 1e6

    @staticmethod
    def parse(text: str) -> Price:
        """``"2.5,10"`` → Price(2.5, 10)."""
        try:
            a, b = (float(t) for t in text.split(","))
        except ValueError:
            raise ConfigError(
                f"price must look like IN,OUT (USD per million tokens), not {text!r}"
            ) from None
        if a < 0 or b < 0:
            raise ConfigError(f"price must not be negative: {text!r}")
        return Price(a, b)


@dataclass(frozen=True)
class Preset:
    name: str
    base_url: str
    model: str | None
    api_key_env: str
    key_required: bool
    json_mode: JsonMode
    price: Price
    note: str = ""


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset("gpt-4o", "https://api.openai.com/v1", "gpt-4o", "OPENAI_API_KEY", True, "schema",
               Price(2.50, 10.00), "OpenAI"),
        Preset("qwen-vl-max", "https://dashscope-intl.aliyuncs.com/compatible-mode/v1",
               "qwen-vl-max", "DASHSCOPE_API_KEY", True, "object", Price(0.80, 3.20),
               "Alibaba DashScope, OpenAI-compatible mode (mainland: dashscope.aliyuncs.com)"),
        Preset("gemini", "https://generativelanguage.googleapis.com/v1beta/openai/",
               "gemini-2.5-flash", "GEMINI_API_KEY", True, "schema", Price(0.30, 2.50),
               "Google Gemini, OpenAI-compatible endpoint"),
        Preset("vllm", "http://localhost:8000/v1", None, "VLLM_API_KEY", False, "schema",
               Price(0.0, 0.0), "a local vLLM server (vllm serve MODEL)"),
        Preset("ollama", "http://localhost:11434/v1", "qwen2.5vl:7b", "OLLAMA_API_KEY", False,
               "schema", Price(0.0, 0.0), "a local Ollama server"),
        Preset("lmstudio", "http://localhost:1234/v1", None, "LMSTUDIO_API_KEY", False, "schema",
               Price(0.0, 0.0), "a local LM Studio server"),
    )
}  # fmt: skip

#: What ``--base-url`` without ``--preset`` means: any server, key from ``$OPENAI_API_KEY``.
CUSTOM = Preset(
    "custom", "", "gpt-4o", "OPENAI_API_KEY", True, "schema", Price(0.0, 0.0), "any server"
)


def get_preset(name: str | None) -> Preset:
    if name is None:
        return PRESETS["gpt-4o"]
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r} (valid: {', '.join(PRESETS)})")
    return PRESETS[name]


def public_url(url: str) -> str:
    """A URL without user info, query or fragment (what may be written to a trace)."""
    return public_endpoint(url)


def is_local_url(url: str) -> bool:
    host = (urlsplit(url).hostname or "").lower()
    return host in ("localhost", "::1") or host.startswith("127.") or host.endswith(".localhost")


def redact(text: str, secrets: tuple[str, ...] = ()) -> str:
    """Remove secrets (and anything that looks like an API key) from a message."""
    return redact_text(text, secrets)


#: The largest reply body accepted (a chat completion of a few thousand tokens is ~20 kB).
DEFAULT_MAX_REPLY_BYTES = 2_000_000


@dataclass(frozen=True)
class RetryPolicy:
    """``attempts`` in all (first try included); delays base·2ⁿ with full jitter, capped;
    a server's ``Retry-After`` is honoured up to ``retry_after_cap_s``."""

    attempts: int = 5
    base_s: float = 0.5
    cap_s: float = 30.0
    retry_after_cap_s: float = 60.0

    def delay(self, attempt: int, retry_after: float | None, rng: random.Random) -> float:
        """Seconds to wait before try ``attempt + 1`` (``attempt`` is 1-based)."""
        if retry_after is not None:
            return max(0.0, min(retry_after, self.retry_after_cap_s))
        ceiling = min(self.cap_s, self.base_s * (2 ** (attempt - 1)))
        return rng.uniform(0.5 * ceiling, ceiling)


def retry_after_seconds(headers: Mapping[str, str] | None) -> float | None:
    """``retry-after-ms`` or ``Retry-After`` (seconds or an HTTP date), else ``None``."""
    if not headers:
        return None
    low = {k.lower(): v for k, v in headers.items()}
    ms = low.get("retry-after-ms")
    if ms is not None:
        try:
            return float(ms) / 1000.0
        except ValueError:
            pass
    ra = low.get("retry-after")
    if ra is None:
        return None
    try:
        return float(ra)
    except ValueError:
        pass
    try:
        when = email.utils.parsedate_to_datetime(ra)
    except (TypeError, ValueError):
        return None
    return max(0.0, when.timestamp() - time.time())


class OpenAICompatVLM:
    """A :class:`~longvil.vlm.base.VLM` over the ``openai`` SDK (``max_retries=0``: we retry)."""

    def __init__(
        self,
        *,
        preset: str | None = None,
        model: str | None = None,
        base_url: str | None = None,
        api_key_env: str | None = None,
        timeout_s: float = 120.0,
        retry: RetryPolicy | None = None,
        price: Price | None = None,
        json_mode: JsonMode | None = None,
        environ: Mapping[str, str] | None = None,
        sleep: Callable[[float], None] = time.sleep,
        seed: int | None = None,
        max_reply_bytes: int = DEFAULT_MAX_REPLY_BYTES,
    ) -> None:
        try:
            import httpx2
            import openai

            from longvil.vlm import limits
        except ImportError:  # pragma: no cover - part of the [vlm] extra
            raise ConfigError(
                "the openai backend needs the SDK: pip install 'longvil[vlm]'"
            ) from None
        base = get_preset(preset) if (preset is not None or base_url is None) else CUSTOM
        if base_url is not None:
            base = replace(base, base_url=base_url)
        model = model or base.model
        if not model:
            raise ConfigError(f"preset {base.name!r} needs a model name (--model)")
        if not timeout_s > 0:
            raise ConfigError(f"timeout must be positive, not {timeout_s}")
        if max_reply_bytes < 1024:
            raise ConfigError(f"the reply size cap must be at least 1 kB, not {max_reply_bytes}")
        env = os.environ if environ is None else environ
        key_var = api_key_env or base.api_key_env
        key = env.get(key_var, "")
        if not key:
            if base.key_required and not is_local_url(base.base_url):
                raise ConfigError(
                    f"no API key: set the environment variable {key_var} "
                    f"(or name another with --api-key-env) for {public_url(base.base_url)}"
                )
            key = "not-needed"
        self._secrets: tuple[str, ...] = tuple(
            s for s in ((key,) if key != "not-needed" else ()) + tuple(url_secrets(base.base_url))
        )
        for secret in self._secrets:
            register_secret(secret)
        self._preset = base
        self._model = model
        self._url = public_url(base.base_url)
        self._price = price if price is not None else base.price
        self._json_mode: JsonMode = json_mode or base.json_mode
        self._timeout = float(timeout_s)
        self._retry = retry or RetryPolicy()
        self._sleep = sleep
        self._rng = random.Random(seed)
        self._lock = threading.Lock()
        self._openai = openai
        self._transport_error: type[Exception] = httpx2.TransportError
        self._timeout_error: type[Exception] = httpx2.TimeoutException
        self._limits = limits
        self._max_bytes = int(max_reply_bytes)
        http_client = openai.DefaultHttpxClient(timeout=self._timeout)
        limits.install(http_client)
        address, query = _split_query(base.base_url)
        self._client = openai.OpenAI(
            api_key=key,
            base_url=address,
            default_query=query or None,
            max_retries=0,
            timeout=self._timeout,
            http_client=http_client,
        )
        self.http_attempts = 0

    # -- VLM protocol ------------------------------------------------------------------------

    #: replies are worth caching (paid, remote); replay and scripted models are not cached
    remote = True

    @property
    def backend(self) -> str:
        return "openai"

    @property
    def model(self) -> str:
        return self._model

    @property
    def endpoint(self) -> str:
        return self._url

    @property
    def price(self) -> Price:
        return self._price

    @property
    def preset(self) -> str:
        return self._preset.name

    def complete(self, request: VLMRequest) -> VLMReply:
        rhash = request.hash(self._model)
        kwargs = self._payload(request)
        started = time.monotonic()
        attempts = 0
        last: str = ""
        while True:
            attempts += 1
            with self._lock:
                self.http_attempts += 1
            wait: float | None = None
            try:
                text, usage = self._attempt(kwargs)
                break
            except _AttemptFailed as exc:
                last, retryable = exc.message, exc.retryable
            except self._openai.APIStatusError as exc:
                status = int(exc.status_code)
                message = redact(_error_text(exc), self._secrets)
                last = f"HTTP {status}: {message}"
                if status == 400 and "response_format" in kwargs and _mentions_format(message):
                    log.warning("%s rejected response_format; asking without it", self._url)
                    kwargs.pop("response_format")
                    self._json_mode = "none"
                    attempts -= 1
                    continue
                retryable = status == 429 or status == 408 or status >= 500
                wait = retry_after_seconds(dict(exc.response.headers)) if retryable else None
            if wait is not None and wait > self._retry.retry_after_cap_s:
                cap = self._retry.retry_after_cap_s
                last += f" (Retry-After {wait:g} s, cut to the {cap:g} s cap)"
                if attempts < self._retry.attempts:
                    log.warning(
                        "%s: %s asked to wait %g s before retrying; waiting %g s (the cap)",
                        request.role,
                        self._url,
                        wait,
                        cap,
                    )
            if not retryable or attempts >= self._retry.attempts:
                raise BackendError(
                    f"{request.role}: {self._model} at {self._url} failed after {attempts} "
                    f"attempt{'s' if attempts != 1 else ''}: {last}"
                )
            delay = self._retry.delay(attempts, wait, self._rng)
            log.info("%s: %s; retrying in %.2f s", request.role, last, delay)
            self._sleep(delay)
        latency = time.monotonic() - started
        return VLMReply(
            text=text,
            model=self._model,
            backend=self.backend,
            request_hash=rhash,
            json=extract_json(text) if request.json_schema is not None else None,
            usage=usage,
            latency_s=latency,
            cost_usd=self._price.cost(usage),
            cached=False,
            http_attempts=attempts,
        )

    def _attempt(self, kwargs: dict[str, Any]) -> tuple[str, Usage]:
        """One HTTP call within the time and size limits: the reply's text (scrubbed of every
        secret) and usage; :class:`_AttemptFailed` for what is not a chat completion."""
        too_big = f"the reply is larger than the {self._max_bytes / 1e6:g} MB cap"
        too_slow = (
            f"no complete reply within the {self._timeout:g} s timeout "
            "(connect, send and the whole reply)"
        )
        with self._limits.call_limits(self._timeout, self._max_bytes + 65536) as bound:
            try:
                with self._client.chat.completions.with_streaming_response.create(**kwargs) as resp:
                    body = bytearray()
                    for chunk in resp.iter_bytes():
                        body += chunk
                        if len(body) > self._max_bytes:
                            raise _AttemptFailed(too_big, retryable=False)
                        if time.monotonic() > bound.deadline:
                            raise _AttemptFailed(too_slow, retryable=True)
                    content_type = str(resp.headers.get("content-type", ""))
            except self._openai.APITimeoutError:
                raise _AttemptFailed(too_slow, retryable=True) from None
            except (self._openai.APIConnectionError, self._transport_error) as exc:
                if bound.too_large:
                    raise _AttemptFailed(too_big, retryable=False) from None
                if bound.expired or isinstance(exc, self._timeout_error):
                    raise _AttemptFailed(too_slow, retryable=True) from None
                cause = exc.__cause__ or exc
                raise _AttemptFailed(
                    redact(f"connection failed: {cause}", self._secrets), retryable=True
                ) from None
        return self._completion(bytes(body), content_type)

    def _completion(self, body: bytes, content_type: str) -> tuple[str, Usage]:
        try:
            data = parse_json(body)
        except JsonInputError as exc:
            snippet = redact(body[:120].decode("utf-8", "replace"), self._secrets)
            raise _AttemptFailed(
                f"HTTP 200 with a body that is not JSON ({content_type or 'no content type'}, "
                f"{len(body)} bytes: {exc.reason}; begins {snippet!r})",
                retryable=True,
            ) from None
        choices = data.get("choices") if isinstance(data, dict) else None
        if not isinstance(choices, list) or not choices:
            raise _AttemptFailed("HTTP 200 with no choices in the reply", retryable=True)
        first = choices[0] if isinstance(choices[0], dict) else {}
        message = first.get("message")
        content = message.get("content") if isinstance(message, dict) else None
        if isinstance(content, list):  # some servers send content parts
            content = "".join(str(p.get("text", "")) for p in content if isinstance(p, dict))
        text = redact(content, self._secrets) if isinstance(content, str) else ""
        u = data.get("usage") if isinstance(data, dict) else None
        u = u if isinstance(u, dict) else {}
        return text, Usage(_count(u.get("prompt_tokens")), _count(u.get("completion_tokens")))

    # -- helpers -----------------------------------------------------------------------------

    def _payload(self, request: VLMRequest) -> dict[str, Any]:
        messages: list[dict[str, Any]] = []
        for m in request.messages:
            if m.role != "user" and not m.images:
                messages.append({"role": m.role, "content": m.text()})
                continue
            content: list[dict[str, Any]] = []
            for p in m.parts:
                if isinstance(p, TextPart):
                    content.append({"type": "text", "text": p.text})
                elif isinstance(p, ImagePart):
                    if p.label:
                        content.append({"type": "text", "text": f"{p.label}:"})
                    content.append({"type": "image_url", "image_url": {"url": p.data_url()}})
            messages.append({"role": m.role, "content": content})
        kwargs: dict[str, Any] = {
            "model": self._model,
            "messages": messages,
            "temperature": request.temperature,
            "max_tokens": request.max_tokens,
            "extra_headers": {f"X-Longvil-{k.title()}": v for k, v in request.tags.items()}
            | {"X-Longvil-Role": request.role},
        }
        if request.top_p is not None:
            kwargs["top_p"] = request.top_p
        if request.json_schema is not None and self._json_mode != "none":
            if self._json_mode == "schema":
                kwargs["response_format"] = {
                    "type": "json_schema",
                    "json_schema": {
                        "name": re.sub(r"[^A-Za-z0-9_-]", "_", request.role)[:64] or "reply",
                        "schema": dict(request.json_schema),
                        "strict": False,
                    },
                }
            else:
                kwargs["response_format"] = {"type": "json_object"}
        return kwargs


def _split_query(url: str) -> tuple[str, dict[str, str]]:
    """A base URL without its query string, and the query as parameters the SDK adds to every
    request (``…/v1?api-version=X`` would otherwise become ``…/v1?api-version=X/chat/…``)."""
    parts = urlsplit(url)
    if not parts.query:
        return url, {}
    address = urlunsplit((parts.scheme, parts.netloc, parts.path, "", parts.fragment))
    return address, dict(parse_qsl(parts.query, keep_blank_values=True))


class _AttemptFailed(Exception):
    """One attempt that did not give a chat completion (already phrased, already scrubbed)."""

    def __init__(self, message: str, retryable: bool) -> None:
        self.message = message
        self.retryable = retryable
        super().__init__(message)


def _count(value: Any) -> int:
    """A token count from a reply's ``usage`` (anything else counts 0)."""
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 0 else 0


def _error_text(exc: Any) -> str:
    body = getattr(exc, "body", None)
    if isinstance(body, dict):
        err = body.get("error", body)
        if isinstance(err, dict) and isinstance(err.get("message"), str):
            return str(err["message"])[:300]
        if isinstance(err, str):
            return err[:300]
    return str(getattr(exc, "message", "") or exc)[:300]


def _mentions_format(message: str) -> bool:
    low = message.lower()
    return "response_format" in low or "json_schema" in low or "response format" in low
