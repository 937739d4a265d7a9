"""Where the simulated Panda puts things: ``getpos`` targets, spots inside containers, release
poses and the nudges that keep a table placement in reach.

These are planning functions: they read the scene through the :class:`~longvil.sim.panda.arm.Arm`
(poses, contacts, the held object), try poses by inverse kinematics and move nothing.  The
program's :class:`~longvil.robot.LookAhead` comes in as a value: containers that more objects go
into are packed against the wall (the way the sampler packs them), and an object that is picked
up again is left room for the fingers.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence

import numpy as np

from longvil.domain import Relation
from longvil.robot import LookAhead, RobotFailure
from longvil.sim.catalog import Interior
from longvil.sim.grasp import Rect, finger_margin, finger_sides, fingers_clear, gripper_clear
from longvil.sim.kinematics import Mat, axis_angle_matrix, transform
from longvil.sim.panda.arm import BASE_POSITION, FINGER_MAX, FINGER_TIP_BELOW_TCP, Arm
from longvil.sim.panda.geometry import yaw_of
from longvil.sim.panda.grasping import GRASP_DEPTH, GRASP_FLOOR, GRASP_MIN_GAP
from longvil.sim.panda.motion import goal_choice
from longvil.sim.panda.surroundings import neighbours, obstacles_of, stack_top, table_xy
from longvil.sim.panda.values import Target
from longvil.sim.physical import fits_interior, packs, rect_at, rects_overlap
from longvil.sim.readback import interior_frame
from longvil.world.strict import RELATION_DISTANCE

DROP_CLEARANCE = 0.004  # m: a placed object is released this far above its support
RELEASE_OPEN = 0.005  # m each finger opens to let go (less where neighbours are close)
#: how much higher an object may be let go of so the opening fingers clear what is beside it
RELEASE_LIFT_TABLE = 0.06
RELEASE_LIFT_CONTAINER = 0.08
#: an object put into a container is let go of with its lowest point this far above the
#: rim (and anything else within DROP_MARGIN of it), then drops in
DROP_OVER_RIM = 0.015
DROP_MARGIN = 0.02
#: per finger, how far the fingers open to let go of an object above a container
DROP_OPEN = 0.012
#: most steps to wait for a dropped object to come to rest
DROP_SETTLE_STEPS = 180
SPOT_STEP = 0.004
#: how many of the best spots in a container are checked for leaving room for later objects
LOOKAHEAD_SPOTS = 400
#: a spot in a container is roomy when the fingers have this approach gap beside the object
#: (the grasp's first pass wants 5 mm, and GRASP_SLACK to spare)
REGRASP_GAP = 0.007
#: how far (and in what steps) an out-of-reach table placement may move towards the base
REACH_NUDGE_MAX = 0.025
REACH_NUDGE_STEP = 0.005
#: most nudged placements whose reach is checked (inverse kinematics) per round
NUDGE_TRIES = 6
#: a table release raised no more than this leaves the fingers room beside the object
PLACE_LIFT_ROOMY = 0.004
#: m: the room for the approach gap a table placement leaves beside an object that the program
#: picks up again (its first grasp pass wants 5 mm, and :data:`GRASP_SLACK` to spare)
REGRASP_ROOM = 0.007


def locate(arm: Arm, obj: str, rel: Relation | None, ahead: LookAhead) -> Target:
    """``getpos``: where ``obj`` is (``rel`` None) or where the held object goes relative to it."""
    if obj not in arm.scene.bodies:
        known = ", ".join(sorted(arm.scene.bodies))
        raise RobotFailure("no_target", f"getpos({obj!r}): no such object (the scene has: {known})")
    pose = arm.object_pose(obj)
    if rel is None:
        p = pose[:3, 3]
        return Target(
            obj, None, (float(p[0]), float(p[1]), float(p[2])), yaw_of(pose[:3, :3]), "itself"
        )
    held = arm.held.obj if arm.held is not None else None
    half_z = arm.held.rest_height if arm.held is not None else 0.02
    yaw = yaw_of(arm.object_pose(held)[:3, :3]) if held is not None else 0.0
    sup = arm.supports()
    if rel is Relation.TOP:
        top = stack_top(obj, sup)
        tp = arm.object_pose(top)[:3, 3]
        _, hi = arm.aabb(top)
        z = hi[2] + half_z + DROP_CLEARANCE
        return Target(obj, rel, (float(tp[0]), float(tp[1]), z), yaw, top)
    if rel is Relation.INTO:
        if arm.spec(obj).interior is None:
            raise RobotFailure("no_target", f"getpos({obj!r},'into'): the {obj} is not a container")
        spot = container_spot(arm, obj, held, ahead)
        if spot is None:
            what = f"the {held}" if held else "anything"
            raise RobotFailure(
                "no_room", f"getpos({obj!r},'into'): no room for {what} in the {obj}"
            )
        x, y, floor = spot
        return Target(obj, rel, (x, y, floor + half_z + DROP_CLEARANCE), yaw, obj)
    tx, ty = table_xy(arm, obj, sup)
    dx, dy = rel.axis
    x, y = tx + RELATION_DISTANCE * dx, ty + RELATION_DISTANCE * dy
    return Target(obj, rel, (x, y, half_z + DROP_CLEARANCE), yaw, "table")


def container_spot(
    arm: Arm, container: str, held: str | None, ahead: LookAhead
) -> tuple[float, float, float] | None:
    """A spot (world x, y, floor z) for the held object on ``container``'s usable floor.

    Its footprint must lie on the floor and clear what is inside already.  Of the spots that
    leave the fingers room (between walls, contents and, for the drawer, the carcass) to let
    go of it and pick it up again, the one nearest the wall and the far side wins, leaving
    room for more (the sampler packs containers the same way); without such a spot, the
    roomiest.
    """
    cx, cy, floor, _, interior = interior_frame(arm.scene, container)
    offset = (0.0, 0.0)  # of the tool point from the held object's centre
    if held is not None:
        lo, hi = arm.upright_box(held)
        half = ((hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2)
        centre = arm.object_pose(held)[:3, 3]
        tool = arm.tool_pose()
        # the load is turned square to the container before it is let go of
        turn = axis_angle_matrix((0.0, 0.0, 1.0), square_turn(arm, container))
        grip = float(tool[2, 3]) - lo[2]
        tool[:3, :3] = turn @ tool[:3, :3]
        axis = tool[:3, 1]
        along_y = abs(axis[1]) >= abs(axis[0])
        off = turn @ (tool[:3, 3] - centre)
        offset = (float(off[0]), float(off[1]))
        reach = max(arm.fingers())
    else:
        half, along_y, grip, reach = (0.02, 0.02), True, 0.02, 0.02
        tool = None
    tip = floor + DROP_CLEARANCE + grip - FINGER_TIP_BELOW_TCP
    sup = arm.supports()
    taken: list[Rect] = []
    for other, (kind, ref) in sup.items():
        if kind == "in" and ref == container and other != held:
            a, b = arm.upright_box(other)
            taken.append((a[0] - 0.003, a[1] - 0.003, b[0] + 0.003, b[1] + 0.003))
    obstacles = neighbours(arm, {held} if held is not None else set())
    # contents to be picked up again: the new object must leave their fingers room
    repicks: list[tuple[tuple[float, float], tuple[float, float], float, list[float]]] = []
    load_h = (hi[2] - lo[2]) if held is not None else 0.04
    for other, (kind, ref) in sup.items():
        if kind == "in" and ref == container and other in ahead.picked_later:
            a, b = arm.upright_box(other)
            o_c = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
            o_h = ((b[0] - a[0]) / 2, (b[1] - a[1]) / 2)
            o_tip = a[2] + max(b[2] - a[2] - GRASP_DEPTH, GRASP_FLOOR) - FINGER_TIP_BELOW_TCP
            base = []
            for ax_y in (True, False):
                across = o_h[1] if ax_y else o_h[0]
                gap = min(REGRASP_GAP, FINGER_MAX - across)
                if gap < GRASP_MIN_GAP:
                    base.append(-math.inf)
                    continue
                sd = finger_sides(o_c, o_h, ax_y, obstacles)
                base.append(finger_margin(sd, o_tip) - gap)
            repicks.append((o_c, o_h, o_tip, base))
    roomy: list[tuple[float, float, float, float]] = []
    tights: list[tuple[float, float, float]] = []
    packed_all: list[tuple[float, float, float]] = []  # the sampler's order, room or not
    n_x, n_y = int(interior.hx / SPOT_STEP), int(interior.hy / SPOT_STEP)
    for i in range(-n_x, n_x + 1):
        for j in range(-n_y, n_y + 1):
            dx, dy = i * SPOT_STEP, j * SPOT_STEP
            if not fits_interior(dx, dy, half, interior):
                continue
            x, y = cx + dx, cy + dy
            r = rect_at(x, y, half)
            if any(rects_overlap(r, t) for t in taken):
                continue
            key = (-round(math.hypot(dx, dy), 3), dy, dx)
            fingers_at = (x + offset[0], y + offset[1])
            margin = finger_margin(
                finger_sides(fingers_at, (reach, reach), along_y, obstacles), tip
            )
            # room for the approach gap of a later grasp, not just for the fingers
            margin -= REGRASP_GAP
            if margin >= 0.0 and tool is not None:
                # the hand above the fingers must clear the walls (the drawer's carcass) too
                at = tool.copy()
                at[:3, 3] = (fingers_at[0], fingers_at[1], tip + FINGER_TIP_BELOW_TCP)
                if not gripper_clear(at, reach + REGRASP_GAP, obstacles):
                    margin = -1e-3
            if held is not None:
                # or the fingers closing across its other side, at its centre
                other_half = half[0] if along_y else half[1]
                gap_b = min(REGRASP_GAP, FINGER_MAX - other_half)
                if gap_b >= GRASP_MIN_GAP:
                    sides_b = finger_sides((x, y), half, not along_y, obstacles)
                    margin = max(margin, finger_margin(sides_b, tip) - gap_b)
            if repicks:
                new_part = [(r, floor + load_h)]
                for o_c, o_h, o_tip, base in repicks:
                    if max(base) < 0.0:
                        continue  # no room for its fingers wherever this one goes
                    best = -math.inf
                    for ax_y, m0 in zip((True, False), base, strict=True):
                        if m0 == -math.inf:
                            continue
                        across = o_h[1] if ax_y else o_h[0]
                        gap = min(REGRASP_GAP, FINGER_MAX - across)
                        sd = finger_sides(o_c, o_h, ax_y, new_part)
                        best = max(best, min(m0, finger_margin(sd, o_tip) - gap))
                    margin = min(margin, best)
            packed_all.append(key)
            if margin >= 0.0:
                roomy.append((-round(math.hypot(dx, dy), 3), dy, dx, margin))
            else:
                tights.append((margin, x, y))
    pack = container in ahead.pack
    order: list[tuple[float, float]] = []  # (dx, dy), best first
    if pack:
        # more is to go in: against the wall, far side first, as the sampler packs it; the
        # object is let go of higher where the fingers have no room beside it
        order = [(o[2], o[1]) for o in sorted(packed_all)]
    else:
        # like a person filling a box: against the wall, the far side first (room is left
        # for more), wherever the fingers still fit; an object to be picked up again when
        # nothing else goes in: the roomiest spot; without room for the fingers: the least
        # tight
        if ahead.repick and container not in ahead.more_into:
            roomy.sort(key=lambda r: (-round(r[3], 3), r[:3]))
        else:
            roomy.sort()
        order = [(r[2], r[1]) for r in roomy]
        order += [(t[1] - cx, t[2] - cy) for t in sorted(tights, reverse=True)]
    if not order:
        return None
    later = [
        o
        for o in ahead.later_into.get(container, [])
        if o != held and sup.get(o, ("", None)) != ("in", container)
    ]
    if later:
        # leave room for what the program puts in later (by footprint, squared)
        for dx, dy in order[:LOOKAHEAD_SPOTS]:
            mine = rect_at(cx + dx, cy + dy, half)
            if room_for(arm, later, [*taken, mine], cx, cy, interior):
                return (cx + dx, cy + dy, floor)
    dx, dy = order[0]
    return (cx + dx, cy + dy, floor)


def room_for(
    arm: Arm, objs: Sequence[str], taken: list[Rect], cx: float, cy: float, interior: Interior
) -> bool:
    """Do ``objs`` all still fit (footprints, squared, 3 mm apart, packed outwards one by
    one)?"""
    return packs([arm.spec(o).footprint for o in objs], taken, interior, 0.003, (cx, cy))


def place_plan(arm: Arm, target: Target, ahead: LookAhead) -> tuple[Mat, float, float]:
    """Tool pose to let go of the held object at ``target``, the release opening and how
    far it is raised for fingers, hand and load to clear everything there (``inf``: they
    do not clear): the object as it was picked
    up, over the target, raised (a drop) only as far as fingers and hand need to clear what
    is beside it (into a container: over its rim, :func:`drop_lift`)."""
    assert arm.held is not None
    held = arm.held.obj
    into = target.rel is Relation.INTO
    rotation = arm.held.rotation
    if into:
        turn = square_turn(arm, target.obj)
        rotation = axis_angle_matrix((0.0, 0.0, 1.0), turn) @ rotation
    goal_obj = transform(rotation, target.position)
    tool: Mat = goal_obj @ np.linalg.inv(arm.held.tool_to_obj)
    axis = tool[:3, 1]
    along_y = abs(axis[1]) >= abs(axis[0])
    obstacles = obstacles_of(arm, {held})
    # the fingers as they are (an object is rarely held dead centre), around the tool point
    fingers = max(arm.fingers())
    sides = finger_sides(tool[:2, 3], (fingers, fingers), along_y, obstacles)
    clear = into or load_clear(arm, target, obstacles)
    lift = drop_lift(arm, target, obstacles) if into else 0.0
    max_lift = lift + (RELEASE_LIFT_CONTAINER if into else RELEASE_LIFT_TABLE)
    if into and ahead.repick:
        # to be picked out again from where it is put: the hand reaches in for it then, so
        # it can now, and a low release keeps it where it was aimed (a dropped tomato
        # rolls); the lowest release whose fingers and hand clear wins
        lift = 0.0
    while lift <= max_lift + 1e-9:
        out = tool.copy()
        out[2, 3] += lift
        for opening in ((DROP_OPEN,) if into else ()) + (0.006, 0.005, 0.004, 0.003):
            tip = tool[2, 3] + lift - FINGER_TIP_BELOW_TCP
            if fingers_clear(sides, opening, tip) and gripper_clear(
                out, fingers + opening, obstacles
            ):
                return out, opening, lift if clear else math.inf
        lift += 0.002
    return tool, RELEASE_OPEN, math.inf


def square_turn(arm: Arm, container: str) -> float:
    """The turn (rad, about the vertical) that squares the held object with a box-shaped
    container's walls (the nearest quarter turn); 0 for a bowl or with nothing held."""
    interior = arm.spec(container).interior
    if arm.held is None or interior is None or interior.round:
        return 0.0
    rel = yaw_of(arm.held.rotation) - yaw_of(arm.object_pose(container)[:3, :3])
    quarter = math.pi / 2
    return float(round(rel / quarter) * quarter - rel)


def load_clear(arm: Arm, target: Target, obstacles: Sequence[tuple[Rect, float]]) -> bool:
    """Does the held object's footprint at a table ``target`` keep clear of everything
    standing there (its own support aside)?"""
    assert arm.held is not None
    lo, hi = arm.upright_box(arm.held.obj)
    hx, hy = (hi[0] - lo[0]) / 2 + 0.002, (hi[1] - lo[1]) / 2 + 0.002
    x, y, _ = target.position
    area = (x - hx, y - hy, x + hx, y + hy)
    return not any(t > 0.0 and rects_overlap(area, r) for r, t in obstacles)


def drop_lift(arm: Arm, target: Target, obstacles: Sequence[tuple[Rect, float]]) -> float:
    """How far above ``target`` an object put into a container is let go of: its lowest
    point :data:`DROP_OVER_RIM` above every wall (and content) within
    :data:`DROP_MARGIN` of its footprint there, so the fingers never reach into the
    container; the object drops onto the spot and settles (bin picking's usual release)."""
    assert arm.held is not None
    lo, hi = arm.upright_box(arm.held.obj)
    centre = arm.object_pose(arm.held.obj)[:3, 3]
    box_lo, _ = arm.aabb(arm.held.obj)
    below = float(centre[2]) - box_lo[2]  # the held object's lowest point under its centre
    hx, hy = (hi[0] - lo[0]) / 2 + DROP_MARGIN, (hi[1] - lo[1]) / 2 + DROP_MARGIN
    x, y, z = target.position
    area = (x - hx, y - hy, x + hx, y + hy)
    top = max((t for r, t in obstacles if rects_overlap(area, r)), default=0.0)
    return max(0.0, top + DROP_OVER_RIM - (z - below))


def reachable_place(
    arm: Arm, target: Target, label: str, ahead: LookAhead
) -> tuple[Mat, float, Target]:
    """The place pose of ``target``.  A table placement whose fingers, hand or load would
    not clear what is beside it (a box wall next to a ``behind`` spot), or that the arm
    cannot reach (the front corners, at full stretch), may move by up to
    :data:`REACH_NUDGE_MAX` (half the benchmark's final-state tolerance) away from the
    reference along the relation's axis and towards the arm's base; the shift is logged
    in the arm's ``warnings``.  Anything further is reported as unreachable (or, if it does not
    clear, by the collision check)."""
    goal, release, _ = place_plan(arm, target, ahead)
    if target.support != "table":
        return goal, release, target
    p = np.asarray(target.position, dtype=np.float64)
    towards = np.array([BASE_POSITION[0] - p[0], BASE_POSITION[1] - p[1], 0.0])
    towards /= max(float(np.linalg.norm(towards)), 1e-9)
    away = np.zeros(3)
    if target.rel is not None and target.rel is not Relation.TOP:
        dx, dy = target.rel.axis
        away = np.array([float(dx), float(dy), 0.0])
    steps = np.arange(0.0, REACH_NUDGE_MAX + 1e-9, REACH_NUDGE_STEP)
    shifts = sorted(
        {
            (round(float(a), 4), round(float(b), 4))
            for a in (steps if away.any() else [0.0])
            for b in steps
            if float(np.linalg.norm(away * a + towards * b)) <= REACH_NUDGE_MAX + 1e-9
        },
        key=lambda ab: (float(np.linalg.norm(away * ab[0] + towards * ab[1])), ab),
    )
    first: RobotFailure | None = None
    reason = "out of reach at full stretch"
    again = arm.held is not None and arm.held.obj in ahead.picked_later
    if place_plan(arm, target, ahead)[2] > PLACE_LIFT_ROOMY:
        reason = "to clear what is beside it"
    elif again and regrasp_margin(arm, target) < REGRASP_ROOM:
        reason = "to leave the fingers room to pick it up again"
    plans = []
    for a, b in shifts:
        moved = Target(
            target.obj, target.rel,
            tuple(float(v) for v in p + away * a + towards * b),  # type: ignore[arg-type]
            target.yaw, target.support,
        )  # fmt: skip
        goal, release, lift = place_plan(arm, moved, ahead)
        # fingers with room at the natural height first (the object can be picked up there
        # again; if it will be, with room for the approach gap of that grasp), then the
        # least raised release that clears, then (nearer the arm only) whatever is in reach
        tier = 0 if lift <= PLACE_LIFT_ROOMY else 2 if math.isfinite(lift) else 3
        key = lift if tier == 2 else 0.0
        if tier == 0 and again:
            margin = regrasp_margin(arm, moved)
            if margin < REGRASP_ROOM:
                tier, key = 1, -round(margin, 3)
        if tier == 3 and a > 0:
            continue
        plans.append((tier, key, a, b, goal, release, moved))
    plans.sort(key=lambda t: t[:2])
    tries: Counter[int] = Counter()
    tried: set[tuple[float, float]] = set()
    # each tier's first few, then (out of reach) every spot nearer the arm
    for i, (tier, _, a, b, goal, release, moved) in enumerate(
        plans + [pl for pl in plans if pl[2] == 0.0]
    ):
        if (a, b) in tried or (i < len(plans) and tries[tier] >= NUDGE_TRIES):
            continue
        tries[tier] += 1
        tried.add((a, b))
        try:
            goal_choice(arm, goal, label, moved.position)
        except RobotFailure as exc:
            first = first or exc
            continue
        shift = float(np.linalg.norm(away * a + towards * b))
        if shift > 0:
            rel = target.rel.value if target.rel else ""
            arm.warnings.append(
                f"{label}: placed {shift * 1000:.0f} mm from getpos({target.obj!r},"
                f"{rel!r}) ({reason})"
            )
        return goal, release, moved
    assert first is not None
    raise first


def regrasp_margin(arm: Arm, target: Target) -> float:
    """The room the fingers would have to spare (for the approach gap) picking the held
    object up again where ``target`` puts it on the table: closing across it as they hold
    it now, tips at the grasp height (:func:`~longvil.sim.grasp.finger_margin`)."""
    assert arm.held is not None
    held = arm.held.obj
    lo, hi = arm.upright_box(held)
    half = ((hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2)
    axis = arm.tool_pose()[:3, 1]
    along_y = abs(axis[1]) >= abs(axis[0])
    height = hi[2] - lo[2]
    tip = max(height - GRASP_DEPTH, GRASP_FLOOR) - FINGER_TIP_BELOW_TCP
    x, y, _ = target.position
    sides = finger_sides((x, y), half, along_y, obstacles_of(arm, {held}))
    return finger_margin(sides, tip)
