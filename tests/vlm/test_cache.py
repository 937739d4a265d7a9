"""The persistent request cache."""

from __future__ import annotations

from pathlib import Path

import pytest

from longvil.vlm.base import Message, VLMRequest
from longvil.vlm.cache import Cache, CachedVLM, default_cache_dir
from longvil.vlm.openai_compat import OpenAICompatVLM, RetryPolicy
from longvil.vlm.scripted import ScriptedVLM
from longvil.vlm.testing import ChatServer, RoleScript

KEY = "sk-test-longvil-SECRET-cache-0123456789"


def req(temperature: float = 0.0, force: bool = False, text: str = "hi") -> VLMRequest:
    return VLMRequest(
        (Message.user(text),), role="GetPlan", temperature=temperature, force_cache=force
    )


def test_hit_after_miss_persists_across_instances(tmp_path: Path) -> None:
    inner = ScriptedVLM(["one", "two", "three"])
    vlm = CachedVLM(inner, Cache(tmp_path))
    a = vlm.complete(req())
    b = vlm.complete(req())
    assert (a.text, a.cached, b.text, b.cached) == ("one", False, "one", True)
    assert b.request_hash == a.request_hash and b.cost_usd == 0.0 and b.usage == a.usage
    again = CachedVLM(ScriptedVLM([]), Cache(tmp_path))  # a new process, an empty script
    assert again.complete(req()).text == "one"
    assert vlm.complete(req(text="other")).text == "two"
    assert len(inner.requests) == 2


def test_empty_replies_are_not_cached(tmp_path: Path) -> None:
    inner = ScriptedVLM(["", "now"])
    vlm = CachedVLM(inner, Cache(tmp_path))
    assert [vlm.complete(req()).text for _ in range(3)] == ["", "now", "now"]


def test_sampled_calls_bypass_unless_forced(tmp_path: Path) -> None:
    inner = ScriptedVLM(["a", "b", "c", "d"])
    vlm = CachedVLM(inner, Cache(tmp_path))
    assert [vlm.complete(req(0.7)).text for _ in range(2)] == ["a", "b"]
    assert [vlm.complete(req(0.7, force=True)).text for _ in range(2)] == ["c", "c"]


def test_cache_never_holds_the_key(tmp_path: Path) -> None:
    with ChatServer(RoleScript({"GetPlan": ['{"actions": []}']})) as server:
        raw = OpenAICompatVLM(
            base_url=server.url, environ={"OPENAI_API_KEY": KEY}, retry=RetryPolicy(1)
        )
        vlm = CachedVLM(raw, Cache(tmp_path))
        vlm.complete(req())
        vlm.complete(req())
        assert server.count() == 1
    for f in tmp_path.rglob("*"):
        if f.is_file():
            data = f.read_bytes()
            assert KEY.encode() not in data and b"SECRET" not in data


def test_default_dir(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("LONGVIL_CACHE_DIR", str(tmp_path / "c"))
    assert default_cache_dir() == tmp_path / "c"
    monkeypatch.delenv("LONGVIL_CACHE_DIR")
    assert default_cache_dir() == Path("~/.cache/longvil").expanduser()


def test_namespaces(tmp_path: Path) -> None:
    c = Cache(tmp_path)
    c.put("a", "k", {"x": 1})
    assert c.get("a", "k") == {"x": 1} and c.get("b", "k") is None
    assert c.count("a") == 1 and c.count() == 1
