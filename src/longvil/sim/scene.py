"""PyBullet bodies for the LongVILBench catalog: the scene a task's ``positions`` describe.

:func:`build_scene` puts a table (top at z = 0), and one body per object of a task, into a
PyBullet client, in the published table frame unchanged (front = +y, left = −x; see
:mod:`longvil.sim.render` for why the *image* is mirrored instead).  Bodies are physics-valid —
masses, collision shapes (convex hulls; compound walls for the bowl, the open box and the drawer)
— so a robot can act on them; the demonstrator animates them kinematically.

The drawer unit is one multibody: a static carcass (base), the tray on a prismatic joint along +y
(:attr:`DrawerBody.joint`, 0 = closed … :attr:`DrawerBody.travel` = open) and the handle, a fixed
link on the tray's front panel (:attr:`DrawerBody.handle_link`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from longvil.sim._pybullet import pb
from longvil.sim.catalog import (
    TABLE_CENTRE,
    TABLE_HALF,
    Interior,
    ObjectSpec,
    Shape,
    spec_of,
)
from longvil.sim.meshes import Mesh
from longvil.sim.shapes import Collider, body_model, bowl_wall_orientations, drawer_model
from longvil.tasks import TaskSample

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
IDENTITY: Quat = (0.0, 0.0, 0.0, 1.0)

TABLE_RGBA = (0.87, 0.88, 0.87, 1.0)
FLOOR_RGBA = (0.42, 0.42, 0.43, 1.0)


@dataclass(frozen=True)
class DrawerBody:
    """Handles of a drawer unit's multibody."""

    body: int
    joint: int
    tray_link: int
    handle_link: int
    travel: float


@dataclass
class Scene:
    """The bodies of one task in one PyBullet client."""

    client: int
    table: int
    floor: int | None
    bodies: dict[str, int]
    specs: dict[str, ObjectSpec]
    drawers: dict[str, DrawerBody] = field(default_factory=dict)

    # -- poses --------------------------------------------------------------------------------

    def set_pose(
        self, name: str, position: Sequence[float], orientation: Sequence[float] = IDENTITY
    ) -> None:
        pb.resetBasePositionAndOrientation(
            self.bodies[name], list(position), list(orientation), physicsClientId=self.client
        )

    def pose(self, name: str) -> tuple[Vec3, Quat]:
        pos, orn = pb.getBasePositionAndOrientation(self.bodies[name], physicsClientId=self.client)
        return (pos[0], pos[1], pos[2]), (orn[0], orn[1], orn[2], orn[3])

    def rest_position(self, name: str, x: float, y: float) -> Vec3:
        """Where ``name``'s origin is when it stands on the table at (x, y)."""
        return (x, y, self.specs[name].rest_z)

    # -- the drawer ---------------------------------------------------------------------------

    def set_drawer(self, name: str, extension: float) -> None:
        """Slide the tray of drawer ``name`` to ``extension`` metres (clamped to [0, travel])."""
        d = self.drawers[name]
        ext = min(max(extension, 0.0), d.travel)
        pb.resetJointState(d.body, d.joint, ext, 0.0, physicsClientId=self.client)

    def drawer_extension(self, name: str) -> float:
        d = self.drawers[name]
        return float(pb.getJointState(d.body, d.joint, physicsClientId=self.client)[0])

    def handle_position(self, name: str) -> Vec3:
        """World position of the drawer handle's centre."""
        d = self.drawers[name]
        state = pb.getLinkState(d.body, d.handle_link, physicsClientId=self.client)
        p = state[4]
        return (p[0], p[1], p[2])

    def interior(self, name: str) -> Interior:
        interior = self.specs[name].interior
        if interior is None:
            raise KeyError(f"{name!r} is not a container")
        return interior

    def remove(self) -> None:
        for body in [
            self.table,
            *self.bodies.values(),
            *([self.floor] if self.floor is not None else []),
        ]:
            pb.removeBody(body, physicsClientId=self.client)


# --------------------------------------------------------------------------------------------
# Building


def _visual(client: int, mesh: Mesh, rgba: Sequence[float]) -> int:
    vid = pb.createVisualShape(
        pb.GEOM_MESH,
        vertices=mesh.vertices,
        indices=mesh.indices,
        normals=mesh.normals,
        rgbaColor=list(rgba),
        physicsClientId=client,
    )
    if vid < 0:  # pragma: no cover - PyBullet failure
        raise RuntimeError("createVisualShape failed")
    return int(vid)


def _primitive_visual(client: int, prim: Collider, rgba: Sequence[float]) -> int:
    if prim.kind == "box":
        return int(
            pb.createVisualShape(
                pb.GEOM_BOX,
                halfExtents=list(prim.half),
                rgbaColor=list(rgba),
                physicsClientId=client,
            )
        )
    return int(
        pb.createVisualShape(
            pb.GEOM_CYLINDER,
            radius=prim.radius,
            length=prim.length,
            rgbaColor=list(rgba),
            physicsClientId=client,
        )
    )


def _collision(
    client: int, colliders: Sequence[Collider], eulers: Sequence[Vec3] | None = None
) -> int:
    """One collision shape; ``eulers`` orient the compound's parts after the first."""
    if len(colliders) == 1:
        c = colliders[0]
        if c.kind == "hull":
            return int(
                pb.createCollisionShape(
                    pb.GEOM_MESH, vertices=[list(p) for p in c.points], physicsClientId=client
                )
            )
        if c.kind == "box":
            return int(
                pb.createCollisionShape(
                    pb.GEOM_BOX,
                    halfExtents=list(c.half),
                    collisionFramePosition=list(c.pos),
                    physicsClientId=client,
                )
            )
        return int(
            pb.createCollisionShape(
                pb.GEOM_CYLINDER,
                radius=c.radius,
                height=c.length,
                collisionFramePosition=list(c.pos),
                physicsClientId=client,
            )
        )
    types, halves, radii, lengths, poss, orns = [], [], [], [], [], []
    for i, c in enumerate(colliders):
        if c.kind == "hull":  # pragma: no cover - compound hulls are not used
            raise ValueError("compound collision shapes take boxes and cylinders only")
        types.append(pb.GEOM_BOX if c.kind == "box" else pb.GEOM_CYLINDER)
        halves.append(list(c.half))
        radii.append(c.radius)
        lengths.append(c.length)
        poss.append(list(c.pos))
        euler: Vec3 = (0.0, 0.0, 0.0)
        if eulers is not None and i > 0:
            euler = eulers[i - 1]
        orns.append(list(pb.getQuaternionFromEuler(list(euler))))
    return int(
        pb.createCollisionShapeArray(
            shapeTypes=types,
            halfExtents=halves,
            radii=radii,
            lengths=lengths,
            collisionFramePositions=poss,
            collisionFrameOrientations=orns,
            physicsClientId=client,
        )
    )


def _fixed_links(n: int) -> dict[str, Any]:
    return {
        "linkInertialFramePositions": [[0.0, 0.0, 0.0]] * n,
        "linkInertialFrameOrientations": [[0.0, 0.0, 0.0, 1.0]] * n,
        "linkOrientations": [[0.0, 0.0, 0.0, 1.0]] * n,
    }


def create_body(client: int, spec: ObjectSpec, position: Sequence[float]) -> int | DrawerBody:
    """One catalog object as a PyBullet body at ``position`` (origin = bounding-box centre)."""
    if spec.shape is Shape.DRAWER:
        return _create_drawer(client, spec, position)
    model = body_model(spec)
    if model.primitive is not None:
        vis = _primitive_visual(client, model.primitive, spec.rgba)
    else:
        vis = _visual(client, model.visual, spec.rgba)
    eulers = bowl_wall_orientations(model, spec) if spec.shape is Shape.BOWL else None
    col = _collision(client, model.colliders, eulers)
    if model.accent is None or spec.accent is None:
        body = pb.createMultiBody(spec.mass, col, vis, list(position), physicsClientId=client)
    else:
        acc = _visual(client, model.accent, spec.accent)
        body = pb.createMultiBody(
            spec.mass,
            col,
            vis,
            list(position),
            linkMasses=[0.002],
            linkCollisionShapeIndices=[-1],
            linkVisualShapeIndices=[acc],
            linkPositions=[[0.0, 0.0, 0.0]],
            linkParentIndices=[0],
            linkJointTypes=[pb.JOINT_FIXED],
            linkJointAxis=[[0.0, 0.0, 1.0]],
            physicsClientId=client,
            **_fixed_links(1),
        )
    pb.changeDynamics(body, -1, lateralFriction=0.9, physicsClientId=client)
    return int(body)


def _create_drawer(client: int, spec: ObjectSpec, position: Sequence[float]) -> DrawerBody:
    geom = spec.drawer
    assert geom is not None
    model = drawer_model(geom)
    accent = spec.accent or (0.15, 0.15, 0.15, 1.0)
    carcass_vis = _visual(client, model.carcass, spec.rgba)
    carcass_col = _collision(client, model.carcass_colliders)
    tray_vis = _visual(client, model.tray, spec.rgba)
    tray_col = _collision(client, model.tray_colliders)
    handle_vis = _visual(client, model.handle, accent)
    handle_col = _collision(client, [Collider("box", half=model.handle_half)])
    hx, hy, hz = geom.handle_offset
    tx, ty, tz = geom.tray_centre
    body = pb.createMultiBody(
        0.0,
        carcass_col,
        carcass_vis,
        list(position),
        linkMasses=[0.3, 0.02],
        linkCollisionShapeIndices=[tray_col, handle_col],
        linkVisualShapeIndices=[tray_vis, handle_vis],
        linkPositions=[[tx, ty, tz], [hx - tx, hy - ty, hz - tz]],
        linkParentIndices=[0, 1],
        linkJointTypes=[pb.JOINT_PRISMATIC, pb.JOINT_FIXED],
        linkJointAxis=[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        physicsClientId=client,
        **_fixed_links(2),
    )
    pb.changeDynamics(
        body, 0, jointLowerLimit=0.0, jointUpperLimit=geom.travel, physicsClientId=client
    )
    return DrawerBody(int(body), joint=0, tray_link=0, handle_link=1, travel=geom.travel)


def _layout(
    layout: TaskSample | Mapping[str, Sequence[float]],
) -> tuple[dict[str, tuple[float, float]], bool | None]:
    if isinstance(layout, TaskSample):
        return {n: (p.x, p.y) for n, p in layout.positions.items()}, layout.drawer_open
    return {n: (float(p[0]), float(p[1])) for n, p in layout.items()}, None


def build_scene(
    client: int,
    layout: TaskSample | Mapping[str, Sequence[float]],
    *,
    drawer_open: bool | None = None,
    floor: bool = True,
    gravity: bool = True,
) -> Scene:
    """The table and one body per object of ``layout`` (a task, or name → (x, y[, z])).

    Objects stand on the table at their (x, y) (z comes from the catalog, not from the file); a
    drawer starts open when ``drawer_open`` (default: the task's ``pre_action_sequences``).
    Unknown object names raise :class:`~longvil.errors.ConfigError` naming the catalog.
    """
    positions, task_open = _layout(layout)
    is_open = drawer_open if drawer_open is not None else bool(task_open)
    specs = {name: spec_of(name) for name in positions}
    if gravity:
        pb.setGravity(0.0, 0.0, -9.81, physicsClientId=client)
    table_vis = pb.createVisualShape(
        pb.GEOM_BOX,
        halfExtents=list(TABLE_HALF),
        rgbaColor=list(TABLE_RGBA),
        physicsClientId=client,
    )
    table_col = pb.createCollisionShape(
        pb.GEOM_BOX, halfExtents=list(TABLE_HALF), physicsClientId=client
    )
    table = int(
        pb.createMultiBody(
            0.0,
            table_col,
            table_vis,
            [TABLE_CENTRE[0], TABLE_CENTRE[1], -TABLE_HALF[2]],
            physicsClientId=client,
        )
    )
    pb.changeDynamics(table, -1, lateralFriction=0.9, physicsClientId=client)
    floor_body: int | None = None
    if floor:
        fvis = pb.createVisualShape(
            pb.GEOM_BOX,
            halfExtents=[3.0, 3.0, 0.01],
            rgbaColor=list(FLOOR_RGBA),
            physicsClientId=client,
        )
        floor_body = int(
            pb.createMultiBody(0.0, -1, fvis, [0.0, -0.5, -0.76], physicsClientId=client)
        )
    scene = Scene(client, table, floor_body, {}, specs)
    for name, (x, y) in positions.items():
        spec = specs[name]
        made = create_body(client, spec, (x, y, spec.rest_z))
        if isinstance(made, DrawerBody):
            scene.bodies[name] = made.body
            scene.drawers[name] = made
            scene.set_drawer(name, made.travel if is_open else 0.0)
        else:
            scene.bodies[name] = made
    return scene


def yaw_quaternion(yaw: float) -> Quat:
    h = yaw / 2
    return (0.0, 0.0, math.sin(h), math.cos(h))
