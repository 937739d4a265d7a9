"""Fault injection against the local OpenAI-compatible server, one call at a time: every fault a
real server shows ends in bounded time with one clear error (or a clean reply), and neither the
key nor the base URL's password reaches the reply, the error or the cache."""

from __future__ import annotations

import logging
import time
from pathlib import Path

import pytest

from longvil.errors import BackendError
from longvil.vlm.base import Message, VLMRequest
from longvil.vlm.cache import Cache, CachedVLM
from longvil.vlm.openai_compat import OpenAICompatVLM, RetryPolicy
from longvil.vlm.testing import (
    ChatServer,
    Drip,
    Fault,
    Item,
    RawBody,
    RecordedRequest,
    Reset,
    RoleScript,
    Slow,
)

KEY = "sk-fault-suite-KEY-5b1e9d0c77aa"
PASSWORD = "pw-Fault-9c41e2"
QUERY_SECRET = "qs-Fault-0d8b33"
TIMEOUT = 1.0
ATTEMPTS = 2


def client(url: str, cap_bytes: int = 2_000_000) -> OpenAICompatVLM:
    return OpenAICompatVLM(
        base_url=url,
        model="fault-model",
        environ={"OPENAI_API_KEY": KEY},
        timeout_s=TIMEOUT,
        retry=RetryPolicy(attempts=ATTEMPTS, base_s=0.01, retry_after_cap_s=0.05),
        max_reply_bytes=cap_bytes,
    )


def ask(role: str = "GetPlan") -> VLMRequest:
    return VLMRequest((Message.user("plan this"),), role=role, json_schema={"type": "object"})


def secrets_in(text: str) -> list[str]:
    return [s for s in (KEY, PASSWORD, QUERY_SECRET) if s in text]


#: fault → (what the server answers, what the error says, whether it is retried)
FAULTS: dict[str, tuple[Item, str, bool]] = {
    "500 forever": (Fault(500, {}, "internal error"), "HTTP 500: internal error", True),
    "429 Retry-After 3600": (
        Fault(429, {"Retry-After": "3600"}, "slow down"),
        "HTTP 429: slow down (Retry-After 3600 s, cut to the 0.05 s cap)",
        True,
    ),
    "hang": (Slow(30.0, "late"), "no complete reply within the 1 s timeout", True),
    "drip": (Drip('{"actions": []}', 0.2), "no complete reply within the 1 s timeout", True),
    "invalid JSON": (
        RawBody(b'{"choices": [{"message": '),
        "HTTP 200 with a body that is not JSON (application/json, 25 bytes",
        True,
    ),
    "HTML error page": (
        RawBody(b"<html><body>502 Bad Gateway</body></html>", content_type="text/html"),
        "HTTP 200 with a body that is not JSON (text/html",
        True,
    ),
    "empty choices": (RawBody.json({"choices": []}), "HTTP 200 with no choices", True),
    "10 MB reply": ("x" * 10_000_000, "the reply is larger than the 2 MB cap", False),
    "reset mid-body": (Reset('{"actions": []}', 30), "connection failed", True),
}


@pytest.mark.parametrize("name", list(FAULTS))
def test_fault_ends_in_bounded_time_with_one_clear_error(name: str) -> None:
    item, message, retried = FAULTS[name]
    with ChatServer(RoleScript({"GetPlan": [item] * ATTEMPTS})) as server:
        vlm = client(server.url)
        started = time.monotonic()
        with pytest.raises(BackendError) as err:
            vlm.complete(ask())
        elapsed = time.monotonic() - started
        asked = server.count()
    text = str(err.value)
    assert "\n" not in text and message in text, text
    assert text.startswith("GetPlan: fault-model at http://127.0.0.1:")
    assert asked == (ATTEMPTS if retried else 1)
    # each attempt is bounded as a whole (connect, send, the whole reply), whatever the server does
    assert elapsed < ATTEMPTS * (TIMEOUT + 0.5), elapsed


def test_prose_is_a_reply_without_json_not_a_backend_error() -> None:
    with ChatServer(RoleScript({"GetPlan": ["I cannot see any blocks here."]})) as server:
        reply = client(server.url).complete(ask())
    assert reply.text == "I cannot see any blocks here." and reply.json is None


def test_retry_after_above_the_cap_is_cut_and_said(caplog: pytest.LogCaptureFixture) -> None:
    script = RoleScript({"GetPlan": [Fault(429, {"Retry-After": "3600"}, "busy"), '{"a": 1}']})
    with ChatServer(script) as server, caplog.at_level(logging.WARNING, "longvil"):
        started = time.monotonic()
        reply = client(server.url).complete(ask())
        elapsed = time.monotonic() - started
    assert reply.json == {"a": 1} and reply.http_attempts == 2
    assert elapsed < 1.0
    assert "asked to wait 3600 s before retrying; waiting 0.05 s (the cap)" in caplog.text


def echo(req: RecordedRequest) -> str:
    return f'{{"actions": [], "note": "you sent {req.credentials}"}}'


def test_a_reply_that_echoes_the_key_is_scrubbed_before_the_cache(tmp_path: Path) -> None:
    with ChatServer(echo) as server:
        vlm = CachedVLM(client(server.url), Cache(tmp_path))
        reply = vlm.complete(ask())
        assert KEY in server.requests[0].credentials  # the server did see (and repeat) it
    assert "***" in reply.text and secrets_in(reply.text) == []
    assert reply.json == {"actions": [], "note": "you sent ***"}
    for path in tmp_path.rglob("*"):
        if path.is_file():
            assert KEY.encode() not in path.read_bytes(), path


def test_an_error_that_echoes_the_credentials_is_scrubbed() -> None:
    url_with = "http://bob:{pw}@127.0.0.1:{port}/v1?api-key={qs}&api-version=2024"

    def responder(req: RecordedRequest) -> Fault:
        return Fault(401, {}, f"bad credentials: {req.credentials}")

    with ChatServer(responder) as server:
        url = url_with.format(pw=PASSWORD, port=server.port, qs=QUERY_SECRET)
        with pytest.raises(BackendError) as err:
            client(url).complete(ask())
        sent = server.requests[0]
    # the password went as HTTP basic auth, the query as a query (not glued into the path)
    assert PASSWORD in sent.credentials and QUERY_SECRET in sent.credentials
    assert sent.path.startswith("/v1/chat/completions?")
    assert "HTTP 401: bad credentials:" in str(err.value)
    assert secrets_in(str(err.value)) == []


def test_credentials_in_the_base_url_are_not_in_the_endpoint() -> None:
    with ChatServer(RoleScript({"GetPlan": ["{}"]})) as server:
        url = f"http://bob:{PASSWORD}@127.0.0.1:{server.port}/v1?token={QUERY_SECRET}"
        vlm = client(url)
        vlm.complete(ask())
    assert vlm.endpoint == f"http://127.0.0.1:{server.port}/v1"


def test_the_cache_is_keyed_on_the_endpoint(tmp_path: Path) -> None:
    """Two servers, one model name: B's request is not answered with A's cached reply."""
    cache = Cache(tmp_path)
    with (
        ChatServer(RoleScript({"GetPlan": ['{"from": "A"}']})) as a,
        ChatServer(RoleScript({"GetPlan": ['{"from": "B"}']})) as b,
    ):
        first = CachedVLM(client(a.url), cache).complete(ask())
        second = CachedVLM(client(b.url), cache).complete(ask())
        again = CachedVLM(client(a.url), cache).complete(ask())
        assert b.count() == 1 and a.count() == 1
    assert (first.json, second.json, again.json) == ({"from": "A"}, {"from": "B"}, {"from": "A"})
    assert again.cached and not second.cached
    # the trace's request hash does not depend on the endpoint (a trace replays anywhere)
    assert first.request_hash == second.request_hash == ask().hash("fault-model")


def test_credentials_do_not_split_the_cache(tmp_path: Path) -> None:
    cache = Cache(tmp_path)
    with ChatServer(RoleScript({"GetPlan": ['{"n": 1}', '{"n": 2}']})) as server:
        plain = CachedVLM(client(server.url), cache).complete(ask())
        url = f"http://bob:{PASSWORD}@127.0.0.1:{server.port}/v1"
        with_auth = CachedVLM(client(url), cache).complete(ask())
        assert server.count() == 1
    assert with_auth.cached and with_auth.json == plain.json


def test_each_concurrent_call_keeps_its_own_deadline() -> None:
    """One client, two threads: a dripping call is cut at its timeout while a quick one on the
    same connection pool answers at once (the deadline is per call, not per client)."""
    from concurrent.futures import ThreadPoolExecutor

    script = RoleScript({"Slow": [Drip("late", 0.2)] * ATTEMPTS, "Quick": ['{"ok": 1}']})
    with ChatServer(script) as server:
        vlm = client(server.url)
        with ThreadPoolExecutor(2) as pool:
            started = time.monotonic()
            slow = pool.submit(vlm.complete, ask("Slow"))
            time.sleep(0.3)  # the slow call is mid-drip
            quick = pool.submit(vlm.complete, ask("Quick")).result(timeout=10)
            quick_s = time.monotonic() - started
            with pytest.raises(BackendError, match="within the 1 s timeout"):
                slow.result(timeout=10)
            slow_s = time.monotonic() - started
    assert quick.json == {"ok": 1} and quick_s < TIMEOUT
    assert slow_s < ATTEMPTS * (TIMEOUT + 0.5)
