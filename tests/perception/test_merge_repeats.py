"""Two moves in a row of one object to the same step are one; anything else stays apart."""

from __future__ import annotations

from longvil.domain import PlanStep, Relation
from longvil.perception.analysis import PlannedEvent, merge_repeats
from longvil.perception.events import Move
from longvil.perception.relations import World

WORLD = World.start(["blue hexagonalprism", "white bowl", "purple triangularprism"])


def _move(obj: str, grasp: int, place: int, ref: str, rel: Relation) -> PlannedEvent:
    e = Move(obj, grasp, grasp + 4, place, place + 10, None, None)
    step = PlanStep.pick_place(obj, ref, rel, [grasp, place + 10])
    return PlannedEvent(e, None, step, (), WORLD)


def _steps(planned: list[PlannedEvent]) -> list[tuple[str, list[int]]]:
    out = []
    for p in planned:
        assert p.step is not None
        out.append((" ".join(str(a) for a in p.step.atomic()), list(p.step.frames)))
    return out


def test_the_same_step_twice_in_a_row_is_one_move() -> None:
    notes: list[str] = []
    planned = [
        _move("blue hexagonalprism", 152, 184, "white bowl", Relation.BEHIND),
        _move("blue hexagonalprism", 218, 238, "white bowl", Relation.BEHIND),
        _move("purple triangularprism", 282, 306, "white bowl", Relation.INTO),
    ]
    out = merge_repeats(planned, notes)
    assert _steps(out) == [
        ("pick('blue hexagonalprism') place('white bowl','behind')", [152, 248]),
        ("pick('purple triangularprism') place('white bowl','into')", [282, 316]),
    ]
    first = out[0].event
    assert isinstance(first, Move) and (first.grasp, first.place, first.settle) == (152, 238, 248)
    assert len(notes) == 1 and "moved twice in a row" in notes[0]


def test_different_steps_or_another_object_between_stay_apart() -> None:
    hex_, bowl = "blue hexagonalprism", "white bowl"
    other_rel = [
        _move(hex_, 152, 184, bowl, Relation.BEHIND),
        _move(hex_, 218, 238, bowl, Relation.LEFT),
    ]
    assert len(merge_repeats(other_rel)) == 2
    between = [
        _move(hex_, 152, 184, bowl, Relation.BEHIND),
        _move("purple triangularprism", 190, 210, bowl, Relation.INTO),
        _move(hex_, 218, 238, bowl, Relation.BEHIND),
    ]
    assert len(merge_repeats(between)) == 3
