"""How the simulated Panda grasps: where its fingers go on an object (planning, nothing moves)
and closing them until both touch.

Fingers go across the object's narrow side (or its other side, when that fits the gripper too);
the hand level, else tilted about its across axis, else with the finger axis turned a little;
fingers and hand clear of everything around (:mod:`longvil.sim.grasp`).  Only when **both**
fingers touch the object does :meth:`~longvil.sim.panda.robot.Panda.pick` create the fixed
constraint that holds it (PyBullet friction grasps slip).
"""

from __future__ import annotations

import math

import numpy as np

from longvil.robot import RobotFailure
from longvil.sim._pybullet import pb
from longvil.sim.grasp import Rect, finger_sides, fingers_clear, gripper_clear
from longvil.sim.kinematics import Mat, axis_angle_matrix, transform
from longvil.sim.panda.arm import FINGER_JOINTS, FINGER_MAX, FINGER_TIP_BELOW_TCP, GRIP_FORCE, Arm
from longvil.sim.panda.geometry import down_rotation
from longvil.sim.panda.surroundings import obstacles_of

GRASP_GAP = 0.011  # m between each open finger and the object before closing (at most)
GRASP_MIN_GAP = 0.002  # m: the narrowest approach gap tried where neighbours are close
#: m: where a neighbour limits the approach gap, the fingers open this much less than the
#: widest gap that clears it (the finger hulls and the object's pose are known to a mm or so)
GRASP_SLACK = 0.002
GRASP_DEPTH = 0.016  # m from the object's top down to the tool point (preferred)
GRASP_MIN_DEPTH = 0.008  # m: a grasp may move up to this close to the top to clear neighbours
GRASP_FLOOR = 0.010  # m: the tool point stays this far above what the object stands on
#: tilts (rad) of the hand about its across axis tried for a grasp, level first
GRASP_TILTS = (0.0, 0.1, -0.1, 0.2, -0.2, 0.3, -0.3, 0.4, -0.4)
#: turns (rad) of the finger axis away from across the object, tried after the tilts; the pads
#: then close on the object's sides at an angle (its width along the turned axis must fit)
GRASP_YAWS = (0.0, 0.3, -0.3, 0.55, -0.55)
CLOSE_STEPS = 240  # most steps to close the gripper


def grasp_search(
    half: tuple[float, float],
    half_across: float,
    centre: tuple[float, float],
    rot: Mat,
    lo_z: float,
    hi_z: float,
    obstacles: list[tuple[Rect, float]],
) -> tuple[Mat, float] | None:
    """The lowest grasp with the widest approach gap at hand orientation ``rot`` whose
    fingers and hand clear everything around; ``None`` when none does.  ``half``: the
    object's footprint (world axes), ``half_across``: its half extent along the fingers."""
    max_gap = min(GRASP_GAP, FINGER_MAX - half_across)
    if max_gap < GRASP_MIN_GAP:
        return None
    axis = rot[:3, 1]
    aligned = min(abs(axis[0]), abs(axis[1])) < math.sin(0.1)
    # walls along an axis-aligned finger axis are checked exactly; else by the finger points
    sides = (
        finger_sides(centre, half, abs(axis[1]) >= abs(axis[0]), obstacles) if aligned else ([], [])
    )
    z0 = max(hi_z - GRASP_DEPTH, lo_z + GRASP_FLOOR)
    z_top = max(z0, hi_z - GRASP_MIN_DEPTH)
    gaps = [float(g) for g in np.arange(max_gap, GRASP_MIN_GAP - 1e-9, -0.001)]
    for min_gap in (min(0.005, max_gap), GRASP_MIN_GAP):
        for z in np.arange(z0, z_top + 1e-9, 0.002):
            tool = transform(rot, (centre[0], centre[1], float(z)))
            tip = float(z) - FINGER_TIP_BELOW_TCP
            for gap in gaps:
                if gap < min_gap - 1e-9:
                    break
                if fingers_clear(sides, gap, tip) and gripper_clear(
                    tool, half_across + gap, obstacles
                ):
                    if gap < max_gap - 1e-9:
                        # what is beside it sets the gap: keep some room on the outside
                        gap = max(gap - GRASP_SLACK, min(gap, GRASP_MIN_GAP + 0.001))
                    return tool, half_across + gap
    return None


def grasp_plans(arm: Arm, obj: str) -> list[tuple[Mat, float]]:
    """Tool poses (and approach openings) to grasp ``obj``, best first.

    Fingers across the object's narrow side (or its other side, when that fits the
    gripper too); the hand level, else tilted about its across axis (the 0.21 m long hand
    then clears a tall neighbour), else with the finger axis turned a little; fingers and
    hand clear of everything around.  The plain level grasp closes the list as a last
    resort (if it does not clear, the collision check reports it).
    """
    pose = arm.object_pose(obj)
    spec = arm.spec(obj)
    rot_obj = pose[:3, :3]
    lo, hi = arm.upright_box(obj)
    half = ((hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2)
    centre = (float(pose[0, 3]), float(pose[1, 3]))
    locals_ = [np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])]
    if spec.half[0] < spec.half[1]:
        locals_.reverse()
    obstacles = obstacles_of(arm, {obj})
    candidates: list[tuple[Mat, float]] = []  # (level rotation, half across)
    for local in locals_:
        axis = rot_obj @ local
        axis[2] = 0.0
        if np.linalg.norm(axis) < 1e-6:
            continue
        axis = axis / np.linalg.norm(axis)
        for yaw in GRASP_YAWS:
            turned = axis_angle_matrix((0.0, 0.0, 1.0), yaw) @ axis
            t_local = rot_obj.T @ turned
            half_across = spec.half[0] * abs(t_local[0]) + spec.half[1] * abs(t_local[1])
            if half_across + GRASP_MIN_GAP <= FINGER_MAX:
                candidates.append((down_rotation(turned), half_across))
    if not candidates:
        raise RobotFailure(
            "grasp",
            f"the {obj} is {2 * min(spec.half[:2]):.3f} m across; the gripper opens "
            f"{2 * FINGER_MAX:.2f} m",
        )
    plans: list[tuple[Mat, float]] = []
    level = [c for c in candidates]
    for tilt in GRASP_TILTS:
        c, s = math.cos(tilt), math.sin(tilt)
        tilt_rot = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
        for rot, half_across in level:
            plan = grasp_search(half, half_across, centre, rot @ tilt_rot, lo[2], hi[2], obstacles)
            if plan is not None:
                plans.append(plan)
        if len(plans) >= 3:
            break
    rot, half_across = candidates[0]
    z = max(hi[2] - GRASP_DEPTH, lo[2] + GRASP_FLOOR)
    tool = transform(rot, (centre[0], centre[1], z))
    plans.append((tool, half_across + min(GRASP_GAP, FINGER_MAX - half_across)))
    return plans


def close_on(arm: Arm, body: int, link: int | None, what: str, label: str) -> None:
    """Close the fingers until both touch ``body`` (``link``) or the gripper stalls."""
    arm.finger_target = [0.0, 0.0]
    arm.finger_force = GRIP_FORCE
    last = arm.fingers()
    still = 0
    touching = [False, False]
    for _ in range(CLOSE_STEPS):
        arm.step()
        touching = [False, False]
        for i, fj in enumerate(FINGER_JOINTS):
            for c in pb.getContactPoints(arm.body, body, fj, physicsClientId=arm.client):
                if link is None or int(c[4]) == link:
                    touching[i] = True
                    break
        now = arm.fingers()
        if all(touching):
            arm.finger_target = [max(now[0] - 0.002, 0.0), max(now[1] - 0.002, 0.0)]
            arm.wait(6)
            return
        if max(abs(now[0] - last[0]), abs(now[1] - last[1])) < 2e-5:
            still += 1
            if still > 12:
                break
        else:
            still = 0
        last = now
    left, right = touching
    if not left and not right:
        raise RobotFailure("grasp", f"{label}: the gripper closed without touching {what}")
    side = "left" if left else "right"
    raise RobotFailure("grasp", f"{label}: only the {side} finger touched {what}; no grasp")
