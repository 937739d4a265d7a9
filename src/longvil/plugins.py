"""``longvil plugins``: every extension point, its entry-point group and the names it holds.

Each kind is a :class:`longvil.registry.Registry` in the module that owns it; listing names reads
the installed packages' entry points but imports no plug-in.  docs/extending.md shows how to add
one of each kind.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from longvil.registry import Registry


@dataclass(frozen=True)
class Kind:
    """One extension point: what it is, where its registry lives, what a plug-in provides."""

    title: str
    registry: str  # "module:attr" of its Registry
    provides: str


KINDS = (
    Kind("methods", "longvil.methods:METHODS", "(PipelineConfig) -> Method"),
    Kind(
        "role backends",
        "longvil.agent.tools:REGISTRY",  # the built-ins register there
        "{role: (BackendContext) -> role} or a hook (registry) -> None",
    ),
    Kind("VLM providers", "longvil.vlm.providers:VLM_PROVIDERS", "(VLMOptions) -> VLM"),
    Kind("hand trackers", "longvil.video.hands:HAND_TRACKERS", "(**options) -> HandTracker"),
    Kind(
        "outline providers",
        "longvil.baselines.outlines:OUTLINE_PROVIDERS",
        "() -> ObjectOutlines",
    ),
    Kind("metrics", "longvil.bench.scorers:METRICS", "a Scorer"),
    Kind("robots", "longvil.robot:ROBOTS", "(TaskSample) -> context manager of a Robot"),
)


def entries(kind: Kind) -> tuple[str, list[tuple[str, str]]] | None:
    """The kind's entry-point group and its names with their origins (``"code"`` or the
    distribution that declares it); ``None`` for a kind this installation lacks."""
    module, _, attr = kind.registry.partition(":")
    try:
        obj = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError):
        return None
    if isinstance(obj, Registry):
        return obj.group, [(name, obj.origin(name)) for name in obj.names()]
    return _role_backends(obj)


def _role_backends(roles: object) -> tuple[str, list[tuple[str, str]]]:
    """The role backends: those registered and declared, the lazily imported built-ins and
    every VLM provider (each is also a backend of the seven VLM roles)."""
    from longvil.agent.registry import PLUGIN_MODULES
    from longvil.agent.registry import Registry as RoleRegistry
    from longvil.vlm.providers import VLM_PROVIDERS

    assert isinstance(roles, RoleRegistry)
    found = {name: roles.tables.origin(name) for name in roles.tables.names()}
    for name in PLUGIN_MODULES:
        found.setdefault(name, "code")
    for name in VLM_PROVIDERS.names():
        found.setdefault(name, VLM_PROVIDERS.origin(name))
    return roles.tables.group, sorted(found.items())


def describe() -> list[str]:
    """The lines ``longvil plugins`` prints."""
    lines = []
    for kind in KINDS:
        found = entries(kind)
        if found is None:
            continue
        group, names = found
        lines.append(f"{kind.title} (entry points: {group}; a plug-in provides {kind.provides})")
        lines += [f"  {n}" + ("" if o == "code" else f"  [{o}]") for n, o in names]
    return lines


__all__ = ["KINDS", "describe", "entries"]
