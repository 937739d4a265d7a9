"""What strict scoring works with, below the metrics and the registered scorers that both use
it: a task's interpreted ground truth (:class:`Reference`) and one prediction's strict outcome
(:class:`StrictOutcome`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from longvil.domain import Action
from longvil.world.strict import WorldState


@dataclass
class Reference:
    """The ground truth of one task, interpreted once."""

    actions: list[Action]
    final: WorldState | None
    error: str | None = None


@dataclass
class StrictOutcome:
    EMA: float
    SMS: float
    FSA: float
    status: str
    detail: str
    actions: list[Action] = field(default_factory=list)
