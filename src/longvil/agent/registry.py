"""Role implementations by backend name, with plug-in discovery.

``REGISTRY.register_backend(name, {role: factory})``; a factory gets a :class:`BackendContext`.
The backends are a :class:`longvil.registry.Registry` of role tables (role → factory) whose
entries come from

* code: ``register`` / ``register_backend`` (the built-ins: ``compiler``, ``static`` and the
  seven VLM roles of every VLM provider, :mod:`longvil.agent.tools`);
* :data:`PLUGIN_MODULES`: names whose module is imported on first use and registers them
  (``vision`` → ``longvil.perception.backend``);
* the ``longvil.backends`` entry-point group: the target is either a role table (a mapping role
  → factory, registered under the entry point's name) or a hook called with this registry that
  registers the backend itself (the older form, still honoured);
* the VLM providers (:mod:`longvil.vlm.providers`): a provider's name that is no backend yet
  becomes one — the seven VLM roles over the provider's model.

Every role a factory makes is checked against the role's protocol in :mod:`longvil.agent.roles`
by its method *signatures* — parameter names, their number, and the item types where they are
annotated (:func:`role_problems`) — so a SpatialVerify registered as TemporalVerify is refused,
although both have a ``verify`` method.
"""

from __future__ import annotations

import importlib
import inspect
import logging
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from longvil.agent.roles import ROLE_PROTOCOLS
from longvil.agent.run_state import RunState
from longvil.config import ALL_ROLES, PipelineConfig
from longvil.errors import ConfigError
from longvil.registry import Registry as _Registry
from longvil.signatures import protocol_methods, protocol_problems
from longvil.vlm.base import VLM
from longvil.vlm.providers import VLM_PROVIDERS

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
#: a backend: the factories of the roles it answers
RoleTable = dict[str, RoleFactory]

#: Registers the seven VLM roles of a VLM provider under its name; set by
#: :mod:`longvil.agent.vlm_roles` (which builds on this module) through :func:`set_vlm_roles`.
_VLM_ROLES: list[Callable[[str, Registry], None]] = []


def set_vlm_roles(register: Callable[[str, Registry], None]) -> None:
    """How a VLM provider's name becomes a backend (``register(name, registry)``)."""
    _VLM_ROLES[:] = [register]


#: Backends that live in modules imported on first use (the module registers them).
PLUGIN_MODULES: dict[str, str] = {"vision": "longvil.perception.backend"}
ENTRY_POINT_GROUP = "longvil.backends"


_CHECKED: dict[tuple[type, str], tuple[str, ...]] = {}


def _type_problems(cls: type, role: str) -> tuple[str, ...]:
    """The problems of a class as ``role`` (judged once per class and role)."""
    key = (cls, role)
    if key not in _CHECKED:
        _CHECKED[key] = tuple(protocol_problems(cls, ROLE_PROTOCOLS[role]))
    return _CHECKED[key]


def role_problems(impl: object, role: str) -> list[str]:
    """What keeps ``impl`` from implementing ``role``: missing methods, or methods whose
    signatures (parameter names and count, annotated item and result types) differ from the
    role's protocol (empty: none)."""
    if role not in ROLE_PROTOCOLS:
        raise ConfigError(f"unknown role {role!r} (roles: {', '.join(ALL_ROLES)})")
    cls = type(impl)
    if all(
        inspect.isfunction(getattr(cls, m, None)) for m in protocol_methods(ROLE_PROTOCOLS[role])
    ):
        return list(_type_problems(cls, role))  # plain methods: the class says it all
    return protocol_problems(impl, ROLE_PROTOCOLS[role])


def _role_table(name: str, table: Mapping[Any, Any]) -> RoleTable:
    out: RoleTable = {}
    for role, factory in table.items():
        if role not in ALL_ROLES:
            raise ConfigError(
                f"backend {name!r}: unknown role {role!r} (roles: {', '.join(ALL_ROLES)})"
            )
        if not callable(factory):
            raise ConfigError(f"backend {name!r}: its {role} factory is not callable")
        out[str(role)] = factory
    return out


class Registry:
    """Role implementations by (backend, role)."""

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._load_lock = threading.RLock()
        self._tried: set[str] = set()
        self._import_errors: dict[str, ImportError] = {}
        self._plugin_errors: dict[str, ConfigError] = {}
        #: the backends' role tables, by backend name
        self.tables: _Registry[RoleTable] = _Registry(
            "backend", ENTRY_POINT_GROUP, check=self._check_entry
        )

    # -- registering --------------------------------------------------------------------------

    def register(self, backend: str, role: str, factory: RoleFactory) -> None:
        if role not in ALL_ROLES:
            raise ConfigError(f"unknown role {role!r} (roles: {', '.join(ALL_ROLES)})")
        with self._lock:
            table = dict(self.tables.loaded(backend) or {})
            table[role] = factory
            self.tables.register(backend, table)

    def register_backend(self, backend: str, factories: Mapping[str, RoleFactory]) -> None:
        for role, factory in factories.items():
            self.register(backend, role, factory)

    def unregister(self, backend: str) -> None:
        """Forget a backend (and that its plug-in module was tried)."""
        with self._lock:
            self.tables.unregister(backend)
            self._tried.discard(backend)
            self._plugin_errors.pop(backend, None)

    def _check_entry(self, name: str, loaded: object) -> RoleTable:
        """An entry point's target: a role table, or a hook that registers the backend."""
        if isinstance(loaded, Mapping):
            return _role_table(name, loaded)
        if callable(loaded):
            loaded(self)
            table = self.tables.loaded(name)
            if table is None:
                raise ConfigError(
                    f"backend {name!r}: its entry point ran but registered no backend {name!r}"
                )
            return table
        raise ConfigError(
            f"backend {name!r}: an entry point names a role table (role → factory) or a hook "
            f"(registry) -> None, not a {type(loaded).__name__}"
        )

    # -- looking up ---------------------------------------------------------------------------

    def _load(self, backend: str) -> None:
        """Find ``backend`` once: its plug-in module, its entry point, or its VLM provider.
        One thread at a time, so that a second caller never sees it half loaded."""
        with self._load_lock:
            with self._lock:
                if backend in self._tried or self.tables.loaded(backend) is not None:
                    return
                self._tried.add(backend)
            self._find(backend)

    def _find(self, backend: str) -> None:
        module = PLUGIN_MODULES.get(backend)
        if module is not None:
            try:
                importlib.import_module(module)
            except ImportError as exc:
                log.debug("backend %s: cannot import %s: %s", backend, module, exc)
                self._import_errors[backend] = exc
            if self.tables.loaded(backend) is not None:
                return
        if backend in self.tables:  # an entry point (or a lazy reference)
            try:
                self.tables.get(backend)
            except ConfigError as exc:  # a broken plug-in must not break other backends;
                log.debug("%s", exc)  # it is the error of the run that asks for it
                self._plugin_errors[backend] = exc
            return
        if backend in VLM_PROVIDERS and _VLM_ROLES:  # the seven VLM roles over its model
            _VLM_ROLES[0](backend, self)

    def _known(self, backend: str) -> bool:
        self._load(backend)
        return self.tables.loaded(backend) is not None

    def _table(self, backend: str) -> RoleTable:
        if not self._known(backend):
            return {}
        return self.tables.loaded(backend) or {}

    def backends(self) -> list[str]:
        """The backends registered so far (plug-ins not yet asked for are not listed)."""
        with self._lock:
            return sorted(n for n in self.tables.names() if self.tables.loaded(n) is not None)

    def providers(self, role: str) -> list[str]:
        """The backends that can answer ``role`` (built-in plug-ins, entry points and VLM
        providers included)."""
        for name in [*PLUGIN_MODULES, *self.tables.names(), *VLM_PROVIDERS.names()]:
            self._load(name)
        return sorted(b for b in self.tables.names() if role in self._table(b))

    def roles_of(self, backend: str) -> list[str]:
        table = self._table(backend)
        return [r for r in ALL_ROLES if r in table]

    def has(self, backend: str, role: str | None = None) -> bool:
        if not self._known(backend):
            return False
        return role is None or role in self._table(backend)

    def why_missing(self, backend: str, role: str) -> ConfigError:
        """The error for a ``backend`` that cannot answer ``role``: the plug-in's own load
        failure, the missing extra of a built-in one, "unknown backend" with the valid names,
        or "does not provide" with the roles it has."""
        if self._known(backend):
            offers = ", ".join(self.roles_of(backend))
            return ConfigError(
                f"backend {backend!r} does not provide {role} (it provides: {offers})"
            )
        if backend in self._plugin_errors:  # a plug-in that failed to load: say why
            return self._plugin_errors[backend]
        if backend in self._import_errors:  # a built-in backend whose extra is missing
            from longvil.extras import missing_extra

            err = missing_extra(self._import_errors[backend], f"the {backend} backend")
            if err is not None:
                return err
        valid = ", ".join(self.providers(role))
        return ConfigError(f"unknown backend {backend!r} (valid for {role}: {valid})")

    def create(self, backend: str, role: str, ctx: BackendContext) -> Any:
        factory = self._table(backend).get(role) if self._known(backend) else None
        if factory is None:
            raise self.why_missing(backend, role)
        impl = factory(ctx)
        problems = role_problems(impl, role)
        if problems:
            raise ConfigError(
                f"backend {backend!r}: its {role} does not implement the {role} interface "
                f"({'; '.join(problems)})"
            )
        return impl


REGISTRY = Registry()
