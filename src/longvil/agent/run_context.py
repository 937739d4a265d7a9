"""One run's context: everything a stage of the pipeline reads or records while one video is
imitated — the configuration, the roles and each backend's state made for this run, the trace,
and the call budget.

A :class:`~longvil.agent.pipeline.Pipeline` holds only what outlives a run (the configuration,
the registry, the VLM clients and the cache) and makes a fresh :class:`RunContext` for every
run, so one pipeline may run several videos at once in threads.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from longvil.agent.budget import CallBudget
from longvil.agent.frames import KeyframeExtractor
from longvil.agent.records import Trace
from longvil.agent.run_state import RunState
from longvil.agent.tools import BackendContext, Registry
from longvil.config import PipelineConfig
from longvil.vlm.base import VLM
from longvil.vlm.cache import Cache


@dataclass
class RunContext:
    """The per-run state of the pipeline's stages (never shared between runs)."""

    config: PipelineConfig
    registry: Registry
    vlm: Callable[[str], VLM]
    open_cache: Callable[[], Cache | None]
    extractor: KeyframeExtractor
    extractor_given: bool
    trace: Trace
    progress: bool = False
    #: set once GetPlan has said how many steps there are (the limit depends on it)
    budget: CallBudget = field(default_factory=lambda: CallBudget(0))
    #: the hand-speed keyframes came from the cache
    keyframe_hit: bool = False
    _roles: dict[tuple[str, str], Any] = field(default_factory=dict)
    _states: dict[str, RunState] = field(default_factory=dict)
    _lock: threading.RLock = field(default_factory=threading.RLock)

    @property
    def cache(self) -> Cache | None:
        """The request cache, opened on first use (a run that caches nothing creates none)."""
        return self.open_cache()

    def role(self, role: str, backend: str | None = None) -> Any:
        """The role's implementation for this run (made on first use; each backend's roles share
        one fresh :class:`RunState`)."""
        name = backend or self.config.role_backend(role)
        key = (role, name)
        with self._lock:
            if key not in self._roles:
                state = self._states.setdefault(name, RunState())
                ctx = BackendContext(name, self.config, self.vlm, state)
                self._roles[key] = self.registry.create(name, role, ctx)
            return self._roles[key]

    def paid(self, role: str, backend: str | None = None) -> bool:
        """Does this role's implementation call a model (and so count against the budget)?"""
        return bool(getattr(self.role(role, backend), "calls_model", False))
