"""Role implementations by backend name, with plug-in discovery.

``REGISTRY.register_backend(name, {role: factory})``; a factory gets a :class:`BackendContext`.
Names in :data:`PLUGIN_MODULES` are imported on first use (``vision`` →
``longvil.perception.backend``), and packages may register through the ``longvil.backends``
entry-point group (the entry point is called with the registry).
"""

from __future__ import annotations

import importlib
import logging
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from longvil.agent.roles import ROLE_PROTOCOLS
from longvil.agent.run_state import RunState
from longvil.config import ALL_ROLES, PipelineConfig
from longvil.errors import ConfigError
from longvil.vlm.base import VLM

log = logging.getLogger(__name__)


@dataclass
class BackendContext:
    """What a role factory gets: the config, the backend's name, (lazily) its VLM, and the
    backend's :class:`~longvil.agent.run_state.RunState` for this run — shared by all its roles
    of one run, fresh for the next."""

    backend: str
    config: PipelineConfig
    vlm_provider: Callable[[str], VLM] | None = None
    state: RunState = field(default_factory=RunState)

    def vlm(self) -> VLM:
        if self.vlm_provider is None:
            raise ConfigError(f"backend {self.backend!r} needs a model, and none is configured")
        return self.vlm_provider(self.backend)


RoleFactory = Callable[[BackendContext], Any]

#: Backends that live in modules imported on first use (the module registers them).
PLUGIN_MODULES: dict[str, str] = {"vision": "longvil.perception.backend"}
ENTRY_POINT_GROUP = "longvil.backends"


class Registry:
    """Role implementations by (backend, role)."""

    def __init__(self) -> None:
        self._factories: dict[str, dict[str, RoleFactory]] = {}
        self._lock = threading.Lock()
        self._loaded: set[str] = set()
        self._import_errors: dict[str, ImportError] = {}

    def register(self, backend: str, role: str, factory: RoleFactory) -> None:
        if role not in ALL_ROLES:
            raise ConfigError(f"unknown role {role!r} (roles: {', '.join(ALL_ROLES)})")
        with self._lock:
            self._factories.setdefault(backend, {})[role] = factory

    def register_backend(self, backend: str, factories: Mapping[str, RoleFactory]) -> None:
        for role, factory in factories.items():
            self.register(backend, role, factory)

    def _load(self, backend: str) -> None:
        if backend in self._factories or backend in self._loaded:
            return
        self._loaded.add(backend)
        module = PLUGIN_MODULES.get(backend)
        if module is not None:
            try:
                importlib.import_module(module)
            except ImportError as exc:
                log.debug("backend %s: cannot import %s: %s", backend, module, exc)
                self._import_errors[backend] = exc
        if backend in self._factories:
            return
        try:
            from importlib.metadata import entry_points

            for ep in entry_points(group=ENTRY_POINT_GROUP):
                if ep.name == backend:
                    hook = ep.load()
                    if callable(hook):
                        hook(self)
        except Exception as exc:  # a broken plug-in must not break other backends
            log.warning("backend %s: entry point failed: %s", backend, exc)

    def unregister(self, backend: str) -> None:
        """Forget a backend (and that its plug-in module was tried)."""
        with self._lock:
            self._factories.pop(backend, None)
            self._loaded.discard(backend)

    def backends(self) -> list[str]:
        with self._lock:
            return sorted(self._factories)

    def providers(self, role: str) -> list[str]:
        """The backends that can answer ``role`` (built-in plug-ins included)."""
        for name in PLUGIN_MODULES:
            self._load(name)
        with self._lock:
            return sorted(b for b, f in self._factories.items() if role in f)

    def roles_of(self, backend: str) -> list[str]:
        self._load(backend)
        return [r for r in ALL_ROLES if r in self._factories.get(backend, {})]

    def has(self, backend: str, role: str | None = None) -> bool:
        self._load(backend)
        if backend not in self._factories:
            return False
        return role is None or role in self._factories[backend]

    def create(self, backend: str, role: str, ctx: BackendContext) -> Any:
        self._load(backend)
        if backend not in self._factories:
            if backend in self._import_errors:  # a built-in backend whose extra is missing
                from longvil.extras import missing_extra

                err = missing_extra(self._import_errors[backend], f"the {backend} backend")
                if err is not None:
                    raise err
            valid = ", ".join(self.providers(role))
            raise ConfigError(f"unknown backend {backend!r} (valid for {role}: {valid})")
        factory = self._factories[backend].get(role)
        if factory is None:
            offers = ", ".join(self.roles_of(backend))
            raise ConfigError(
                f"backend {backend!r} does not provide {role} (it provides: {offers})"
            )
        impl = factory(ctx)
        proto = ROLE_PROTOCOLS[role]
        if not isinstance(impl, proto):
            raise ConfigError(
                f"backend {backend!r}: its {role} does not implement the {role} interface"
            )
        return impl


REGISTRY = Registry()
