"""One generic registry of named, pluggable things — one instance per kind.

Every extension point of longvil (methods, role backends, VLM providers, hand trackers, outline
providers, metrics, robots) is a :class:`Registry`: a *kind* (used in messages), an entry-point
group through which an installed package adds its own entries, and entries by name.  An entry is
either the thing itself (usually a factory) or a lazy ``"module:attr"`` reference, imported on
first use — so the built-ins cost nothing until they are asked for.

A third-party package adds one with an entry point alone (``pyproject.toml``)::

    [project.entry-points."longvil.methods"]
    mymethod = "mypkg.method:make"

The entry point's target is the entry (a ``"module:attr"`` reference loaded on use), registered
under the entry point's name.  Names registered in code win over entry points of the same name;
of two installed packages declaring the same name, the first one listed wins (and a warning says
so).  docs/extending.md shows each kind.
"""

from __future__ import annotations

import importlib
import logging
import threading
from collections.abc import Callable, Iterator
from typing import Any, Generic, TypeVar

from longvil.errors import ConfigError

log = logging.getLogger(__name__)

T = TypeVar("T")


def load_reference(ref: str) -> object:
    """The object a ``"module:attr"`` (or ``"module:attr.sub"``) reference names."""
    module, sep, attr = ref.partition(":")
    module, attr = module.strip(), attr.strip()
    if not sep or not module or not attr:
        raise ConfigError(f"not a 'module:attr' reference: {ref!r}")
    obj: object = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def callable_entry(kind: str) -> Callable[[str, object], Any]:
    """A ``check`` for registries of factories: the loaded entry must be callable (what it is
    called with is the kind's contract, checked where it is called)."""

    def check(name: str, entry: object) -> Any:
        if not callable(entry):
            raise ConfigError(
                f"{kind} {name!r} is not callable (a {type(entry).__name__}); "
                "register a factory (a class or a function)"
            )
        return entry

    return check


class Registry(Generic[T]):
    """Entries of one kind by name: built-in, registered in code, or from an entry point.

    ``check`` (optional) validates an entry once it is loaded and returns it typed (raise
    :class:`~longvil.errors.ConfigError` with a clear message when it is not of this kind).  It
    is applied to every entry on its first :meth:`get` — lazy references and entry points as
    well as things registered in code.
    """

    def __init__(
        self,
        kind: str,
        group: str,
        check: Callable[[str, object], T] | None = None,
    ) -> None:
        self.kind = kind
        self.group = group
        self._check = check
        self._entries: dict[str, T | str] = {}
        self._checked: set[str] = set()
        self._origin: dict[str, str] = {}
        self._lock = threading.RLock()
        self._entry_points_read = False

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {self.group!r})"

    # -- registering --------------------------------------------------------------------------

    def register(self, name: str, entry: T | str, *, replace: bool = True) -> None:
        """Register ``entry`` (the thing, or a lazy ``"module:attr"`` reference) as ``name``."""
        if not isinstance(name, str) or not name.strip() or name != name.strip():
            raise ConfigError(f"a {self.kind} needs a non-empty name without spaces around it")
        with self._lock:
            if not replace and name in self._entries:
                raise ConfigError(f"{self.kind} {name!r} is already registered")
            self._entries[name] = entry
            self._checked.discard(name)
            self._origin[name] = "code"

    def unregister(self, name: str) -> None:
        with self._lock:
            self._entries.pop(name, None)
            self._checked.discard(name)
            self._origin.pop(name, None)

    # -- looking up ---------------------------------------------------------------------------

    def _read_entry_points(self) -> None:
        if self._entry_points_read:
            return
        self._entry_points_read = True
        try:
            from importlib.metadata import entry_points

            found = list(entry_points(group=self.group))
        except Exception as exc:  # a broken installation must not break the built-ins
            log.warning(
                "%s plug-ins (%s): cannot list entry points: %s", self.kind, self.group, exc
            )
            return
        for ep in found:
            dist = getattr(ep.dist, "name", None) or "an installed package"
            if ep.name in self._entries:
                if self._origin.get(ep.name, "code") != "code":
                    log.warning(
                        "%s %r: declared by %s and by %s; using %s",
                        self.kind,
                        ep.name,
                        self._origin[ep.name],
                        dist,
                        self._origin[ep.name],
                    )
                continue
            self._entries[ep.name] = ep.value
            self._origin[ep.name] = dist

    def names(self) -> list[str]:
        """Every registered name, entry points included, sorted."""
        with self._lock:
            self._read_entry_points()
            return sorted(self._entries)

    def origin(self, name: str) -> str:
        """Where ``name`` comes from: ``"code"`` (built in or registered in code) or the name of
        the installed distribution whose entry point declares it."""
        with self._lock:
            self._read_entry_points()
            if name not in self._entries:
                raise self.unknown(name)
            return self._origin.get(name, "code")

    def __contains__(self, name: object) -> bool:
        with self._lock:
            self._read_entry_points()
            return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def unknown(self, name: str) -> ConfigError:
        """The error for a name nobody registered: ``unknown <kind> 'x' (valid: a, b)``."""
        valid = ", ".join(self.names()) or "none"
        return ConfigError(f"unknown {self.kind} {name!r} (valid: {valid})")

    def loaded(self, name: str) -> T | None:
        """The entry registered as ``name`` if it is already loaded and checked, else ``None``
        (imports nothing, reads no entry point)."""
        with self._lock:
            if name in self._checked:
                return self._entries[name]  # type: ignore[return-value]
            entry = self._entries.get(name)
            return None if entry is None or isinstance(entry, str) else entry

    def get(self, name: str) -> T:
        """The entry registered as ``name`` (lazy references imported and checked now, then
        kept)."""
        with self._lock:
            self._read_entry_points()
            if name not in self._entries:
                raise self.unknown(name)
            entry = self._entries[name]
            if name in self._checked:
                return entry  # type: ignore[return-value]
            origin = self._origin.get(name, "code")
        loaded = self._load(name, entry) if isinstance(entry, str) else entry
        checked = self._check(name, loaded) if self._check is not None else loaded
        with self._lock:
            if self._entries.get(name) is entry or self._entries.get(name) is checked:
                self._entries[name] = checked  # type: ignore[assignment]
                self._checked.add(name)
                self._origin[name] = origin  # a hook that registered itself stays a plug-in
        return checked  # type: ignore[return-value]

    def _load(self, name: str, ref: str) -> object:
        where = self._origin.get(name, "code")
        source = "" if where == "code" else f" (an entry point of {where})"
        try:
            return load_reference(ref)
        except ConfigError as exc:
            raise ConfigError(f"{self.kind} {name!r}{source}: {exc}") from None
        except ImportError as exc:
            from longvil.extras import missing_extra

            err = missing_extra(exc, f"the {self.kind} {name!r}")
            if err is not None:
                raise err from exc
            raise ConfigError(
                f"{self.kind} {name!r}{source} is not available (cannot import {ref}: {exc})"
            ) from exc
        except AttributeError as exc:
            raise ConfigError(
                f"{self.kind} {name!r}{source} is not available ({ref} does not exist: {exc})"
            ) from exc
        except Exception as exc:  # a plug-in module that fails on import: name it, keep going
            raise ConfigError(
                f"{self.kind} {name!r}{source} failed to load ({ref}: {type(exc).__name__}: {exc})"
            ) from exc


__all__ = ["Registry", "callable_entry", "load_reference"]
