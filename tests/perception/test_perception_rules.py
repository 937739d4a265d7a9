"""Regression tests for the rules that keep the vision backend honest on rendered level-3
videos (seed 777 of ``longvil synth``, which none of the rules was tuned on before it failed):
a drawer-coloured object in front of the drawer is not its tray, an object that vanished just
behind the box was put behind it, and near ties on distance go to the reference the offset
runs along."""

from __future__ import annotations

from pathlib import Path

from longvil.domain import Relation
from longvil.perception.analysis import analyse
from longvil.perception.events import Move
from longvil.perception.relations import Candidate, _better_aligned
from longvil.video.io import open_video
from tests.conftest import FIXTURES

SYNTH = FIXTURES / "synthetic"
OBJECTS = ("tomato", "chili", "blue box", "drawer", "carrot", "eggplant")


def _analyse(video: Path) -> object:
    with open_video(video) as r:
        return analyse(str(video), r, OBJECTS, progress=False)


def test_an_orange_object_in_front_of_the_drawer_is_not_its_tray() -> None:
    """Complex light makes the carrot in front of the (never touched) drawer read as drawer
    colour; only drawer colour joined to the carcass is the tray, so no open/close is seen.
    (Frames 0-299 of level3_18_tabletopcleanup_1, complex: the carrot goes into the box.)"""
    a = _analyse(SYNTH / "drawer_untouched_complex.mp4")
    assert a.tracking.drawer_events == []  # type: ignore[attr-defined]
    steps = [str(x) for p in a.planned if p.step for x in p.step.atomic()]  # type: ignore[attr-defined]
    assert steps[:2] == ["pick('carrot')", "place('blue box','into')"]


def test_an_object_gone_just_behind_the_box_was_put_behind_it() -> None:
    """The carrot put 10 cm behind the box (its last action) is hidden by the box's far wall:
    where the hand let go of it — at the box's top edge, not over its inside — says behind."""
    a = _analyse(SYNTH / "behind_the_box_clean.mp4")
    last = a.planned[-1]  # type: ignore[attr-defined]
    assert isinstance(last.event, Move) and last.event.dst is None
    assert last.event.hidden_relation == "behind"
    assert [str(x) for x in last.step.atomic()] == ["pick('carrot')", "place('blue box','behind')"]


def test_a_near_tie_goes_to_the_reference_the_offset_runs_along() -> None:
    # 0.164 m diagonally from the box, 0.166 m almost straight right of the corn
    box = Candidate.between("blue box", (0.114, -0.119), (0.0, 0.0))
    corn = Candidate.between("corn", (0.149, 0.073), (0.0, 0.0))
    assert box.distance_m < corn.distance_m
    chosen = _better_aligned([box, corn])
    assert chosen is corn and chosen.relation is Relation.RIGHT
    # a clear winner on distance, or a rival no better aligned, keeps the nearest
    far = Candidate.between("corn", (0.25, 0.0), (0.0, 0.0))
    assert _better_aligned([box, far]) is None
    same = Candidate.between("corn", (0.12, -0.121), (0.0, 0.0))
    assert _better_aligned([box, same]) is None


def test_nothing_moves_from_under_another_object() -> None:
    """A block with something on top "moves" just as the top one is taken off: it was covered
    and uncovered, not moved; a block whose top stays put while it moves is a real move (the
    top judgement was wrong) and is kept."""
    from longvil.perception.analysis import _uncovered
    from longvil.perception.relations import World

    world = World.start(["green cuboid", "red cylinder", "orange cube"])
    world.place("red cylinder", Relation.TOP, "green cuboid")
    base = Move("green cuboid", 574, 574, 890, 930, None, None)
    taken_off = Move("red cylinder", 924, 924, 952, 996, None, None)
    assert _uncovered(base, [base, taken_off], world, fps=30.0)
    much_later = Move("red cylinder", 1400, 1400, 1450, 1500, None, None)
    assert not _uncovered(base, [base, much_later], world, fps=30.0)
    alone = Move("orange cube", 574, 574, 890, 930, None, None)
    assert not _uncovered(alone, [alone, taken_off], world, fps=30.0)
