"""The simulated Panda's own bookkeeping, below the verbs: light contacts are logged, not fatal."""

from __future__ import annotations

from pathlib import Path

from longvil.sim._pybullet import pb
from longvil.sim.panda import Panda, Touch
from longvil.sim.panda.arm import COLLISION_FORCE
from longvil.sim.scene import build_scene
from tests.sim.support import blocks_task


def test_a_light_contact_with_the_hand_is_logged_as_a_touch(tmp_path: Path) -> None:
    """A block set down against a finger's outer face brushes the hand: a :class:`Touch` in
    ``touches`` (one per step label, the strongest force kept), not a collision."""
    client = pb.connect(pb.DIRECT)
    try:
        robot = Panda(build_scene(client, blocks_task(tmp_path)), visual=False)
        cube = robot.scene.bodies["orange cube"]
        lo, hi = pb.getAABB(robot.body, 10, physicsClientId=client)  # a finger
        clo, chi = pb.getAABB(cube, -1, physicsClientId=client)
        beside = ((lo[0] + hi[0]) / 2, hi[1] + (chi[1] - clo[1]) / 2, lo[2] + (chi[2] - clo[2]) / 2)
        pb.resetBasePositionAndOrientation(cube, beside, (0, 0, 0, 1), physicsClientId=client)
        robot.wait(20)
    finally:
        pb.disconnect(client)
    assert robot.touches, "no touch logged"
    assert all(isinstance(t, Touch) for t in robot.touches)
    assert {(t.step, t.other) for t in robot.touches} == {("start", "orange cube")}
    assert len(robot.touches) == 1 and robot.touches[0].force < COLLISION_FORCE
    assert robot.touches[0].to_json()["other"] == "orange cube"
