"""How the simulated Panda moves its tool: inverse kinematics, straight tool paths and their
fallbacks, minimum-jerk timing, and the hover → across → down move of every ``moveto``.

A tool path is turned into joint waypoints by inverse kinematics
(:mod:`longvil.sim.kinematics`, tolerance :data:`IK_POSITION_TOLERANCE`) and run under position
control, one physics step at a time (:meth:`~longvil.sim.panda.arm.Arm.step`, which checks for
collisions).  Where an upright path misses, the hand may lean up to :data:`TRANSIT_TILT` in
transit (:func:`move_tool`); poses still out of reach raise a ``RobotFailure("unreachable")``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from longvil.robot import RobotFailure
from longvil.sim.kinematics import Floats, IKResult, Mat, rotation_error, transform
from longvil.sim.panda.arm import BASE_POSITION, BASE_YAW, HOME_Q, TIME_STEP, Arm
from longvil.sim.panda.geometry import lean, min_jerk, slerp
from longvil.sim.panda.surroundings import obstacle_top

IK_POSITION_TOLERANCE = 0.003  # m
IK_ROTATION_TOLERANCE = 0.03  # rad
WAYPOINT_SPACING = 0.01  # m between IK waypoints along a straight tool path
SPEED_TRAVEL = 0.28  # m/s, mean tool speed across
SPEED_APPROACH = 0.14  # m/s, mean tool speed up and down
SPEED_DRAWER = 0.1  # m/s, mean tool speed pulling or pushing the tray
JOINT_SPEED = 0.9  # rad/s, mean speed of the fastest joint
MIN_SEGMENT = 0.35  # s
SETTLE_STEPS = 90  # most steps to wait for the arm to reach the end of a path
HOVER_CLEARANCE = 0.045  # m between the lowest part of hand or load and the tallest obstacle
MIN_DESCENT = 0.06  # m: the last part of a move is always a vertical approach this long
DROP_DESCENT = 0.02  # m: ... a shorter one to a release over a container's rim
MAX_HOVER = 0.40  # m: tool height cap
#: how far a joint-space move may stray from the straight tool path it replaces, where the arm
#: cannot follow the line itself (up and down near objects; across, above everything)
DEVIATION_VERTICAL = 0.008
DEVIATION_ACROSS = 0.03
#: where neither will do (hovering close in front of the base, or far out): how far (rad) the
#: hand may lean from upright on its way up, across and at the top of a descent; the end of a
#: descent (a grasp or a release) is always upright.  Tried only where the upright paths fail.
TRANSIT_TILT = 0.26
#: a turn of the hand (rad) along a path beyond which the other way round is tried as well
LONG_TURN = 0.5


def seeds(q_now: NDArray[np.float64], position: Floats) -> list[list[float]]:
    a = math.atan2(position[1] - BASE_POSITION[1], position[0] - BASE_POSITION[0]) - BASE_YAW
    base = [list(q_now)]
    for q2, q4, q6 in (
        (-0.35, -2.3, 1.95),
        (0.3, -1.9, 2.2),
        (0.7, -1.2, 1.9),
        (-0.8, -2.8, 2.0),
    ):
        base.append([a, q2, 0.0, q4, 0.0, q6, 0.785])
    return base


def solve(
    arm: Arm,
    position: Floats,
    rotation: Mat,
    seed: NDArray[np.float64],
    thorough: bool = False,
    free_tilt: float = 0.0,
) -> IKResult:
    """IK for the tool from ``seed`` (the nearest posture); ``thorough`` also tries a few
    standard postures when that fails; ``free_tilt`` lets the approach axis lean that far."""
    arm.motion.ik_solves += 1
    tol_p, tol_r = IK_POSITION_TOLERANCE * 0.5, IK_ROTATION_TOLERANCE * 0.5
    res = arm.chain.solve(position, rotation, [list(seed)], HOME_Q, tol_p, tol_r, 60, free_tilt)
    if res.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE) or not thorough:
        return res
    arm.motion.ik_solves += 1
    more = arm.chain.solve(position, rotation, seeds(seed, position), HOME_Q, tol_p, tol_r)
    return more if more.position_error < res.position_error else res


def line(
    arm: Arm,
    start: Mat,
    goal: Mat,
    q_start: NDArray[np.float64],
    what: str,
    tilt: tuple[float, float] = (0.0, 0.0),
    long_way: bool = False,
) -> list[NDArray[np.float64]]:
    """Joint waypoints along the straight tool path ``start`` → ``goal`` (orientation slerped,
    or turned the ``long_way`` round); ``tilt`` is how far the approach axis may lean from
    it at the start and at the end (interpolated in between)."""
    p0, p1 = start[:3, 3], goal[:3, 3]
    length = float(np.linalg.norm(p1 - p0))
    turn = float(np.linalg.norm(rotation_error(start[:3, :3], goal[:3, :3])))
    if long_way:
        turn = 2.0 * math.pi - turn
    n = max(1, math.ceil(max(length / WAYPOINT_SPACING, turn / 0.05)))
    qs = [q_start]
    q = q_start
    for i in range(1, n + 1):
        t = i / n
        pos = p0 + (p1 - p0) * t
        rot = slerp(start[:3, :3], goal[:3, :3], t, long_way)
        res = solve(arm, pos, rot, q, free_tilt=tilt[0] + (tilt[1] - tilt[0]) * t)
        if not res.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE):
            raise RobotFailure(
                "unreachable",
                f"{what}: the arm cannot reach ({pos[0]:+.3f}, {pos[1]:+.3f}, {pos[2]:+.3f}) "
                f"(IK error {res.position_error * 1000:.0f} mm / {math.degrees(res.rotation_error):.0f}°, "
                f"tolerance {IK_POSITION_TOLERANCE * 1000:.0f} mm / "
                f"{math.degrees(IK_ROTATION_TOLERANCE):.0f}°)",
            )
        if np.abs(res.q - q).max() > 0.6:
            raise RobotFailure(
                "unreachable",
                f"{what}: no continuous arm motion through ({pos[0]:+.3f}, {pos[1]:+.3f}, "
                f"{pos[2]:+.3f}) (the wrist would have to flip)",
            )
        q = res.q
        qs.append(q)
    return qs


def run_path(arm: Arm, qs: Sequence[NDArray[np.float64]], speed: float, length: float) -> None:
    """Follow joint waypoints with a minimum-jerk time law (bounded steps)."""
    if len(qs) < 2:
        return
    arr = np.asarray(qs)
    seg = np.abs(np.diff(arr, axis=0)).max(axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cum[-1])
    duration = max(MIN_SEGMENT, length / speed, total / JOINT_SPEED)
    n_steps = max(2, math.ceil(duration / TIME_STEP))
    for k in range(1, n_steps + 1):
        s, ds = min_jerk(k / n_steps)
        u = s * total
        i = int(np.searchsorted(cum, u, side="right") - 1)
        i = min(max(i, 0), len(arr) - 2)
        w = 0.0 if cum[i + 1] == cum[i] else (u - cum[i]) / (cum[i + 1] - cum[i])
        q = arr[i] + (arr[i + 1] - arr[i]) * w
        direction = arr[i + 1] - arr[i]
        span = cum[i + 1] - cum[i]
        dq = direction / span * ds * total / duration if span > 0 else np.zeros(7)
        arm.command(q, dq)
        arm.step()
    arm.command(arr[-1])
    for _ in range(SETTLE_STEPS):
        if float(np.abs(arm.q() - arr[-1]).max()) < 0.002:
            break
        arm.step()


def joint_line(
    arm: Arm, start: Mat, goal: Mat, q_start: NDArray[np.float64], deviation: float
) -> list[NDArray[np.float64]] | None:
    """Straight in joint space to an IK solution of ``goal`` (any posture), if the tool then
    strays no more than ``deviation`` from the straight line (checked every 1/40)."""
    res = solve(arm, goal[:3, 3], goal[:3, :3], q_start, thorough=True)
    if not res.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE):
        return None
    p0, p1 = start[:3, 3], goal[:3, 3]
    seg = p1 - p0
    length2 = float(seg @ seg)
    qs = [q_start + (res.q - q_start) * t for t in np.linspace(0.0, 1.0, 41)]
    for q in qs:
        p = arm.chain.forward(q)[:3, 3]
        u = 0.0 if length2 == 0 else min(max(float((p - p0) @ seg) / length2, 0.0), 1.0)
        if float(np.linalg.norm(p - (p0 + u * seg))) > deviation:
            return None
    return qs


def line_fallback(
    arm: Arm,
    start: Mat,
    goal: Mat,
    q0: NDArray[np.float64],
    what: str,
    tilt: tuple[float, float],
) -> list[NDArray[np.float64]] | None:
    """The straight tool path with the hand leaning up to ``tilt`` from upright, then (for
    a turn of the hand of more than :data:`LONG_TURN`) turning the other way round, which
    the wrist's last joint may have room for; ``None`` if neither works.  Logged."""
    turn = float(np.linalg.norm(rotation_error(start[:3, :3], goal[:3, :3])))
    tries = [(tilt, False)]
    if turn > LONG_TURN:
        tries += [((0.0, 0.0), True), (tilt, True)]
    for lean_max, long_way in tries:
        try:
            qs = line(arm, start, goal, q0, what, lean_max, long_way)
        except RobotFailure:
            continue
        arm.motion.fallback_paths += 1
        leant = max(lean(arm.chain.forward(q)[:3, :3]) for q in qs)
        how = []
        if long_way:
            how.append(
                f"the hand turned {math.degrees(2 * math.pi - turn):.0f}° the long way round"
            )
        if leant > IK_ROTATION_TOLERANCE:
            how.append(f"the hand leant up to {math.degrees(leant):.0f}° from upright")
        arm.warnings.append(f"{what}: {' and '.join(how) or 'a fallback path'} to stay in reach")
        return qs
    return None


def move_tool(
    arm: Arm,
    goal: Mat,
    speed: float,
    what: str,
    deviation: float = 0.0,
    tilt: tuple[float, float] | None = None,
) -> None:
    """Move the tool along a straight line to ``goal``; where the arm cannot follow the
    line, a joint-space move whose tool path stays within ``deviation`` of it will do, and
    failing that, given ``tilt``, the same line with the hand leaning that far (at the
    start, at the end) from upright (:data:`TRANSIT_TILT`)."""
    arm.step_label = what
    start = arm.tool_pose()
    q0 = arm.q()
    try:
        qs = line(arm, start, goal, q0, what)
    except RobotFailure as exc:
        alt = joint_line(arm, start, goal, q0, deviation) if deviation > 0 else None
        if alt is None and tilt is not None:
            alt = line_fallback(arm, start, goal, q0, what, tilt)
        if alt is None:
            raise exc from None
        qs = alt
    run_path(arm, qs, speed, float(np.linalg.norm(goal[:3, 3] - start[:3, 3])))


# -- the scene ----------------------------------------------------------------------------


def goal_choice(
    arm: Arm, goal: Mat, what: str, pivot: Floats | None = None, ahead: Floats | None = None
) -> Mat:
    """``goal`` or its twin with the fingers swapped (the gripper is symmetric): whichever the
    arm reaches with the smaller turn of the wrist.  The twin turns the hand half a turn
    about its own axis, or, given a ``pivot``, about the vertical through it (a held object
    then lands on the same spot, turned round).  Given ``ahead`` (a move of the tool still
    to come from there, such as pulling the drawer's tray), one from which the arm also
    reaches the end of that move, hand unturned, comes first."""
    q_now = arm.q()
    options = []
    best: IKResult | None = None
    flip = np.diag([-1.0, -1.0, 1.0])
    if pivot is None:
        twin = transform(goal[:3, :3] @ flip, goal[:3, 3])
    else:
        c = np.asarray(pivot, dtype=np.float64)
        twin = transform(flip @ goal[:3, :3], c + flip @ (goal[:3, 3] - c))
    for cand in (goal, twin):
        res = solve(arm, cand[:3, 3], cand[:3, :3], q_now, thorough=True)
        if res.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE):
            cost = float(np.abs(res.q - q_now).max())
            if ahead is not None:
                end = cand[:3, 3] + np.asarray(ahead, dtype=np.float64)
                then = solve(arm, end, cand[:3, :3], res.q)
                if not then.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE):
                    cost += 10.0
            options.append((cost, cand))
        best = res if best is None or res.position_error < best.position_error else best
    if not options:
        p = goal[:3, 3]
        assert best is not None
        res = best
        raise RobotFailure(
            "unreachable",
            f"{what}: the arm cannot reach ({p[0]:+.3f}, {p[1]:+.3f}, {p[2]:+.3f}) "
            f"(IK error {res.position_error * 1000:.0f} mm, "
            f"tolerance {IK_POSITION_TOLERANCE * 1000:.0f} mm)",
        )
    return min(options, key=lambda o: o[0])[1]


def first_reachable(arm: Arm, plans: list[tuple[Mat, float]], what: str) -> tuple[Mat, float]:
    failure: RobotFailure | None = None
    for goal, opening in plans:
        try:
            return goal_choice(arm, goal, what), opening
        except RobotFailure as exc:
            failure = failure or exc
    assert failure is not None
    raise failure


# -- the six functions --------------------------------------------------------------------


def travel(
    arm: Arm,
    goal: Mat,
    label: str,
    opening: float,
    allow_down: set[tuple[int, int | None]],
    *,
    drop: bool = False,
) -> None:
    """Up to a hover height that clears everything along the way, across, down to ``goal``
    (``opening`` > 0: open the fingers that far on the way; ``allow_down``: what the descent
    may touch; ``drop``: the goal is a release over a container's rim)."""
    start = arm.tool_pose()
    p0, p1 = start[:3, 3], goal[:3, 3]
    below = arm.lowest_below_tool()
    # a drop over a container's rim is already above everything there
    descent = DROP_DESCENT if drop else MIN_DESCENT
    hover = max(
        p0[2],
        p1[2] + descent,
        obstacle_top(arm, p0, p1) + HOVER_CLEARANCE + below,
    )
    hover = max(min(hover, MAX_HOVER), p1[2], p0[2])
    up = start.copy()
    up[2, 3] = hover
    across = goal.copy()
    across[2, 3] = hover
    # lifting off may brush what was just let go of (or what the load stood on)
    arm.allowed = set(arm.released)
    try:
        if hover - p0[2] > 1e-3:
            move_tool(
                arm, up, SPEED_APPROACH, f"{label} (up)", DEVIATION_VERTICAL, (0.0, TRANSIT_TILT)
            )
        arm.allowed = set()
        arm.released = set()
        if opening > 0:
            arm.finger_target = [opening, opening]
        move_tool(arm, across, SPEED_TRAVEL, f"{label} (across)", DEVIATION_ACROSS,
            (TRANSIT_TILT, TRANSIT_TILT),
        )  # fmt: skip
        if opening > 0:
            arm.wait_fingers(opening)
        arm.allowed = allow_down
        move_tool(
            arm, goal, SPEED_APPROACH, f"{label} (down)", DEVIATION_VERTICAL, (TRANSIT_TILT, 0.0)
        )
    finally:
        arm.allowed = set()


def retreat(arm: Arm, label: str = "retreat") -> None:
    """Lift the hand clear of everything below it (the end of a program)."""
    arm.step_label = label
    start = arm.tool_pose()
    p = start[:3, 3]
    below = arm.lowest_below_tool()
    hover = min(
        max(p[2] + 0.02, obstacle_top(arm, p, p, 0.06) + HOVER_CLEARANCE + below), MAX_HOVER
    )
    if hover - p[2] > 1e-3:
        up = start.copy()
        up[2, 3] = hover
        arm.allowed = set(arm.released)
        try:
            move_tool(arm, up, SPEED_APPROACH, label)
        finally:
            arm.allowed = set()
            arm.released = set()
