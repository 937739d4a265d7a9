"""The one place model calls are counted (:class:`longvil.agent.budget.CallBudget`)."""

from __future__ import annotations

from dataclasses import dataclass

from longvil.agent.budget import CallBudget
from longvil.agent.roles import CallInfo, Evidence
from longvil.errors import ModelReplyError


@dataclass
class Answer:
    evidence: Evidence


def answer(calls: int) -> Answer:
    info = CallInfo(backend="b", model="m", endpoint="e", request_hash="h")
    return Answer(Evidence(calls=[info] * calls))


def test_an_answer_counts_its_calls_and_a_free_role_is_never_refused() -> None:
    budget = CallBudget(2)
    assert budget.call("GetPlan", True, lambda: answer(2)) is not None and budget.used == 2
    free = budget.call("GenerateCode", False, lambda: answer(0))  # the compiler: always allowed
    assert isinstance(free, Answer) and budget.used == 2 and budget.skipped == []


def test_a_paid_call_without_room_is_refused_and_named() -> None:
    budget = CallBudget(1)
    budget.used = 1
    made: list[int] = []
    assert budget.call("CorrectPlan", True, lambda: made.append(1) or answer(1)) is None
    assert made == [] and budget.skipped == ["CorrectPlan"] and budget.used == 1


def test_an_unusable_answer_counts_once() -> None:
    budget = CallBudget(5)

    def fails() -> Answer:
        raise ModelReplyError("CodeVerify", "not JSON")

    got = budget.call("CodeVerify", True, fails)
    assert isinstance(got, ModelReplyError) and budget.used == 1
    assert isinstance(budget.call("CodeVerify", False, fails), ModelReplyError)
    assert budget.used == 1  # a free role's failure costs nothing


def test_room_asks_for_more_than_the_one_call() -> None:
    budget = CallBudget(3)
    budget.used = 2  # one call left: no room for a review and its correction
    assert budget.call("CodeVerify", True, lambda: answer(1), room=2) is None
    assert budget.skipped == ["CodeVerify"]
    assert budget.call("CorrectCode", True, lambda: answer(1)) is not None and budget.left() == 0


def test_calls_taken_together_are_reserved_before_any_runs() -> None:
    budget = CallBudget(3)
    budget.used = 1
    taken = [budget.take(f"TemporalVerify step(s) [{n}]", True) for n in (1, 2, 3)]
    assert taken == [True, True, False]
    assert budget.skipped == ["TemporalVerify step(s) [3]"]
    assert budget.take("SpatialVerify step(s) [1]", False)  # free: not reserved
    budget.settle(True, answer(1))
    budget.settle(True, ModelReplyError("TemporalVerify", "bad"))
    assert budget.used == 3 and budget.left() == 0
    assert not budget.take("CorrectPlan", True)  # the reservations are released with the calls
