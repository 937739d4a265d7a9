"""The PyBullet scene: bodies of catalog size, containers that contain, a working drawer."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from longvil.bench.dataset import load_task
from longvil.errors import ConfigError
from longvil.sim._pybullet import pb
from longvil.sim.catalog import SPECS
from longvil.sim.scene import build_scene
from tests.conftest import FIXTURES, SAMPLE_ID


@pytest.fixture
def client() -> Iterator[int]:
    c = pb.connect(pb.DIRECT)
    yield c
    pb.disconnect(c)


def _grid() -> dict[str, tuple[float, float]]:
    xs = [-0.3, -0.15, 0.0, 0.15, 0.3]
    return {n: (xs[i % 5], -0.25 - 0.2 * (i // 5)) for i, n in enumerate(SPECS)}


def _settle(client: int, steps: int = 240) -> None:
    for _ in range(steps):
        pb.stepSimulation(physicsClientId=client)


def test_every_catalog_object_has_its_size(client: int) -> None:
    scene = build_scene(client, _grid())
    assert set(scene.bodies) == set(SPECS)
    for name, body in scene.bodies.items():
        spec = SPECS[name]
        lo, hi = pb.getAABB(body, -1, physicsClientId=client)
        size = [b - a for a, b in zip(lo, hi, strict=True)]
        if spec.drawer is None:
            for axis in range(3):
                # Collision margins make the AABB a little larger; leaves and stems do not collide.
                assert size[axis] <= 2 * spec.half[axis] + 0.012, (name, axis)
                assert size[axis] >= 0.8 * 2 * spec.half[axis], (name, axis)
            z = scene.pose(name)[0][2]
            assert z == pytest.approx(spec.rest_z)
        mass = pb.getDynamicsInfo(body, -1, physicsClientId=client)[0]
        assert (mass > 0) == (spec.drawer is None), name


def test_scene_from_a_published_task(client: int) -> None:
    task = load_task(FIXTURES / f"{SAMPLE_ID}.json")
    scene = build_scene(client, task)
    for name, p in task.positions.items():
        (x, y, _), _ = scene.pose(name)
        assert (x, y) == pytest.approx((p.x, p.y))
    with pytest.raises(ConfigError, match="catalog"):
        build_scene(client, {"glass slipper": (0.0, -0.5)})


def test_objects_rest_still_on_the_table(client: int) -> None:
    scene = build_scene(client, {n: p for n, p in _grid().items() if SPECS[n].movable})
    before = {n: scene.pose(n)[0] for n in scene.bodies}
    _settle(client)
    for n, (x, y, z) in before.items():
        (x1, y1, z1), _ = scene.pose(n)
        assert abs(x1 - x) < 0.01 and abs(y1 - y) < 0.01 and abs(z1 - z) < 0.01, n


@pytest.mark.parametrize("container", ["white bowl", "blue box"])
def test_containers_really_contain(client: int, container: str) -> None:
    scene = build_scene(client, {container: (0.0, -0.5), "orange cube": (0.3, -0.3)})
    cube = scene.bodies["orange cube"]
    # Drop the cube in from above, off centre: it must come to rest inside, on the floor.
    pb.resetBasePositionAndOrientation(
        cube, [0.012, -0.49, 0.15], [0, 0, 0, 1], physicsClientId=client
    )
    _settle(client, 480)
    (x, y, z), _ = scene.pose("orange cube")
    interior = SPECS[container].interior
    assert interior is not None
    assert abs(x) < interior.hx and abs(y + 0.5) < interior.hy
    floor = SPECS[container].rest_z + interior.floor_z
    assert z == pytest.approx(floor + 0.025, abs=0.012)
    # Pushed sideways, it is stopped by the wall.
    pb.resetBaseVelocity(cube, [0.6, 0.0, 0.0], [0, 0, 0], physicsClientId=client)
    _settle(client, 240)
    (x, _, z), _ = scene.pose("orange cube")
    assert abs(x) < interior.hx + 0.01 and z < SPECS[container].height


def test_a_stack_stands(client: int) -> None:
    scene = build_scene(client, {"green cuboid": (0.0, -0.5), "orange cube": (0.2, -0.5)})
    top = SPECS["green cuboid"].height + SPECS["orange cube"].half[2]
    scene.set_pose("orange cube", (0.0, -0.5, top + 0.001))
    _settle(client)
    (x, y, z), _ = scene.pose("orange cube")
    assert (x, y, z) == pytest.approx((0.0, -0.5, top), abs=0.01)


def test_the_drawer_slides_by_its_handle(client: int) -> None:
    scene = build_scene(client, {"drawer": (0.2, -0.62)}, drawer_open=False)
    geom = SPECS["drawer"].drawer
    assert geom is not None
    d = scene.drawers["drawer"]
    assert pb.getJointInfo(d.body, d.joint, physicsClientId=client)[2] == pb.JOINT_PRISMATIC
    closed = scene.handle_position("drawer")
    assert closed == pytest.approx((0.2 + geom.handle_offset[0], -0.62 + geom.handle_offset[1],
                                    SPECS["drawer"].rest_z + geom.handle_offset[2]), abs=1e-6)  # fmt: skip
    scene.set_drawer("drawer", 1.0)  # clamped to the travel
    assert scene.drawer_extension("drawer") == pytest.approx(geom.travel)
    opened = scene.handle_position("drawer")
    assert opened[1] - closed[1] == pytest.approx(geom.travel)


def test_the_tray_carries_its_contents_under_physics(client: int) -> None:
    """A robot closing the drawer by its joint moves what lies in the tray (physics-valid)."""
    scene = build_scene(
        client, {"drawer": (0.2, -0.62), "orange cube": (0.0, -0.3)}, drawer_open=True
    )
    geom = SPECS["drawer"].drawer
    assert geom is not None
    interior = geom.interior
    x = 0.2 + interior.cx
    y = -0.62 + interior.cy + geom.travel
    z = SPECS["drawer"].rest_z + interior.floor_z + 0.025 + 0.002
    scene.set_pose("orange cube", (x, y, z))
    _settle(client, 120)
    (_, y0, _), _ = scene.pose("orange cube")
    d = scene.drawers["drawer"]
    pb.setJointMotorControl2(d.body, d.joint, pb.VELOCITY_CONTROL, targetVelocity=-0.08, force=40,
                             physicsClientId=client)  # fmt: skip
    _settle(client, 600)
    assert scene.drawer_extension("drawer") < 0.01
    (_, y1, z1), _ = scene.pose("orange cube")
    assert y0 - y1 == pytest.approx(geom.travel, abs=0.02)
    assert z1 < SPECS["drawer"].height  # inside the carcass, not on top of it
