"""The role registry: built-in backends, plug-ins, per-role overrides, clear errors."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import pytest

from longvil.agent import tools
from longvil.agent.pipeline import Pipeline
from longvil.agent.registry import role_problems
from longvil.agent.roles import Evidence, Scene, TemporalItem, TemporalResult, TemporalVerify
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
    assert msg == "unknown backend 'nope' (valid for GetPlan: openai, replay, scripted, vision)"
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
    assert (
        PipelineConfig(backend="openai", code_verify="vlm").role_backend("CorrectCode") == "openai"
    )
    assert PipelineConfig(backend="openai", codegen="vlm").role_backend("CorrectCode") == "openai"
    # a backend of the visual roles only (like vision) runs the default D without code roles
    vision = PipelineConfig(backend="vision")
    assert {vision.role_backend(r) for r in ("GenerateCode", "CorrectCode")} == {"compiler"}
    assert PipelineConfig(backend="openai", codegen="vlm").role_backend("GenerateCode") == "openai"
    assert PipelineConfig(roles={"GetPlan": "vision"}).role_backend("GetPlan") == "vision"
    assert cfg.call_budget(3) == 10 and PipelineConfig(batched=True).call_budget(9) == 5
    assert PipelineConfig(max_calls=3).call_budget(9) == 3


class Renamed:
    def verify(self, scene: Scene, steps: Sequence[TemporalItem]) -> TemporalResult:
        return TemporalResult({}, Evidence())


class ExtraArgument:
    def verify(self, scene: Scene, items: Sequence[TemporalItem], strict: bool) -> Any:
        return None


class WrongResult:
    def verify(self, scene: Scene, items: Sequence[TemporalItem]) -> Evidence:
        return Evidence()


class Unannotated:
    def verify(self, scene, items):  # type: ignore[no-untyped-def]
        return TemporalResult({}, Evidence())


def test_roles_are_told_apart_by_their_signatures() -> None:
    from longvil.perception.backend import VisionSpatialVerify, VisionTemporalVerify

    spatial = VisionSpatialVerify()
    assert isinstance(spatial, TemporalVerify)  # the name-only protocol cannot tell them apart
    assert role_problems(spatial, "TemporalVerify") == [
        "verify(): parameter 'items' is Sequence[SpatialItem], but its callers pass "
        "Sequence[TemporalItem]"
    ]
    assert role_problems(spatial, "SpatialVerify") == []
    assert role_problems(VisionTemporalVerify(), "TemporalVerify") == []
    reg = Registry()
    reg.register("mixed", "TemporalVerify", lambda ctx: VisionSpatialVerify())
    with pytest.raises(
        ConfigError,
        match=r"backend 'mixed': its TemporalVerify does not implement the TemporalVerify "
        r"interface \(verify\(\): parameter 'items' is Sequence\[SpatialItem\]",
    ):
        reg.create("mixed", "TemporalVerify", BackendContext("mixed", PipelineConfig()))

    assert role_problems(Renamed(), "TemporalVerify") == [
        "verify(): parameter 2 is 'steps', not 'items'"
    ]
    assert role_problems(ExtraArgument(), "TemporalVerify") == [
        "verify(): needs 'strict', which its callers do not pass"
    ]
    assert role_problems(WrongResult(), "TemporalVerify") == [
        "verify(): returns Evidence, but its callers expect TemporalResult"
    ]
    assert role_problems(Unannotated(), "TemporalVerify") == []  # names and count still judged
    assert role_problems(object(), "GetPlan") == ["no method get_plan()"]


def test_every_builtin_role_passes_its_own_check_only() -> None:
    ctx = BackendContext("openai", PipelineConfig(), lambda name: ScriptedVLM([]))
    for backend in ("vision", "compiler", "static", "openai"):
        for role in REGISTRY.roles_of(backend):
            impl = REGISTRY.create(backend, role, ctx)
            assert role_problems(impl, role) == [], (backend, role)
            for other in set(REGISTRY.roles_of(backend)) - {role}:
                if {role, other} != {"GenerateCode", "CorrectCode"}:  # the compiler does both
                    assert role_problems(impl, other), (backend, role, other)


def test_a_vlm_provider_is_a_role_backend() -> None:
    from longvil.vlm.providers import VLM_PROVIDERS

    VLM_PROVIDERS.register("in-code-vlm", lambda options: ScriptedVLM([], name="in-code-vlm"))
    try:
        assert REGISTRY.roles_of("in-code-vlm") == list(ROLES)
        assert "in-code-vlm" in REGISTRY.providers("GetPlan")
    finally:
        VLM_PROVIDERS.unregister("in-code-vlm")
        REGISTRY.unregister("in-code-vlm")


def test_entry_points_a_role_table_and_the_older_hook(
    tmp_path: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Both forms of the ``longvil.backends`` group, from an installed distribution."""
    import importlib
    import sys

    from tests.plugins.dist import install_example_plugin

    site = install_example_plugin(tmp_path / "site")
    monkeypatch.syspath_prepend(str(site))
    importlib.invalidate_caches()
    try:
        reg = Registry()  # a fresh registry reads the entry points anew
        ctx = BackendContext("example-backend", PipelineConfig())
        assert reg.roles_of("example-backend") == ["GetPlan", "TemporalVerify", "SpatialVerify"]
        assert type(reg.create("example-backend", "GetPlan", ctx)).__name__ == "BrightestFramePlan"
        with pytest.raises(ConfigError, match="its TemporalVerify does not implement"):
            reg.create("example-backend", "TemporalVerify", ctx)
        assert reg.roles_of("example-hook") == ["GetPlan"]  # the hook registered it
        assert reg.tables.origin("example-hook") == "longvil-example-plugin"
        assert {"example-backend", "example-hook"} <= set(reg.providers("GetPlan"))
    finally:
        for name in [m for m in sys.modules if m.startswith("longvil_example_plugin")]:
            del sys.modules[name]


def test_a_plugin_that_fails_to_load_is_the_error_of_the_run_that_asks_for_it(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """The run names the plug-in's own failure before any work (not "unknown backend"), once,
    and a broken plug-in does not stop the other backends from being listed."""
    reg = Registry()
    reg.tables.register("broken", "tests.agent.no_such_module:ROLES")
    pipeline = Pipeline(PipelineConfig(backend="broken"), registry=reg)
    with caplog.at_level("WARNING"), pytest.raises(ConfigError) as err:
        pipeline.check_backends()
    msg = str(err.value)
    assert msg.startswith("backend 'broken' is not available (cannot import"), msg
    assert "tests.agent.no_such_module" in msg
    assert not caplog.records  # the error is said once, by the run
    assert "openai" in reg.providers("GetPlan") and "broken" not in reg.providers("GetPlan")
    ctx = BackendContext("broken", PipelineConfig())
    with pytest.raises(ConfigError, match="backend 'broken' is not available"):
        reg.create("broken", "GetPlan", ctx)
