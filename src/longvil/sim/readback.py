"""Reading the physical scene back as a symbolic state, and finding room inside containers.

:func:`read_state` says, for every object of a simulated scene, what it rests on — from the
bodies' poses and contact points, not from what the program asked for:

* **inside** a container (bowl, box, or the drawer's tray at its current extension) when its centre
  lies over the container's usable floor (:class:`~longvil.sim.catalog.Interior`, 1 cm margin)
  and its lowest point is below the container's rim;
* **on top of** another object, or **on the table** (at its centre x, y), when that is what it
  leans on: contacts whose normal points up into the object (:data:`SUPPORT_NORMAL`), the one
  pressing hardest winning;
* on **the floor** after falling off the table, or on **nothing** (still moving, or held).

:meth:`PhysicalState.world_state <longvil.robot.PhysicalState.world_state>` turns that into a
:class:`~longvil.world.strict.WorldState` (the drawer open / closed from its joint) that :func:`~longvil.world.strict.state_differences` compares with
the strict world's prediction, the same way the benchmark compares two final states.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from longvil.robot import (
    DRAWER_STATE_TOLERANCE,
    TOPPLED_DEG,
    DrawerReading,
    ObjectReading,
    PhysicalState,
    SupportTag,
    Vec3,
)
from longvil.sim._pybullet import pb
from longvil.sim.catalog import Interior

if TYPE_CHECKING:
    from longvil.sim.scene import Scene

__all__ = [
    "DRAWER_STATE_TOLERANCE",
    "TOPPLED_DEG",
    "DrawerReading",
    "ObjectReading",
    "PhysicalState",
    "SupportTag",
    "body_box",
    "interior_frame",
    "read_state",
]

#: a contact carries an object when its normal (on the other body) points up at least this much
SUPPORT_NORMAL = 0.5
#: an object's centre may stick out of a container's usable floor by this much
CONTAINER_MARGIN = 0.01


def body_box(scene: Scene, name: str) -> tuple[Vec3, Vec3]:
    """World bounding box of an object: its catalog box at its pose (PyBullet's bounding boxes
    of convex hulls are centimetres too loose), or, for containers and the drawer (boxes and
    cylinders only), the union of its parts' boxes."""
    client = scene.client
    body = scene.bodies[name]
    spec = scene.specs[name]
    if spec.interior is not None:
        lo, hi = pb.getAABB(body, -1, physicsClientId=client)
        lo_l, hi_l = list(lo), list(hi)
        for link in range(pb.getNumJoints(body, physicsClientId=client)):
            a, b = pb.getAABB(body, link, physicsClientId=client)
            lo_l = [min(u, v) for u, v in zip(lo_l, a, strict=True)]
            hi_l = [max(u, v) for u, v in zip(hi_l, b, strict=True)]
        return (lo_l[0], lo_l[1], lo_l[2]), (hi_l[0], hi_l[1], hi_l[2])
    pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=client)
    rot = np.asarray(pb.getMatrixFromQuaternion(orn), dtype=np.float64).reshape(3, 3)
    ext = np.abs(rot) @ np.asarray(spec.half, dtype=np.float64)
    return (
        (pos[0] - ext[0], pos[1] - ext[1], pos[2] - ext[2]),
        (pos[0] + ext[0], pos[1] + ext[1], pos[2] + ext[2]),
    )


def interior_frame(scene: Scene, container: str) -> tuple[float, float, float, float, Interior]:
    """World (centre x, centre y, floor z, rim z) and the usable floor of a container."""
    spec = scene.specs[container]
    interior = spec.interior
    assert interior is not None
    pos, _ = scene.pose(container)
    ext = scene.drawer_extension(container) if container in scene.drawers else 0.0
    _, hi = body_box(scene, container)
    rim = hi[2]
    if container in scene.drawers:
        # the tray's walls, not the carcass's top, are the rim of what the tray holds
        d = scene.drawers[container]
        _, tray_hi = pb.getAABB(d.body, d.tray_link, physicsClientId=scene.client)
        rim = tray_hi[2]
    return (
        pos[0] + interior.cx,
        pos[1] + interior.cy + ext,
        pos[2] + interior.floor_z,
        rim,
        interior,
    )


def _inside(scene: Scene, name: str, container: str, centre: Vec3, lowest: float) -> bool:
    cx, cy, floor, rim, interior = interior_frame(scene, container)
    if lowest >= rim or centre[2] < floor - 0.01:
        return False
    dx, dy = centre[0] - cx, centre[1] - cy
    if interior.round:
        return math.hypot(dx, dy) <= interior.hx + CONTAINER_MARGIN
    return abs(dx) <= interior.hx + CONTAINER_MARGIN and abs(dy) <= interior.hy + CONTAINER_MARGIN


def read_state(scene: Scene, held: str | None = None, robot: int | None = None) -> PhysicalState:
    """What every object rests on, from poses and contacts (see the module docstring)."""
    client = scene.client
    names = {b: n for n, b in scene.bodies.items()}
    containers = [n for n, s in scene.specs.items() if s.interior is not None]
    objects: dict[str, ObjectReading] = {}
    for name, body in scene.bodies.items():
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=client)
        rot = np.asarray(pb.getMatrixFromQuaternion(orn), dtype=np.float64).reshape(3, 3)
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(rot[2, 2])))))
        p: Vec3 = (float(pos[0]), float(pos[1]), float(pos[2]))
        if name in scene.drawers or name == held:
            tag: SupportTag = "table" if name in scene.drawers else "held"
            objects[name] = ObjectReading(name, tag, None, p, tilt)
            continue
        lo, _ = body_box(scene, name)
        inside = [c for c in containers if c != name and _inside(scene, name, c, p, lo[2])]
        if inside:
            objects[name] = ObjectReading(name, "in", inside[0], p, tilt)
            continue
        below: dict[str, float] = {}
        for c in pb.getContactPoints(bodyA=body, physicsClientId=client):
            other = int(c[2])
            if (robot is not None and other == robot) or other == body:
                continue
            if float(c[7][2]) < SUPPORT_NORMAL:  # the normal on the other body points up at it
                continue
            if other == scene.table:
                below["table"] = below.get("table", 0.0) + float(c[9]) + 1e-6
            elif other in names:
                oname = names[other]
                below[oname] = below.get(oname, 0.0) + float(c[9]) + 1e-6
        ref = max(below, key=lambda k: below[k]) if below else None
        if ref == "table":
            objects[name] = ObjectReading(name, "table", None, p, tilt)
        elif ref is not None:
            objects[name] = ObjectReading(name, "on", ref, p, tilt)
        elif p[2] < -0.05:
            objects[name] = ObjectReading(name, "floor", None, p, tilt)
        else:
            objects[name] = ObjectReading(name, "nothing", None, p, tilt)
    drawers = {
        n: DrawerReading(n, scene.drawer_extension(n), d.travel) for n, d in scene.drawers.items()
    }
    return PhysicalState(objects, drawers, held)
