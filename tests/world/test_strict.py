from __future__ import annotations

import pytest

from longvil.domain import Action, Relation
from longvil.errors import PreconditionError
from longvil.world.strict import StrictWorld, state_differences

OBJS = ["red cylinder", "green cuboid", "blue box", "white bowl", "drawer", "tomato"]
POS = {
    "red cylinder": (0.0, -0.5),
    "green cuboid": (0.2, -0.5),
    "blue box": (-0.2, -0.3),
    "white bowl": (0.25, -0.25),
    "drawer": (-0.1, -0.7),
    "tomato": (0.1, -0.3),
}


def world(drawer_open: bool = False) -> StrictWorld:
    return StrictWorld(OBJS, POS, drawer_open=drawer_open)


@pytest.mark.parametrize(
    "rel, dx, dy",
    [
        (Relation.LEFT, -0.1, 0),
        (Relation.RIGHT, 0.1, 0),
        (Relation.FRONT, 0, 0.1),
        (Relation.BEHIND, 0, -0.1),
    ],
)
def test_relational_place_is_ten_cm_along_axis(rel: Relation, dx: float, dy: float) -> None:
    w = world()
    w.run([Action.pick("green cuboid"), Action.place("red cylinder", rel)])
    s = w.state().supports["green cuboid"]
    assert s.kind == "table"
    assert (s.x, s.y) == pytest.approx((0.0 + dx, -0.5 + dy))


def test_top_lands_on_top_of_the_stack() -> None:
    w = world()
    w.run(
        [
            Action.pick("green cuboid"),
            Action.place("red cylinder", "top"),
            Action.pick("tomato"),
            Action.place("red cylinder", "top"),
        ]
    )
    sup = w.state().supports
    assert sup["green cuboid"].ref == "red cylinder" and sup["tomato"].ref == "green cuboid"


def test_relation_to_a_stacked_object_uses_its_table_position() -> None:
    w = world()
    w.run(
        [
            Action.pick("green cuboid"),
            Action.place("red cylinder", "top"),
            Action.pick("tomato"),
            Action.place("green cuboid", "left"),
        ]
    )
    t = w.state().supports["tomato"]
    assert (t.kind, t.x, t.y) == ("table", pytest.approx(-0.1), pytest.approx(-0.5))


@pytest.mark.parametrize(
    "actions, reason",
    [
        ([Action.pick("red cylinder"), Action.pick("tomato")], "already holds"),
        ([Action.place("tomato", "left")], "holds nothing"),
        ([Action.pick("unicorn")], "unknown object"),
        ([Action.pick("drawer")], "cannot be picked"),
        ([Action.pick("tomato"), Action.place("tomato", "top")], "relative to itself"),
        ([Action.pick("tomato"), Action.place("red cylinder", "into")], "not a container"),
        ([Action.pick("tomato"), Action.place("drawer", "into")], "closed"),
        ([Action.close()], "already closed"),
        (
            [
                Action.pick("tomato"),
                Action.place("red cylinder", "top"),
                Action.pick("red cylinder"),
            ],
            "on top of it",
        ),
        (
            [
                Action.open(),
                Action.pick("tomato"),
                Action.place("drawer", "into"),
                Action.close(),
                Action.pick("tomato"),
            ],
            "inside the closed drawer",
        ),
        (
            [
                Action.pick("tomato"),
                Action.place("blue box", "into"),
                Action.pick("blue box"),
                Action.place("tomato", "left"),
            ],
            "carried by",
        ),
    ],
)
def test_preconditions(actions: list[Action], reason: str) -> None:
    w = world()
    with pytest.raises(PreconditionError) as info:
        w.run(actions)
    assert reason in str(info.value)
    assert info.value.index == len(actions) - 1


def test_container_carries_its_contents() -> None:
    w = world()
    w.run(
        [
            Action.pick("tomato"),
            Action.place("white bowl", "into"),
            Action.pick("white bowl"),
            Action.place("red cylinder", "front"),
        ]
    )
    s = w.state()
    assert s.supports["tomato"].ref == "white bowl"
    assert (s.supports["white bowl"].x, s.supports["white bowl"].y) == pytest.approx((0.0, -0.4))


def test_no_drawer_in_scene() -> None:
    w = StrictWorld(["tomato"], {"tomato": (0, 0)})
    with pytest.raises(PreconditionError, match="no drawer"):
        w.apply(Action.open())


def test_state_differences_tolerance_and_holding() -> None:
    a, b = world(), world()
    a.run([Action.pick("tomato"), Action.place("red cylinder", "left")])
    b.run([Action.pick("tomato"), Action.place("red cylinder", "left")])
    assert state_differences(a.state(), b.state()) == []
    c = world()
    c.run([Action.pick("tomato"), Action.place("red cylinder", "behind")])
    assert state_differences(c.state(), a.state())  # 0.14 m apart
    d = world()
    d.apply(Action.pick("tomato"))
    assert any("still held" in x for x in state_differences(d.state(), world().state()))
