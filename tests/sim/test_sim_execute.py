"""The simulated Panda runs programs: ground truth matches the strict world, impossible and
unreachable steps end with ok false and a clear error, read-back sees stacks and containment."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from longvil.bench.dataset import load_task
from longvil.errors import DatasetError
from longvil.sim._pybullet import pb
from longvil.sim.execute import execute_program, ground_truth_program, read_program
from longvil.sim.readback import read_state
from longvil.sim.scene import build_scene
from tests.sim.support import BLOCKS, blocks_and_box_task, blocks_task, write_task


def test_ground_truth_program_runs_and_matches_the_strict_world(tmp_path: Path) -> None:
    task = blocks_task(tmp_path)
    res = execute_program(task, ground_truth_program(task))
    assert res.ok and res.matches_symbolic, (res.errors, res.differences)
    assert [s.action for s in res.steps] == BLOCKS["action_sequences"]
    objs = res.physical.objects
    assert objs["orange cube"].support == "on" and objs["orange cube"].ref == "red cylinder"
    cuboid, cylinder = objs["green cuboid"], objs["red cylinder"]
    assert cuboid.support == "table"
    # 'right' = +x at the strict world's relation distance (0.10 m), within a centimetre
    assert math.hypot(cuboid.position[0] - (cylinder.position[0] + 0.10),
                      cuboid.position[1] - cylinder.position[1]) < 0.01  # fmt: skip
    out = res.to_json()
    for key in ("ok", "matches_symbolic", "physical", "symbolic", "errors", "steps"):
        assert key in out
    assert out["symbolic"]["objects"]["orange cube"]["support"] == "on"
    assert res.sim_seconds > 0 and all(s.sim_seconds > 0 for s in res.steps)


IMPOSSIBLE = [
    # picking the bottom of a stack
    (
        "a=getpos('orange cube')\nmoveto(a)\npick()\nb=getpos('red cylinder','top')\nmoveto(b)\n"
        "place()\nc=getpos('red cylinder')\nmoveto(c)\npick()\n",
        "precondition",
        9,
        "is on top of it",
    ),
    ("p=getpos('red cylinder','left')\nmoveto(p)\nplace()\n", "precondition", 3, "holds nothing"),
    ("open()\n", "precondition", 1, "drawer"),
    ("p=getpos('golden banana')\nmoveto(p)\npick()\n", "unknown_object", 3, "golden banana"),
    ("import os\nos.system('true')\n", "program", 1, "not allowed"),
]


@pytest.mark.parametrize(("program", "kind", "line", "words"), IMPOSSIBLE)
def test_impossible_steps_end_with_ok_false_and_a_clear_error(
    tmp_path: Path, program: str, kind: str, line: int, words: str
) -> None:
    res = execute_program(blocks_task(tmp_path), program)
    assert not res.ok
    assert len(res.errors) == 1
    err = res.errors[0]
    assert err.kind == kind and err.line == line and words in err.message, err
    # nothing it did not do is reported: the blocks stand where the read-back finds them
    assert res.physical.objects["green cuboid"].support == "table"


def test_an_unreachable_placement_is_reported_not_faked(tmp_path: Path) -> None:
    data = json.loads(json.dumps(BLOCKS))
    # the cuboid far out on the right, near the camera: 'right' of it is beyond the arm's reach
    data["positions"]["green cuboid"] = {"x": 0.5, "y": -0.12, "z": 0.022}
    task = load_task(write_task(tmp_path, data))
    prog = "a=getpos('orange cube')\nmoveto(a)\npick()\nb=getpos('green cuboid','right')\nmoveto(b)\nplace()\n"
    res = execute_program(task, prog)
    assert not res.ok
    assert res.errors[0].kind == "unreachable" and res.errors[0].line == 5
    assert "cannot reach" in res.errors[0].message
    assert res.physical.held == "orange cube"
    assert not res.matches_symbolic


def test_read_back_of_a_stack_and_a_box(tmp_path: Path) -> None:
    task = blocks_and_box_task(tmp_path)
    client = pb.connect(pb.DIRECT)
    try:
        scene = build_scene(client, task)
        cyl = scene.bodies["red cylinder"]
        (x, y, _), _ = pb.getBasePositionAndOrientation(cyl, physicsClientId=client)
        quat = [0.0, 0.0, 0.0, 1.0]
        pb.resetBasePositionAndOrientation(
            scene.bodies["orange cube"], [x, y, 0.06 + 0.025 + 0.001], quat, physicsClientId=client
        )
        pb.resetBasePositionAndOrientation(
            scene.bodies["green cuboid"], [0.25, -0.6, 0.005 + 0.022 + 0.001], quat,
            physicsClientId=client,
        )  # fmt: skip
        for _ in range(240):
            pb.stepSimulation(physicsClientId=client)
        state = read_state(scene)
    finally:
        pb.disconnect(client)
    assert (state.objects["orange cube"].support, state.objects["orange cube"].ref) == (
        "on",
        "red cylinder",
    )
    assert (state.objects["green cuboid"].support, state.objects["green cuboid"].ref) == (
        "in",
        "blue box",
    )
    assert state.objects["red cylinder"].support == "table"
    ws = state.world_state()
    assert ws.supports["orange cube"].ref == "red cylinder"


def test_read_program_takes_result_json_or_a_program_file(tmp_path: Path) -> None:
    result = tmp_path / "Result.json"
    result.write_text(json.dumps({"code": BLOCKS["code"][:1]}), encoding="utf-8")
    assert "getpos('orange cube')" in read_program(result)
    plain = tmp_path / "p.py"
    plain.write_text("open()\n", encoding="utf-8")
    assert read_program(plain) == "open()\n"
    with pytest.raises(DatasetError, match="no such file"):
        read_program(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{", encoding="utf-8")
    with pytest.raises(DatasetError, match="not valid JSON"):
        read_program(bad)


def test_into_a_box_the_load_is_squared_and_let_go_of_over_the_rim(tmp_path: Path) -> None:
    """Into a container the fingers never reach in: the held object is turned square to the
    walls, let go of with its bottom over the rim, and drops in."""
    from longvil.domain import Relation
    from longvil.sim.readback import body_box
    from longvil.sim.robot import DROP_OVER_RIM, FINGER_TIP_BELOW_TCP, Robot, yaw_of

    task = blocks_and_box_task(tmp_path)
    client = pb.connect(pb.DIRECT)
    try:
        scene = build_scene(client, task)
        cuboid = scene.bodies["green cuboid"]
        pos, _ = pb.getBasePositionAndOrientation(cuboid, physicsClientId=client)
        turned = pb.getQuaternionFromEuler([0.0, 0.0, 0.5])
        pb.resetBasePositionAndOrientation(cuboid, pos, turned, physicsClientId=client)
        robot = Robot(scene, visual=False)
        robot.wait(60)
        robot.moveto(robot.getpos("green cuboid"))
        robot.pick()
        robot.moveto(robot.getpos("blue box", Relation.INTO))
        _, (_, _, rim) = body_box(scene, "blue box")
        (_, _, bottom), _ = body_box(scene, "green cuboid")
        assert bottom >= rim + DROP_OVER_RIM - 0.003
        assert robot.tool_pose()[2, 3] - FINGER_TIP_BELOW_TCP > rim
        robot.place()
        robot.retreat()
        robot.wait(120)
        sup = robot.supports()
        yaw = yaw_of(robot.object_pose("green cuboid")[:3, :3])
    finally:
        pb.disconnect(client)
    assert sup["green cuboid"] == ("in", "blue box")
    quarter = math.pi / 2
    assert abs(yaw - round(yaw / quarter) * quarter) < math.radians(6)
    assert not [t for t in robot.touches if t.other == "blue box" and t.force > 1.0]


def test_what_is_picked_out_again_is_let_go_of_low_inside_the_box(tmp_path: Path) -> None:
    """An object the program takes out of the box again is let go of as low as fingers and hand
    clear the walls (the hand reaches in for it later), not dropped over the rim."""
    from longvil.domain import Relation
    from longvil.sim.readback import body_box
    from longvil.sim.robot import Robot

    task = blocks_and_box_task(tmp_path)
    client = pb.connect(pb.DIRECT)
    try:
        scene = build_scene(client, task)
        robot = Robot(scene, visual=False)
        robot.wait(60)
        robot.moveto(robot.getpos("orange cube"))
        robot.pick()
        robot.repick = True
        robot.picked_later = {"orange cube"}
        robot.moveto(robot.getpos("blue box", Relation.INTO))
        _, (_, _, rim) = body_box(scene, "blue box")
        (_, _, bottom), _ = body_box(scene, "orange cube")
        assert (
            bottom < rim - 0.01
        )  # inside the box, not over its rim (a drop lets go at rim + 15 mm)
        robot.place()
        robot.retreat()
        robot.wait(120)
        sup = robot.supports()
    finally:
        pb.disconnect(client)
    assert sup["orange cube"] == ("in", "blue box")
    assert not [t for t in robot.touches if t.other == "blue box" and t.force > 8.0]
