"""The role registry: built-in backends, plug-ins, per-role overrides, clear errors."""

from __future__ import annotations

import json
from typing import Any

import pytest

from longvil.agent import tools
from longvil.agent.pipeline import Pipeline
from longvil.agent.tools import REGISTRY, BackendContext, Registry
from longvil.config import ROLES, PipelineConfig, parse_role_overrides
from longvil.errors import ConfigError
from longvil.vlm.scripted import ScriptedVLM
from tests.agent.support import OBJECTS, RECORDED_KEYFRAMES, VIDEO


def test_builtin_backends() -> None:
    for name in ("openai", "replay", "scripted"):
        assert REGISTRY.roles_of(name) == list(ROLES)
    assert REGISTRY.roles_of("compiler") == ["GenerateCode", "CorrectCode"]
    assert REGISTRY.roles_of("static") == ["CodeVerify"]


def test_unknown_backend_lists_the_valid_ones() -> None:
    ctx = BackendContext("nope", PipelineConfig())
    with pytest.raises(ConfigError) as err:
        REGISTRY.create("nope", "GetPlan", ctx)
    msg = str(err.value)
    assert msg == "unknown backend 'nope' (valid for GetPlan: openai, replay, scripted)"
    with pytest.raises(
        ConfigError,
        match=r"backend 'compiler' does not provide GetPlan \(it provides: GenerateCode, CorrectCode\)",
    ):
        REGISTRY.create("compiler", "GetPlan", ctx)
    with pytest.raises(ConfigError, match="unknown role 'Plan'"):
        Registry().register("x", "Plan", lambda c: None)


@pytest.fixture
def plugin(monkeypatch: pytest.MonkeyPatch) -> Any:
    """``example-plugin`` as a lazily imported plug-in module; forgotten afterwards."""
    import sys

    REGISTRY.unregister("example-plugin")
    sys.modules.pop("tests.agent.plugin_example", None)
    monkeypatch.setitem(tools.PLUGIN_MODULES, "example-plugin", "tests.agent.plugin_example")
    yield "example-plugin"
    REGISTRY.unregister("example-plugin")


def test_lazy_plugin_module_import(plugin: str, monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    assert "tests.agent.plugin_example" not in sys.modules
    assert REGISTRY.has(plugin, "GetPlan")  # imported on first use; the module registered itself
    assert "tests.agent.plugin_example" in sys.modules
    assert REGISTRY.roles_of(plugin) == ["GetPlan"]
    monkeypatch.setitem(tools.PLUGIN_MODULES, "missing", "longvil.no_such_module")
    assert not REGISTRY.has("missing")


def test_vision_is_looked_up_in_its_module() -> None:
    import importlib.util

    assert tools.PLUGIN_MODULES["vision"] == "longvil.perception.backend"
    try:
        spec = importlib.util.find_spec("longvil.perception.backend")
    except ModuleNotFoundError:  # not even the package yet
        spec = None
    if spec is None:
        with pytest.raises(
            ConfigError, match=r"unknown backend 'vision' \(valid for GetPlan: openai"
        ):
            REGISTRY.create("vision", "GetPlan", BackendContext("vision", PipelineConfig()))
    else:  # once the vision backend exists it resolves by this name
        assert REGISTRY.has("vision", "GetPlan")


def test_a_plugin_backend_runs_in_the_pipeline(plugin: str, frames: Any) -> None:
    config = PipelineConfig(
        backend="scripted", cache=False, ablation="A", roles={"GetPlan": plugin}
    )
    vlm = ScriptedVLM([])  # no model call may happen
    res = Pipeline(config, vlms={"scripted": vlm}).run(
        VIDEO, OBJECTS, keyframes=RECORDED_KEYFRAMES, frames=frames
    )
    assert vlm.requests == []
    assert res.plan.action_sequences == [
        "pick('blue hexagonalprism')",
        "place('green cuboid','left')",
    ]
    entry = res.trace.entries[0]
    assert entry.backend == plugin and entry.request_hash is None
    assert entry.summary.startswith("brightest keyframe") and "brightness" in entry.evidence
    assert json.loads(res.trace.model_dump_json())["usage"]["calls"] == 0


def test_wrong_interface_is_rejected() -> None:
    reg = Registry()
    reg.register("bad", "GetPlan", lambda ctx: object())
    with pytest.raises(ConfigError, match="does not implement the GetPlan interface"):
        reg.create("bad", "GetPlan", BackendContext("bad", PipelineConfig()))


def test_role_overrides_and_role_backend() -> None:
    assert parse_role_overrides(["GetPlan=vision", "SpatialVerify=vision"]) == {
        "GetPlan": "vision",
        "SpatialVerify": "vision",
    }
    with pytest.raises(ConfigError, match="ROLE=BACKEND"):
        parse_role_overrides(["GetPlan"])
    cfg = PipelineConfig(backend="openai")
    assert cfg.role_backend("GenerateCode") == cfg.role_backend("CorrectCode") == "compiler"
    assert PipelineConfig(code_verify="vlm").role_backend("CorrectCode") == "openai"
    assert PipelineConfig(codegen="vlm").role_backend("CorrectCode") == "openai"
    # a backend of the visual roles only (like vision) runs the default D without code roles
    vision = PipelineConfig(backend="vision")
    assert {vision.role_backend(r) for r in ("GenerateCode", "CorrectCode")} == {"compiler"}
    assert PipelineConfig(codegen="vlm").role_backend("GenerateCode") == "openai"
    assert PipelineConfig(roles={"GetPlan": "vision"}).role_backend("GetPlan") == "vision"
    assert cfg.call_budget(3) == 10 and PipelineConfig(batched=True).call_budget(9) == 5
    assert PipelineConfig(max_calls=3).call_budget(9) == 3
