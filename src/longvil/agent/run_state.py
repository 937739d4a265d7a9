"""Per-run state of a backend: what its roles share while one video is imitated.

A backend's roles often need the same expensive thing — the vision backend's roles all read one
scene analysis (tracking, events, placements).  The pipeline gives every backend a fresh
:class:`RunState` for each run (through :class:`~longvil.agent.registry.BackendContext`), so a
result is computed once per run and shared by that run's roles, and nothing outlives the run:
there is no module-global cache to clear, to grow, or to serve a stale video from.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Hashable
from typing import Any, TypeVar

T = TypeVar("T")


class RunState:
    """Values by key, each computed at most once (thread-safe: roles may run concurrently, and a
    second role asking for a value being computed waits for it instead of computing it again)."""

    def __init__(self) -> None:
        self._values: dict[Hashable, Any] = {}
        self._locks: dict[Hashable, threading.Lock] = {}
        self._lock = threading.Lock()

    def memo(self, key: Hashable, compute: Callable[[], T]) -> T:
        """The value stored under ``key``, computed by ``compute()`` on first use.  An exception
        in ``compute`` stores nothing (the next caller tries again)."""
        with self._lock:
            if key in self._values:
                return self._values[key]  # type: ignore[no-any-return]
            lock = self._locks.setdefault(key, threading.Lock())
        with lock:
            with self._lock:
                if key in self._values:
                    return self._values[key]  # type: ignore[no-any-return]
            value = compute()
            with self._lock:
                self._values[key] = value
            return value

    def __contains__(self, key: Hashable) -> bool:
        with self._lock:
            return key in self._values

    def __len__(self) -> int:
        with self._lock:
            return len(self._values)
