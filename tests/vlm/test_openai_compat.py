"""The openai backend over a real socket: retries, Retry-After, timeouts, errors, presets, cost."""

from __future__ import annotations

import json
import time

import pytest

from longvil.errors import BackendError, ConfigError
from longvil.vlm.base import Message, VLMRequest
from longvil.vlm.openai_compat import (
    PRESETS,
    OpenAICompatVLM,
    Price,
    RetryPolicy,
    public_url,
    redact,
    retry_after_seconds,
)
from longvil.vlm.testing import ChatServer, Fault, RoleScript, Slow

KEY = "sk-test-longvil-SECRET-0123456789abcdef"


def client(server: ChatServer, sleeps: list[float] | None = None, **kw: object) -> OpenAICompatVLM:
    opts: dict[str, object] = {"retry": RetryPolicy(attempts=5, base_s=0.001)}
    opts.update(kw)
    return OpenAICompatVLM(
        base_url=server.url,
        model="test-model",
        environ={"OPENAI_API_KEY": KEY},
        sleep=(sleeps.append if sleeps is not None else time.sleep),  # type: ignore[arg-type]
        **opts,  # type: ignore[arg-type]
    )


def ask(role: str = "GetPlan", schema: bool = True) -> VLMRequest:
    return VLMRequest(
        (Message.system("sys"), Message.user("hello")),
        role=role,
        json_schema={"type": "object"} if schema else None,
    )


def test_reply_usage_cost_and_headers() -> None:
    with ChatServer(RoleScript({"GetPlan": ['{"actions": []}']})) as server:
        vlm = client(server, price=Price(2.0, 8.0))
        reply = vlm.complete(ask())
        req = server.requests[0]
    assert reply.json == {"actions": []}
    assert reply.usage.prompt_tokens > 0 and reply.usage.completion_tokens > 0
    assert reply.cost_usd == pytest.approx(
        (reply.usage.prompt_tokens * 2.0 + reply.usage.completion_tokens * 8.0) / 1e6
    )
    assert req.headers["authorization"] == f"Bearer {KEY}"
    assert req.role == "GetPlan"
    assert req.body["response_format"]["type"] == "json_schema"
    assert req.body["temperature"] == 0.0
    assert reply.request_hash == ask().hash("test-model")


def test_429_then_success_honours_retry_after() -> None:
    sleeps: list[float] = []
    script = RoleScript({"GetPlan": [Fault(429, {"Retry-After": "3"}, "slow down"), "ok"]})
    with ChatServer(script) as server:
        reply = client(server, sleeps).complete(ask(schema=False))
        assert server.count() == 2
    assert reply.text == "ok" and reply.http_attempts == 2
    assert sleeps == [3.0]


def test_retry_after_ms_and_backoff_growth() -> None:
    sleeps: list[float] = []
    script = RoleScript(
        {"X": [Fault(503, {"retry-after-ms": "250"}), Fault(500), Fault(502), "fine"]}
    )
    with ChatServer(script) as server:
        vlm = client(server, sleeps, retry=RetryPolicy(attempts=5, base_s=1.0, cap_s=30.0))
        assert vlm.complete(ask("X", schema=False)).text == "fine"
    assert sleeps[0] == 0.25
    # exponential with jitter in [ceil/2, ceil]: after try n the ceiling is base·2^(n-1)
    assert 1.0 <= sleeps[1] <= 2.0 and 2.0 <= sleeps[2] <= 4.0


def test_five_500s_fail_with_one_clear_error() -> None:
    with ChatServer(RoleScript({"GetPlan": [Fault(500, {}, "boom")] * 6})) as server:
        with pytest.raises(BackendError) as err:
            client(server).complete(ask())
        assert server.count() == 5
    msg = str(err.value)
    assert "failed after 5 attempts" in msg and "HTTP 500: boom" in msg and "GetPlan" in msg


def test_client_errors_are_not_retried_and_key_is_scrubbed() -> None:
    script = RoleScript({"GetPlan": [Fault(401, {}, f"Incorrect API key provided: {KEY}")]})
    with ChatServer(script) as server:
        with pytest.raises(BackendError) as err:
            client(server).complete(ask())
        assert server.count() == 1
    assert KEY not in str(err.value) and "HTTP 401" in str(err.value)


def test_timeout_is_retried() -> None:
    script = RoleScript({"GetPlan": [Slow(1.5, "late"), "in time"]})
    with ChatServer(script) as server:
        reply = client(server, timeout_s=0.4).complete(ask(schema=False))
    assert reply.text == "in time" and reply.http_attempts == 2


def test_server_that_rejects_response_format_is_asked_again_without() -> None:
    def responder(req):  # type: ignore[no-untyped-def]
        if "response_format" in req.body:
            return Fault(400, {}, "response_format is not supported")
        return json.dumps({"ok": True})

    with ChatServer(responder) as server:
        vlm = client(server)
        assert vlm.complete(ask()).json == {"ok": True}
        assert vlm.complete(ask()).json == {"ok": True}
        # the second call no longer sends response_format
        assert ["response_format" in r.body for r in server.requests] == [True, False, False]


def test_connection_refused_fails_clearly() -> None:
    server = ChatServer(RoleScript({}))
    url = server.url
    server.stop()  # nothing listens there now
    vlm = OpenAICompatVLM(base_url=url, environ={}, retry=RetryPolicy(attempts=2, base_s=0.001))
    with pytest.raises(BackendError, match="failed after 2 attempts: connection failed"):
        vlm.complete(ask())


def test_presets_and_keys() -> None:
    with pytest.raises(ConfigError, match="set the environment variable OPENAI_API_KEY"):
        OpenAICompatVLM(preset="gpt-4o", environ={})
    with pytest.raises(ConfigError, match="DASHSCOPE_API_KEY"):
        OpenAICompatVLM(preset="qwen-vl-max", environ={})
    with pytest.raises(ConfigError, match="MY_KEY"):
        OpenAICompatVLM(preset="gemini", api_key_env="MY_KEY", environ={"GEMINI_API_KEY": "x"})
    q = OpenAICompatVLM(preset="qwen-vl-max", environ={"DASHSCOPE_API_KEY": "k"})
    assert q.model == "qwen-vl-max" and "dashscope" in q.endpoint and q.price.input_per_mtok > 0
    g = OpenAICompatVLM(preset="gemini", environ={"GEMINI_API_KEY": "k"})
    assert g.endpoint == "https://generativelanguage.googleapis.com/v1beta/openai"
    local = OpenAICompatVLM(preset="ollama", environ={})  # local servers need no key
    assert local.endpoint == "http://localhost:11434/v1" and local.price == Price(0.0, 0.0)
    with pytest.raises(ConfigError, match="needs a model name"):
        OpenAICompatVLM(preset="vllm", environ={})
    assert OpenAICompatVLM(preset="vllm", model="Qwen/Qwen2.5-VL-7B-Instruct", environ={}).model
    with pytest.raises(ConfigError, match="unknown preset 'gpt5'"):
        OpenAICompatVLM(preset="gpt5", environ={})
    assert set(PRESETS) >= {"gpt-4o", "qwen-vl-max", "gemini", "vllm", "ollama", "lmstudio"}
    # a custom URL on this machine works without a key
    assert OpenAICompatVLM(base_url="http://127.0.0.1:9/v1", environ={}).model == "gpt-4o"
    with pytest.raises(ConfigError):
        OpenAICompatVLM(base_url="https://api.example.com/v1", environ={})


def test_helpers() -> None:
    assert public_url("https://user:pw@host:8443/v1/?key=abc#x") == "https://host:8443/v1"
    assert redact(f"bad key {KEY}", (KEY,)) == "bad key ***"
    assert redact("key sk-proj-abcdefghijkl was wrong") == "key *** was wrong"
    assert retry_after_seconds({"Retry-After": "7"}) == 7.0
    assert retry_after_seconds({"retry-after-ms": "1500"}) == 1.5
    assert retry_after_seconds({"Retry-After": "Wed, 21 Oct 2015 07:28:00 GMT"}) == 0.0
    assert retry_after_seconds({}) is None
    assert Price.parse("2.5,10") == Price(2.5, 10.0)
    with pytest.raises(ConfigError):
        Price.parse("cheap")
