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
under the entry point's name.  Names registered in code win over entry points of the same name.
"""

from __future__ import annotations

import importlib
import logging
import threading
from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

from longvil.errors import ConfigError

log = logging.getLogger(__name__)

T = TypeVar("T")


def load_reference(ref: str) -> object:
    """The object a ``"module:attr"`` (or ``"module:attr.sub"``) reference names."""
    module, sep, attr = ref.partition(":")
    if not sep or not module or not attr:
        raise ConfigError(f"not a 'module:attr' reference: {ref!r}")
    obj: object = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


class Registry(Generic[T]):
    """Entries of one kind by name: built-in, registered in code, or from an entry point.

    ``check`` (optional) validates an entry once it is loaded and returns it typed (raise
    :class:`~longvil.errors.ConfigError` with a clear message when it is not of this kind).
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
        self._lock = threading.RLock()
        self._entry_points_read = False

    # -- registering --------------------------------------------------------------------------

    def register(self, name: str, entry: T | str, *, replace: bool = True) -> None:
        """Register ``entry`` (the thing, or a lazy ``"module:attr"`` reference) as ``name``."""
        if not name or not isinstance(name, str):
            raise ConfigError(f"a {self.kind} needs a non-empty name")
        with self._lock:
            if not replace and name in self._entries:
                raise ConfigError(f"{self.kind} {name!r} is already registered")
            self._entries[name] = entry

    def unregister(self, name: str) -> None:
        with self._lock:
            self._entries.pop(name, None)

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
            if ep.name not in self._entries:
                self._entries[ep.name] = ep.value

    def names(self) -> list[str]:
        """Every registered name, entry points included, sorted."""
        with self._lock:
            self._read_entry_points()
            return sorted(self._entries)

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

    def get(self, name: str) -> T:
        """The entry registered as ``name`` (lazy references imported now, then kept)."""
        with self._lock:
            self._read_entry_points()
            if name not in self._entries:
                raise self.unknown(name)
            entry = self._entries[name]
        if isinstance(entry, str):
            try:
                loaded = load_reference(entry)
            except ConfigError:
                raise
            except ImportError as exc:
                from longvil.extras import missing_extra

                err = missing_extra(exc, f"the {self.kind} {name!r}")
                if err is not None:
                    raise err from exc
                raise ConfigError(f"{self.kind} {name!r}: cannot import {entry}: {exc}") from exc
            except AttributeError as exc:
                raise ConfigError(f"{self.kind} {name!r}: {entry} does not exist ({exc})") from exc
            checked = self._check(name, loaded) if self._check is not None else loaded
            with self._lock:
                self._entries[name] = checked  # type: ignore[assignment]
            return checked  # type: ignore[return-value]
        return entry


__all__ = ["Registry", "load_reference"]
