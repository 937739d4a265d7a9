"""The simulated Panda's ``open()`` / ``close()``: grasp the drawer's handle (fingers on its two
ends, the hand tilted away from the carcass), constrain it to the hand, move the tool along the
drawer's joint axis (+y out, −y in) by the tray's travel, let go and back off."""

from __future__ import annotations

import numpy as np

from longvil.robot import RobotFailure
from longvil.sim._pybullet import pb
from longvil.sim.kinematics import transform
from longvil.sim.panda.arm import FINGER_MAX, HAND_LINK, Arm
from longvil.sim.panda.geometry import Vec3, down_rotation, matrix_of
from longvil.sim.panda.grasping import close_on
from longvil.sim.panda.motion import SPEED_DRAWER, goal_choice, move_tool, retreat, travel

#: Handle grasp: hand tilted away from the carcass about the finger axis (world x).
HANDLE_TILT = 0.35
HANDLE_OFFSET: Vec3 = (0.0, 0.008, 0.004)
DRAWER_TOLERANCE = 0.015  # m: how close to fully open / closed the tray must end


def the_drawer(arm: Arm) -> str:
    """The scene's drawer (the first, if there were several)."""
    if not arm.scene.drawers:
        raise RobotFailure("no_target", "there is no drawer in the scene")
    return next(iter(arm.scene.drawers))


def operate(arm: Arm, to_open: bool, label: str | None = None) -> None:
    """``open()`` / ``close()``: pull or push the tray by its handle along the joint axis."""
    name = the_drawer(arm)
    d = arm.scene.drawers[name]
    verb = "open" if to_open else "close"
    label = label or f"{verb}()"
    arm.step_label = label
    if arm.held is not None:
        raise RobotFailure("not_held", f"{label}: the gripper holds the {arm.held.obj}")
    goal_ext = d.travel if to_open else 0.0
    ext = arm.scene.drawer_extension(name)
    handle = np.asarray(arm.scene.handle_position(name), dtype=np.float64)
    rot = down_rotation((1.0, 0.0, 0.0), HANDLE_TILT)
    # the hand must lean away from the carcass (+y), so the approach axis points to −y
    if rot[1, 2] > 0:
        rot = down_rotation((1.0, 0.0, 0.0), -HANDLE_TILT)
    orn = pb.getBasePositionAndOrientation(d.body, physicsClientId=arm.client)[1]
    slide = matrix_of(orn)[:, 1] * (goal_ext - ext)
    grasp = goal_choice(arm, transform(rot, handle + np.asarray(HANDLE_OFFSET)), label, ahead=slide)
    parts: set[tuple[int, int | None]] = {(d.body, d.handle_link), (d.body, d.tray_link)}
    travel(arm, grasp, f"{label} (reach the handle)", FINGER_MAX, parts)
    arm.allowed = set(parts)
    try:
        close_on(arm, d.body, d.handle_link, f"the {name}'s handle", label)
    finally:
        arm.allowed = set()
    hand = arm.link_com(arm.body, HAND_LINK)
    cid = arm.fix(HAND_LINK, hand, d.body, d.handle_link, arm.link_com(d.body, d.handle_link))
    riders = riding(arm, name)
    arm.allowed = parts | {(arm.scene.bodies[r], None) for r in riders}
    try:
        start = arm.tool_pose()
        goal = start.copy()
        orn = pb.getBasePositionAndOrientation(d.body, physicsClientId=arm.client)[1]
        axis = matrix_of(orn)[:, 1]
        goal[:3, 3] = start[:3, 3] + axis * (goal_ext - ext)
        move_tool(arm, goal, SPEED_DRAWER, f"{label} (slide)")
    finally:
        pb.removeConstraint(cid, physicsClientId=arm.client)
    try:
        now = arm.fingers()
        arm.finger_target = [min(now[0] + 0.01, FINGER_MAX), min(now[1] + 0.01, FINGER_MAX)]
        arm.wait(30)
    finally:
        arm.allowed = set()
    arm.at = None
    arm.released = set(parts)
    retreat(arm, f"{label} (let go)")
    final = arm.scene.drawer_extension(name)
    if abs(final - goal_ext) > DRAWER_TOLERANCE:
        raise RobotFailure(
            "drawer",
            f"{label}: the tray ended {final:.3f} m out (wanted {goal_ext:.3f} m)",
        )


def riding(arm: Arm, drawer: str) -> list[str]:
    """The objects inside ``drawer`` (they slide with its tray)."""
    sup = arm.supports()
    return [o for o, (k, ref) in sup.items() if k == "in" and ref == drawer]
