"""The physical world: what the strict world allows but a real table does not."""

from __future__ import annotations

import pytest

from longvil.domain import Action, Relation
from longvil.errors import PreconditionError
from longvil.sim.catalog import (
    MAX_STACK,
    SPECS,
    WORKSPACE,
    rect_within_reach,
    spec_of,
    within_reach,
)
from longvil.sim.meshes import Mesh
from longvil.sim.physical import Implausible, PhysicalWorld, finger_slot
from longvil.sim.shapes import body_model, drawer_model
from longvil.world.strict import StrictWorld


def _world(positions: dict[str, tuple[float, float]], drawer_open: bool = False) -> PhysicalWorld:
    return PhysicalWorld(list(positions), positions, drawer_open)


def test_fixtures_are_not_picked() -> None:
    w = _world({"white bowl": (0.2, -0.5), "orange cube": (0.0, -0.5)})
    with pytest.raises(Implausible, match="fixture"):
        w.apply(Action.pick("white bowl"))
    StrictWorld(["white bowl"], {"white bowl": (0.2, -0.5)}).apply(Action.pick("white bowl"))


def test_occupied_target_is_refused() -> None:
    w = _world({"orange cube": (0.0, -0.5), "red cylinder": (-0.1, -0.5), "tomato": (0.2, -0.5)})
    w.apply(Action.pick("tomato"))
    with pytest.raises(Implausible, match="taken by the red cylinder"):
        w.apply(Action.place("orange cube", Relation.LEFT))
    assert w.held == "tomato"  # nothing changed
    w.apply(Action.place("orange cube", Relation.FRONT))
    assert w.pos["tomato"][:2] == pytest.approx((0.0, -0.4))


def test_target_off_the_workspace_is_refused() -> None:
    x0, _, _, _ = WORKSPACE
    w = _world({"orange cube": (x0 + 0.05, -0.5), "tomato": (0.0, -0.5)})
    w.apply(Action.pick("tomato"))
    with pytest.raises(Implausible, match="off the workspace"):
        w.apply(Action.place("orange cube", Relation.LEFT))


def test_stacks_need_flat_tops_and_stay_short() -> None:
    w = _world(
        {
            "purple triangularprism": (0.0, -0.5),
            "orange cube": (0.15, -0.5),
            "green cuboid": (-0.15, -0.5),
            "red cylinder": (0.15, -0.35),
            "blue hexagonalprism": (-0.15, -0.35),
        }
    )
    w.apply(Action.pick("orange cube"))
    with pytest.raises(Implausible, match="nothing stays on top of the purple"):
        w.apply(Action.place("purple triangularprism", Relation.TOP))
    w.apply(Action.place("green cuboid", Relation.TOP))
    w.apply(Action.pick("red cylinder"))
    w.apply(Action.place("green cuboid", Relation.TOP))  # lands on the cube: the stack's top
    assert w.strict.supports["red cylinder"].ref == "orange cube"
    cube_top = w.pos["orange cube"][2] + SPECS["orange cube"].half[2]
    assert w.pos["red cylinder"][2] == pytest.approx(cube_top + SPECS["red cylinder"].half[2])
    assert len(w.support_chain("red cylinder")) == MAX_STACK
    w.apply(Action.pick("blue hexagonalprism"))
    with pytest.raises(Implausible, match="topple"):
        w.apply(Action.place("green cuboid", Relation.TOP))


def test_containers_must_be_big_enough() -> None:
    w = _world({"white bowl": (0.25, -0.5), "blue box": (-0.25, -0.5), "banana": (0.0, -0.5),
                "tomato": (0.0, -0.3), "chili": (-0.2, -0.3), "orange cube": (0.0, -0.65)})  # fmt: skip
    w.apply(Action.pick("banana"))
    with pytest.raises(Implausible, match="no room"):
        w.apply(Action.place("white bowl", Relation.INTO))  # a 12 cm banana in an 11 cm bowl
    w.apply(Action.place("blue box", Relation.INTO))
    for obj in ("tomato", "orange cube"):
        w.apply(Action.pick(obj))
        w.apply(Action.place("blue box", Relation.INTO))
    w.apply(Action.pick("chili"))
    with pytest.raises(Implausible, match="no room"):
        w.apply(Action.place("blue box", Relation.INTO))
    w.apply(Action.place("white bowl", Relation.INTO))
    # What is inside sits inside its container, apart.
    inside = [w.spot[o] for o in ("banana", "tomato", "orange cube")]
    assert len(set(inside)) == 3
    for o in ("banana", "tomato", "orange cube"):
        x, y, z = w.pos[o]
        assert abs(x - -0.25) + SPECS[o].half[0] <= 0.0631
        assert abs(y - -0.5) + SPECS[o].half[1] <= 0.0631
        assert z - SPECS[o].half[2] == pytest.approx(SPECS["blue box"].interior.floor_z + 0.035)  # type: ignore[union-attr]


def test_drawer_contents_ride_with_the_tray() -> None:
    w = _world({"drawer": (0.25, -0.65), "orange cube": (0.0, -0.5), "red cylinder": (-0.1, -0.3)})
    with pytest.raises(PreconditionError):
        w.apply(Action.pick("drawer"))
    w.apply(Action.open())
    w.apply(Action.pick("red cylinder"))
    with pytest.raises(Implausible, match="too tall"):
        w.apply(Action.place("drawer", Relation.INTO))  # the drawer would not close over it
    w.apply(Action.place("orange cube", Relation.BEHIND))
    w.apply(Action.pick("orange cube"))
    w.apply(Action.place("drawer", Relation.INTO))
    y_open = w.pos["orange cube"][1]
    effect = w.apply(Action.close())
    assert effect.riders == ("orange cube",)
    travel = SPECS["drawer"].drawer.travel  # type: ignore[union-attr]
    assert w.pos["orange cube"][1] == pytest.approx(y_open - travel)
    with pytest.raises(PreconditionError, match="closed"):
        w.apply(Action.pick("orange cube"))


def test_targets_out_of_the_arms_reach_are_refused() -> None:
    # The base stands at (0, -0.95): a spot 0.2 m in front of it is too near, a front corner
    # 0.86 m away too far.
    assert within_reach(0.0, -0.5) and not within_reach(0.0, -0.75)
    assert not within_reach(0.34, -0.16)
    w = _world({"orange cube": (0.0, -0.6), "tomato": (0.2, -0.4), "red cylinder": (0.3, -0.3)})
    w.apply(Action.pick("tomato"))
    with pytest.raises(Implausible, match="out of the arm's reach"):
        w.apply(Action.place("orange cube", Relation.BEHIND))  # (0, -0.7): 0.25 m from the base
    with pytest.raises(Implausible, match="out of the arm's reach"):
        w.apply(Action.place("red cylinder", Relation.FRONT))  # (0.3, -0.2): 0.81 m away
    w.apply(Action.place("orange cube", Relation.FRONT))
    assert rect_within_reach((-0.1, -0.5, 0.1, -0.3))
    assert not rect_within_reach((-0.1, -0.7, 0.1, -0.5))


def test_taking_things_out_of_containers_needs_the_hand_over_the_rim() -> None:
    # A chili lying in the 7 cm deep box sits too low for the 21 cm hand to pass over the rim;
    # a tomato stands tall enough.
    for obj, ok in (("chili", False), ("tomato", True)):
        w = _world({"blue box": (0.25, -0.5), obj: (0.0, -0.5)})
        w.apply(Action.pick(obj))
        w.apply(Action.place("blue box", Relation.INTO))
        if ok:
            assert w.check(Action.pick(obj)) is None
            assert w.reach_in("blue box", obj) is None
        else:
            with pytest.raises(Implausible, match="cannot reach that low into the blue box"):
                w.apply(Action.pick(obj))
    # In a bowl (its rim 5 cm high) the fingers reach the chili.
    w = _world({"white bowl": (0.25, -0.5), "chili": (0.0, -0.5)})
    w.apply(Action.pick("chili"))
    w.apply(Action.place("white bowl", Relation.INTO))
    assert w.check(Action.pick("chili")) is None


def test_taking_things_out_of_containers_needs_room_for_the_fingers() -> None:
    # Alone in the box, or beside a corn, a 5 cm cube leaves room for both fingers; with a corn
    # and a tomato beside it (they fit, by footprint), no arrangement leaves 2.9 cm on both of
    # its sides.  A banana (5.2 cm wide) does not leave them room even alone in the bowl.
    assert finger_slot("blue box", "orange cube", (), True)
    assert finger_slot("blue box", "orange cube", ("corn",), True)
    assert not finger_slot("blue box", "orange cube", ("corn", "tomato"), True)
    assert not finger_slot("blue box", "orange cube", ("corn", "tomato"), False)
    assert not finger_slot("white bowl", "banana", (), True)


def test_one_of_several_things_in_a_container_is_not_taken_out() -> None:
    # Dropped in over the rim, contents settle where they will: the sampler does not ask the
    # gripper to find room between them.
    w = _world({"blue box": (0.25, -0.5), "orange cube": (0.0, -0.5), "corn": (-0.1, -0.35)})
    w.apply(Action.pick("orange cube"))
    w.apply(Action.place("blue box", Relation.INTO))
    assert w.check(Action.pick("orange cube")) is None
    w.apply(Action.pick("corn"))
    w.apply(Action.place("blue box", Relation.INTO))
    assert w.check(Action.pick("orange cube")) == (
        "pick('orange cube'): the orange cube shares the blue box with the corn"
    )
    assert w.check(Action.pick("corn")) is not None


def test_strict_errors_come_first() -> None:
    w = _world({"orange cube": (0.0, -0.5)})
    with pytest.raises(PreconditionError, match="holds nothing"):
        w.apply(Action.place("orange cube", Relation.LEFT))
    assert w.check(Action.open()) is not None


def _bounds(mesh: Mesh) -> tuple[list[float], list[float]]:
    lo, hi = mesh.bounds()
    return list(lo), list(hi)


@pytest.mark.parametrize("name", [n for n, s in SPECS.items() if s.drawer is None])
def test_meshes_match_catalog_sizes(name: str) -> None:
    spec = spec_of(name)
    model = body_model(spec)
    lo, hi = _bounds(model.visual)
    for axis in range(3):
        assert hi[axis] <= spec.half[axis] + 0.004, (name, axis)
        assert lo[axis] >= -spec.half[axis] - 0.004, (name, axis)
        assert hi[axis] - lo[axis] >= 1.4 * spec.half[axis], (name, axis)  # not a sliver
    assert model.visual.n_triangles > 0
    assert max(model.visual.indices) < len(model.visual.vertices)


def test_drawer_model_fits_its_carcass() -> None:
    geom = SPECS["drawer"].drawer
    assert geom is not None
    model = drawer_model(geom)
    lo, hi = _bounds(model.carcass)
    assert hi == pytest.approx(list(geom.carcass_half), abs=1e-6)
    assert lo == pytest.approx([-v for v in geom.carcass_half], abs=1e-6)
