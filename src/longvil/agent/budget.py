"""The call budget: how many model calls one video may make, and the one place they are counted.

Every model call the pipeline makes goes through :meth:`CallBudget.take` (may it be made?) and
:meth:`CallBudget.settle` (what it cost), or both at once through :meth:`CallBudget.call`:

- a call by an implementation that asks no model (``paid=False``: the compiler, the static
  checker, the vision backend) is always allowed and costs what its evidence records (nothing);
- a paid call the budget has no room for is refused and named in :attr:`CallBudget.skipped`;
- a call whose answer was unusable (:class:`~longvil.errors.ModelReplyError`) still counts once;
- a usable answer counts the calls its evidence records (cache hits included, so a warm re-run
  takes the same path).

Calls taken together and run concurrently (plan reflection) are reserved by ``take`` before any
of them runs, so the budget holds however they finish.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, TypeVar

from longvil.agent.roles import Evidence
from longvil.errors import ModelReplyError


class HasEvidence(Protocol):
    @property
    def evidence(self) -> Evidence: ...


R = TypeVar("R", bound=HasEvidence)


class CallBudget:
    """Counts model calls against ``limit`` (see docs/calls.md)."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.used = 0
        self.skipped: list[str] = []
        self._reserved = 0

    def left(self) -> int:
        return self.limit - self.used

    def allows(self, n: int = 1) -> bool:
        return self.used + n <= self.limit

    def spend(self, evidence: Evidence) -> None:
        self.used += len(evidence.calls)

    def take(self, label: str, paid: bool, room: int = 1) -> bool:
        """May a call be made?  A paid one needs ``room`` calls left (a review that may be
        followed by its correction asks for 2) besides those already taken; one is reserved.
        Refused: ``label`` is recorded in :attr:`skipped`."""
        if not paid:
            return True
        if self.left() - self._reserved < room:
            self.skipped.append(label)
            return False
        self._reserved += 1
        return True

    def settle(self, paid: bool, outcome: HasEvidence | ModelReplyError) -> None:
        """A taken call has finished: its answer's calls are counted, an unusable answer once."""
        if paid:
            self._reserved = max(0, self._reserved - 1)
        if isinstance(outcome, ModelReplyError):
            self.used += int(paid)
        else:
            self.spend(outcome.evidence)

    def call(
        self, label: str, paid: bool, make: Callable[[], R], room: int = 1
    ) -> R | ModelReplyError | None:
        """:meth:`take`, make the call, :meth:`settle`: the answer, the model's unusable-answer
        error, or ``None`` where the budget refused the call."""
        if not self.take(label, paid, room):
            return None
        try:
            result: R | ModelReplyError = make()
        except ModelReplyError as exc:
            result = exc
        self.settle(paid, result)
        return result
