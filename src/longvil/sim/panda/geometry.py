"""Pose arithmetic of the Panda's executor: rotations, quaternions, time laws, collision boxes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from longvil.sim._pybullet import pb
from longvil.sim.grasp import Rect
from longvil.sim.kinematics import Floats, Mat, axis_angle_matrix, rotation_error, transform

Vec3 = tuple[float, float, float]


def panda_urdf() -> Path:
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"


def quat_of(rot: Mat) -> list[float]:
    """Quaternion (x, y, z, w) of a rotation matrix."""
    m = rot
    tr = float(m[0, 0] + m[1, 1] + m[2, 2])
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = (
            0.25 * s,
            (m[2, 1] - m[1, 2]) / s,
            (m[0, 2] - m[2, 0]) / s,
            (m[1, 0] - m[0, 1]) / s,
        )
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x, y, z = (
            (m[2, 1] - m[1, 2]) / s,
            0.25 * s,
            (m[0, 1] + m[1, 0]) / s,
            (m[0, 2] + m[2, 0]) / s,
        )
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x, y, z = (
            (m[0, 2] - m[2, 0]) / s,
            (m[0, 1] + m[1, 0]) / s,
            0.25 * s,
            (m[1, 2] + m[2, 1]) / s,
        )
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x, y, z = (
            (m[1, 0] - m[0, 1]) / s,
            (m[0, 2] + m[2, 0]) / s,
            (m[1, 2] + m[2, 1]) / s,
            0.25 * s,
        )
    return [float(x), float(y), float(z), float(w)]


def matrix_of(quat: Floats) -> Mat:
    return np.asarray(pb.getMatrixFromQuaternion(list(quat)), dtype=np.float64).reshape(3, 3)


def pose_matrix(pos: Floats, quat: Floats) -> Mat:
    return transform(matrix_of(quat), pos)


def down_rotation(finger_axis: Floats, tilt: float = 0.0) -> Mat:
    """Tool orientation pointing down, fingers closing along the horizontal ``finger_axis``,
    tilted by ``tilt`` about that axis (the hand leans towards ``z × finger_axis``)."""
    y = np.asarray(finger_axis, dtype=np.float64)
    y = y / np.linalg.norm(y)
    z = np.array([0.0, 0.0, -1.0])
    x = np.cross(y, z)
    rot = np.column_stack([x, y, z])
    if tilt:
        c, s = math.cos(tilt), math.sin(tilt)
        # rotation about the tool's own y axis
        rot = rot @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return rot


def lean(rot: Mat) -> float:
    """Angle (rad) between the tool's approach axis and straight down."""
    return math.acos(max(-1.0, min(1.0, -float(rot[2, 2]))))


def yaw_of(rot: Mat) -> float:
    return math.atan2(float(rot[1, 0]), float(rot[0, 0]))


def collider_boxes(client: int, body: int, half: Floats | None = None) -> list[tuple[Rect, float]]:
    """World footprint (x0, y0, x1, y1) and top of each collision part of ``body``: boxes and
    cylinders exactly, a hull by the box of half extents ``half`` around its origin (PyBullet's
    own bounding boxes of hulls are centimetres too loose)."""
    out: list[tuple[Rect, float]] = []
    for link in range(-1, pb.getNumJoints(body, physicsClientId=client)):
        if link < 0:
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=client)
        else:
            s = pb.getLinkState(body, link, physicsClientId=client)
            pos, orn = s[0], s[1]
        frame = pose_matrix(pos, orn)
        for part in pb.getCollisionShapeData(body, link, physicsClientId=client):
            kind, dims = int(part[2]), part[3]
            if kind == pb.GEOM_BOX:
                half = np.asarray(dims[:3], dtype=np.float64) / 2
            elif kind == pb.GEOM_CYLINDER:
                half = np.array([dims[1], dims[1], dims[0] / 2])
            elif half is not None and link < 0:
                world = frame
                ext = np.abs(world[:3, :3]) @ np.asarray(half, dtype=np.float64)
                c = world[:3, 3]
                out.append(
                    (
                        (c[0] - ext[0], c[1] - ext[1], c[0] + ext[0], c[1] + ext[1]),
                        float(c[2] + ext[2]),
                    )
                )
                continue
            else:
                lo, hi = pb.getAABB(body, link, physicsClientId=client)
                out.append(((lo[0], lo[1], hi[0], hi[1]), float(hi[2])))
                continue
            local = pose_matrix(part[5], part[6])
            world = frame @ local
            ext = np.abs(world[:3, :3]) @ half
            c = world[:3, 3]
            out.append(
                ((c[0] - ext[0], c[1] - ext[1], c[0] + ext[0], c[1] + ext[1]), float(c[2] + ext[2]))
            )
    return out


def min_jerk(tau: float) -> tuple[float, float]:
    """Position and speed (per unit duration) of the minimum-jerk profile at τ ∈ [0, 1]."""
    t = min(max(tau, 0.0), 1.0)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    ds = 30 * t**2 - 60 * t**3 + 30 * t**4
    return s, ds


def slerp(a: Mat, b: Mat, t: float, long_way: bool = False) -> Mat:
    """``a`` turned a fraction ``t`` of the way to ``b`` (``long_way``: the other way round the
    same axis, a full turn less)."""
    vec = rotation_error(a, b)
    ang = float(np.linalg.norm(vec))
    if ang < 1e-9:
        return a
    turn = ang - 2.0 * math.pi if long_way else ang
    out: Mat = axis_angle_matrix(vec / ang, turn * t) @ a
    return out
