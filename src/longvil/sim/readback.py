"""Reading the physical scene back as a symbolic state, and finding room inside containers.

:func:`read_supports` says, for every object of a simulated scene, what it rests on — from the
bodies' poses and contact points, not from what the program asked for:

* **inside** a container (bowl, box, or the drawer's tray at its current extension) when its centre
  lies over the container's usable floor (:class:`~longvil.sim.catalog.Interior`, 1 cm margin)
  and its lowest point is below the container's rim;
* **on top of** another object, or **on the table** (at its centre x, y), when that is what it
  leans on: contacts whose normal points up into the object (:data:`SUPPORT_NORMAL`), the one
  pressing hardest winning;
* on **the floor** after falling off the table, or on **nothing** (still moving, or held).

:func:`physical_state` turns that into a :class:`~longvil.world.strict.WorldState` (the drawer
open / closed from its joint) that :func:`~longvil.world.strict.state_differences` compares with
the strict world's prediction, the same way the benchmark compares two final states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from longvil.sim._pybullet import pb
from longvil.sim.catalog import Interior
from longvil.world.strict import Support, WorldState

if TYPE_CHECKING:
    from longvil.sim.robot import Robot
    from longvil.sim.scene import Scene

SupportTag = Literal["table", "on", "in", "held", "floor", "nothing"]
Vec3 = tuple[float, float, float]

#: a contact carries an object when its normal (on the other body) points up at least this much
SUPPORT_NORMAL = 0.5
#: an object's centre may stick out of a container's usable floor by this much
CONTAINER_MARGIN = 0.01
#: the drawer counts as open (closed) within this distance of fully open (closed)
DRAWER_STATE_TOLERANCE = 0.02
#: an object whose up axis leans more than this is reported as toppled
TOPPLED_DEG = 30.0


@dataclass(frozen=True)
class ObjectReading:
    name: str
    support: SupportTag
    ref: str | None
    position: Vec3
    tilt_deg: float

    @property
    def toppled(self) -> bool:
        return self.tilt_deg > TOPPLED_DEG

    def to_json(self) -> dict[str, object]:
        out: dict[str, object] = {"support": self.support}
        if self.ref is not None:
            out["ref"] = self.ref
        out["position"] = [round(v, 4) for v in self.position]
        if self.toppled:
            out["toppled"] = True
        return out


@dataclass(frozen=True)
class DrawerReading:
    name: str
    extension: float
    travel: float

    @property
    def state(self) -> Literal["open", "closed", "ajar"]:
        if self.extension >= self.travel - DRAWER_STATE_TOLERANCE:
            return "open"
        if self.extension <= DRAWER_STATE_TOLERANCE:
            return "closed"
        return "ajar"


@dataclass(frozen=True)
class PhysicalState:
    objects: dict[str, ObjectReading]
    drawers: dict[str, DrawerReading]
    held: str | None

    def world_state(self) -> WorldState:
        """As a strict-world state (what :func:`state_differences` compares)."""
        supports: dict[str, Support] = {}
        for name, r in self.objects.items():
            if r.support == "table":
                supports[name] = Support("table", None, r.position[0], r.position[1])
            elif r.support in ("on", "in"):
                supports[name] = Support("on" if r.support == "on" else "in", r.ref)
            elif r.support == "held":
                supports[name] = Support("on", "the gripper")
            elif r.support == "floor":
                supports[name] = Support("on", "the floor")
            else:
                supports[name] = Support("on", "nothing")
        for name in self.drawers:
            supports[name] = Support("table", None, *self.objects[name].position[:2])
        # a drawer that is ajar is neither open nor closed: report it as the opposite of closed
        drawers = {n: d.state != "closed" for n, d in self.drawers.items()}
        return WorldState(supports, self.held, drawers)

    def notes(self) -> list[str]:
        out = []
        for d in self.drawers.values():
            if d.state == "ajar":
                out.append(f"{d.name} is ajar ({d.extension:.3f} m of {d.travel:.3f} m out)")
        for r in self.objects.values():
            if r.toppled and r.name not in self.drawers:
                out.append(f"{r.name} toppled over ({r.tilt_deg:.0f}° from upright)")
        return out

    def to_json(self) -> dict[str, object]:
        return {
            "objects": {n: r.to_json() for n, r in self.objects.items()},
            "held": self.held,
            "drawers": {
                n: {"state": d.state, "extension": round(d.extension, 4)}
                for n, d in self.drawers.items()
            },
        }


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


def read_supports(robot: Robot) -> dict[str, tuple[str, str | None]]:
    held = robot.held.obj if robot.held is not None else None
    state = read_state(robot.scene, held, robot.body)
    return {n: (r.support, r.ref) for n, r in state.objects.items()}
