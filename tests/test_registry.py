"""The generic :class:`longvil.registry.Registry`: built-ins, lazy references, entry points read
from a real installed distribution, checks, and the "unknown … (valid: …)" errors."""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from longvil.errors import ConfigError
from longvil.registry import Registry, callable_entry, load_reference
from tests.plugins.dist import write_distribution


def test_lookup_names_and_unknown() -> None:
    reg: Registry[int] = Registry("widget", "longvil.tests.none")
    reg.register("b", 2)
    reg.register("a", 1)
    assert reg.get("a") == 1 and reg.names() == ["a", "b"] and list(reg) == ["a", "b"]
    assert "a" in reg and "c" not in reg and reg.origin("a") == "code"
    with pytest.raises(ConfigError, match=r"^unknown widget 'c' \(valid: a, b\)$"):
        reg.get("c")
    reg.unregister("a")
    with pytest.raises(ConfigError, match=r"\(valid: b\)"):
        reg.get("a")
    empty: Registry[int] = Registry("gadget", "longvil.tests.none")
    with pytest.raises(ConfigError, match=r"unknown gadget 'x' \(valid: none\)"):
        empty.get("x")


def test_register_refuses_bad_names_and_unwanted_replacements() -> None:
    reg: Registry[int] = Registry("widget", "longvil.tests.none")
    for bad in ("", " a", "a "):
        with pytest.raises(ConfigError, match="non-empty name"):
            reg.register(bad, 1)
    reg.register("a", 1)
    with pytest.raises(ConfigError, match="widget 'a' is already registered"):
        reg.register("a", 2, replace=False)
    reg.register("a", 3)
    assert reg.get("a") == 3


def test_lazy_reference_is_imported_on_first_use_only() -> None:
    sys.modules.pop("tests.plugins.lazy_target", None)
    reg: Registry[object] = Registry("widget", "longvil.tests.none")
    reg.register("lazy", "tests.plugins.lazy_target:THING")
    assert reg.names() == ["lazy"]
    assert "tests.plugins.lazy_target" not in sys.modules  # listing imports nothing
    assert reg.loaded("lazy") is None
    thing = reg.get("lazy")
    assert "tests.plugins.lazy_target" in sys.modules
    assert thing == {"made": "lazily"} and reg.loaded("lazy") is thing
    assert reg.get("lazy") is thing  # kept, not imported again


def test_broken_references_name_the_entry() -> None:
    reg: Registry[object] = Registry("widget", "longvil.tests.none")
    reg.register("nomodule", "longvil.no_such_module:X")
    reg.register("noattr", "longvil.errors:NoSuchThing")
    reg.register("notref", "longvil.errors")
    reg.register("extra", "mediapipe_not_really:X")
    with pytest.raises(ConfigError, match=r"widget 'nomodule' is not available \(cannot import"):
        reg.get("nomodule")
    with pytest.raises(ConfigError, match=r"widget 'noattr' is not available.*NoSuchThing"):
        reg.get("noattr")
    with pytest.raises(ConfigError, match=r"widget 'notref': not a 'module:attr' reference"):
        reg.get("notref")
    with pytest.raises(ConfigError, match="not available"):
        reg.get("extra")
    assert load_reference("longvil.errors:ConfigError.__name__") == "ConfigError"


def test_check_validates_every_entry_once() -> None:
    seen: list[str] = []

    def check(name: str, entry: object) -> int:
        seen.append(name)
        if not isinstance(entry, int):
            raise ConfigError(f"widget {name!r} is no int")
        return entry

    reg: Registry[int] = Registry("widget", "longvil.tests.none", check=check)
    reg.register("one", 1)
    reg.register("ref", "longvil.registry:__name__")
    assert reg.get("one") == 1 and reg.get("one") == 1 and seen == ["one"]
    with pytest.raises(ConfigError, match="widget 'ref' is no int"):
        reg.get("ref")
    factories: Registry[object] = Registry("maker", "g", check=callable_entry("maker"))
    factories.register("str", "longvil.registry:__name__")
    with pytest.raises(ConfigError, match=r"maker 'str' is not callable \(a str\)"):
        factories.get("str")


@pytest.fixture
def site(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A site folder on ``sys.path`` holding installed distributions (as pip lays them out)."""
    site = tmp_path / "site"
    site.mkdir()
    monkeypatch.syspath_prepend(str(site))
    import importlib

    importlib.invalidate_caches()
    yield site
    for name in [m for m in sys.modules if m.startswith("regtest_plugin")]:
        del sys.modules[name]


def test_entry_points_of_an_installed_distribution(site: Path) -> None:
    (site / "regtest_plugin").mkdir()
    (site / "regtest_plugin" / "__init__.py").write_text(
        "LOADED = True\nTHING = 42\nOTHER = 7\n", encoding="utf-8"
    )
    write_distribution(
        site,
        "regtest-plugin",
        {
            "longvil.tests.widgets": {
                "answer": "regtest_plugin:THING",
                "mine": "regtest_plugin:OTHER",
            }
        },
    )
    reg: Registry[int] = Registry("widget", "longvil.tests.widgets")
    reg.register("mine", 1)  # registered in code: wins over the entry point of the same name
    assert reg.names() == ["answer", "mine"]
    assert "regtest_plugin" not in sys.modules  # listed from the metadata, not imported
    assert reg.origin("answer") == "regtest-plugin" and reg.origin("mine") == "code"
    assert reg.get("answer") == 42 and reg.get("mine") == 1
    other: Registry[int] = Registry("widget", "longvil.tests.other-group")
    assert other.names() == []


def test_a_broken_entry_point_fails_alone_and_names_its_distribution(site: Path) -> None:
    (site / "regtest_plugin").mkdir()
    (site / "regtest_plugin" / "__init__.py").write_text(
        "raise RuntimeError('boom at import')\n", encoding="utf-8"
    )
    write_distribution(
        site, "regtest-plugin", {"longvil.tests.broken": {"bad": "regtest_plugin:X"}}
    )
    reg: Registry[int] = Registry("widget", "longvil.tests.broken")
    reg.register("good", 1)
    with pytest.raises(
        ConfigError,
        match=r"widget 'bad' \(an entry point of regtest-plugin\) failed to load .*boom at import",
    ):
        reg.get("bad")
    assert reg.get("good") == 1


def test_concurrent_first_lookups_agree() -> None:
    calls: list[str] = []
    lock = threading.Lock()

    def check(name: str, entry: object) -> object:
        with lock:
            calls.append(name)
        return entry

    reg: Registry[object] = Registry("widget", "longvil.tests.none", check=check)
    reg.register("x", "tests.plugins.lazy_target:THING")
    got: list[object] = []
    threads = [threading.Thread(target=lambda: got.append(reg.get("x"))) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(got) == 8 and got[0] == {"made": "lazily"} and all(g is got[0] for g in got)
    assert reg.get("x") is reg.loaded("x")
