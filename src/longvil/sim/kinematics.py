"""Kinematics of a serial arm read from its URDF: forward kinematics, Jacobian, inverse kinematics.

Pure numpy and independent of any PyBullet client: the planner asks "which joint angles put the
tool here?" without touching the simulated robot (PyBullet's own IK works *on* the live body and
ignores joint limits).  :func:`load_chain` reads the joints from the robot's base link to a tool
link; :meth:`Chain.solve` is damped least squares with joint limits, a null-space pull towards a
rest posture and several seeds, and says how far from the target its best answer stays.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

Mat = NDArray[np.float64]
#: a point, direction or joint vector: a sequence or an array of floats
Floats = Sequence[float] | NDArray[np.floating[Any]]
Vec = NDArray[np.float64]


def rpy_matrix(roll: float, pitch: float, yaw: float) -> Mat:
    """URDF convention: R = Rz(yaw) · Ry(pitch) · Rx(roll)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def transform(rot: Mat, pos: Floats) -> Mat:
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = pos
    return t


def axis_angle_matrix(axis: Floats, angle: float) -> Mat:
    a = np.asarray(axis, dtype=np.float64)
    a = a / np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    out: Mat = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)
    return out


def rotation_error(current: Mat, target: Mat) -> Vec:
    """Rotation vector (world frame) that turns ``current`` into ``target``."""
    r = target @ current.T
    cos = max(-1.0, min(1.0, (float(np.trace(r)) - 1.0) / 2.0))
    angle = math.acos(cos)
    if angle < 1e-9:
        return np.zeros(3)
    if math.pi - angle < 1e-6:
        w, v = np.linalg.eigh((r + np.eye(3)) / 2.0)
        out: Vec = v[:, int(np.argmax(w))] * angle
        return out
    vec = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    res: Vec = vec / (2.0 * math.sin(angle)) * angle
    return res


def tilted_target(current: Mat, target: Mat, free_tilt: float) -> Mat:
    """``target`` tilted towards ``current`` by as much of the angle between their z axes (the
    tool's approach axis) as ``free_tilt`` allows: the orientation an IK with a free tilt of
    the approach axis aims at.  The turn about the approach axis stays that of ``target``."""
    if free_tilt <= 0.0:
        return target
    zc, zt = current[:, 2], target[:, 2]
    axis = np.cross(zt, zc)
    s = float(np.linalg.norm(axis))
    if s < 1e-9:
        return target
    angle = math.atan2(s, float(zt @ zc))
    out: Mat = axis_angle_matrix(axis / s, min(angle, free_tilt)) @ target
    return out


@dataclass(frozen=True)
class Joint:
    name: str
    kind: str  # revolute | prismatic | fixed
    origin: Mat  # 4x4, parent link frame → joint frame
    axis: Vec
    lower: float
    upper: float


@dataclass(frozen=True)
class IKResult:
    q: Vec
    position_error: float  # metres
    rotation_error: float  # radians

    def within(self, pos_tol: float, rot_tol: float) -> bool:
        return self.position_error <= pos_tol and self.rotation_error <= rot_tol


class Chain:
    """The joints from a base link to a tool link; ``q`` holds the movable ones, in order."""

    def __init__(self, joints: Sequence[Joint], base: Mat | None = None) -> None:
        self.joints = list(joints)
        self.base = np.eye(4) if base is None else np.asarray(base, dtype=np.float64)
        self.movable = [j for j in self.joints if j.kind != "fixed"]
        self.lower = np.array([j.lower for j in self.movable])
        self.upper = np.array([j.upper for j in self.movable])

    @property
    def dof(self) -> int:
        return len(self.movable)

    def clamp(self, q: Vec) -> Vec:
        out: Vec = np.clip(q, self.lower, self.upper)
        return out

    def frames(self, q: Floats) -> tuple[Mat, list[tuple[Vec, Vec]]]:
        """Tool pose (4x4, world) and, per movable joint, its world (position, axis)."""
        t = self.base.copy()
        axes: list[tuple[Vec, Vec]] = []
        k = 0
        for j in self.joints:
            t = t @ j.origin
            if j.kind == "fixed":
                continue
            axis_w = t[:3, :3] @ j.axis
            axes.append((t[:3, 3].copy(), axis_w))
            if j.kind == "revolute":
                t = t @ transform(axis_angle_matrix(j.axis, float(q[k])), (0.0, 0.0, 0.0))
            else:
                t = t @ transform(np.eye(3), j.axis * float(q[k]))
            k += 1
        return t, axes

    def forward(self, q: Floats) -> Mat:
        return self.frames(q)[0]

    def jacobian(self, q: Floats) -> tuple[Mat, Mat]:
        """Tool pose and the 6×n geometric Jacobian (linear rows first), both in the world frame."""
        tool, axes = self.frames(q)
        p = tool[:3, 3]
        jac = np.zeros((6, self.dof))
        for i, (origin, axis) in enumerate(axes):
            if self.movable[i].kind == "revolute":
                jac[:3, i] = np.cross(axis, p - origin)
                jac[3:, i] = axis
            else:
                jac[:3, i] = axis
        return tool, jac

    def _descend(
        self,
        q0: Vec,
        pos: Vec,
        rot: Mat,
        rest: Vec | None,
        iterations: int,
        pos_tol: float,
        rot_tol: float,
        free_tilt: float = 0.0,
    ) -> IKResult:
        q = self.clamp(q0.copy())
        best = IKResult(q, math.inf, math.inf)
        damping = 0.02
        # Orientation errors count as much as ~0.25 m of position per radian: both converge.
        w_rot = 0.25
        for _ in range(iterations):
            tool, jac = self.jacobian(q)
            e_pos = pos - tool[:3, 3]
            e_rot = rotation_error(tool[:3, :3], tilted_target(tool[:3, :3], rot, free_tilt))
            ep, er = float(np.linalg.norm(e_pos)), float(np.linalg.norm(e_rot))
            if ep + w_rot * er < best.position_error + w_rot * best.rotation_error:
                best = IKResult(q.copy(), ep, er)
            if ep <= pos_tol * 0.2 and er <= rot_tol * 0.2:
                break
            err = np.concatenate([e_pos, w_rot * e_rot])
            jw = jac.copy()
            jw[3:] *= w_rot
            jjt = jw @ jw.T + damping**2 * np.eye(6)
            pinv = jw.T @ np.linalg.inv(jjt)
            dq = pinv @ err
            if rest is not None:
                null = np.eye(self.dof) - pinv @ jw
                dq = dq + null @ (0.1 * (rest - q))
            step = float(np.max(np.abs(dq)))
            if step > 0.2:
                dq *= 0.2 / step
            q = self.clamp(q + dq)
        return best

    def solve(
        self,
        position: Floats,
        rotation: Mat,
        seeds: Sequence[Floats],
        rest: Floats | None = None,
        pos_tol: float = 0.002,
        rot_tol: float = 0.02,
        iterations: int = 120,
        free_tilt: float = 0.0,
    ) -> IKResult:
        """Joint angles that put the tool at ``position`` with orientation ``rotation``.

        ``free_tilt`` (radians) lets the tool's approach axis (its z) lean up to that far from
        ``rotation``'s at no cost (the turn about it is still held); the rotation error is then
        measured from the nearest orientation inside that cone (:func:`tilted_target`).
        Seeds are tried in order; the first solution within tolerance wins (so a seed near the
        current posture gives a nearby, continuous answer), else the closest miss is returned —
        check :meth:`IKResult.within`.
        """
        pos = np.asarray(position, dtype=np.float64)
        rest_v = None if rest is None else np.asarray(rest, dtype=np.float64)
        best: IKResult | None = None
        for seed in seeds:
            res = self._descend(
                np.asarray(seed, dtype=np.float64),
                pos,
                rotation,
                rest_v,
                iterations,
                pos_tol,
                rot_tol,
                free_tilt,
            )
            if res.within(pos_tol, rot_tol):
                return res
            if best is None or (
                res.position_error + 0.25 * res.rotation_error
                < best.position_error + 0.25 * best.rotation_error
            ):
                best = res
        assert best is not None
        return best


def _floats(text: str | None, default: str) -> list[float]:
    return [float(v) for v in (text or default).split()]


def load_chain(urdf: str | Path, tool_link: str, base: Mat | None = None) -> Chain:
    """The joints of ``urdf`` from its root link to ``tool_link``."""
    root = ET.parse(str(urdf)).getroot()
    by_child: dict[str, ET.Element] = {}
    for j in root.findall("joint"):
        child = j.find("child")
        if child is not None:
            by_child[child.attrib["link"]] = j
    chain: list[Joint] = []
    link = tool_link
    while link in by_child:
        el = by_child[link]
        origin = el.find("origin")
        xyz = _floats(origin.attrib.get("xyz") if origin is not None else None, "0 0 0")
        rpy = _floats(origin.attrib.get("rpy") if origin is not None else None, "0 0 0")
        axis_el = el.find("axis")
        axis = _floats(axis_el.attrib.get("xyz") if axis_el is not None else None, "1 0 0")
        limit = el.find("limit")
        lower = float(limit.attrib.get("lower", "0")) if limit is not None else 0.0
        upper = float(limit.attrib.get("upper", "0")) if limit is not None else 0.0
        kind = el.attrib["type"]
        if kind == "continuous":
            kind, lower, upper = "revolute", -math.pi, math.pi
        axis_v = np.asarray(axis, dtype=np.float64)
        if kind != "fixed":
            axis_v = axis_v / np.linalg.norm(axis_v)
        chain.append(
            Joint(el.attrib["name"], kind, transform(rpy_matrix(*rpy), xyz), axis_v, lower, upper)
        )
        parent = el.find("parent")
        assert parent is not None
        link = parent.attrib["link"]
    if not chain:
        raise ValueError(f"{urdf}: no joint chain leads to link {tool_link!r}")
    return Chain(list(reversed(chain)), base)
