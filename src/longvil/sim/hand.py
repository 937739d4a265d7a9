"""A visible hand-and-forearm proxy in skin tones, the demonstrator's body in the videos.

The proxy is a set of visual-only PyBullet bodies — a palm, four two-segment fingers, a thumb, a
forearm and a dark sleeve — posed every frame from a :class:`HandPose`: the palm centre, how far
the fingers point down, how far they curl, and the shoulder the arm hangs from.  The elbow comes
from two-link inverse kinematics (the body leans in when the table is far away); the hand points
along the arm.

Colour: skin is RGB (224, 172, 140); with the renderer's shading it spans roughly (130–235,
100–180, 80–150), inside the usual skin ranges (YCrCb Cr ≈ 140–160, Cb ≈ 100–115).  Sizes are a
real adult's (palm 8.4 cm wide), so the hand is ≈ 50–80 px wide at 640×360.

Handedness: the rendered image is mirrored (see :mod:`longvil.sim.render`), so the proxy is built
as a *left* hand hanging from a shoulder at −x in the world; on screen it is a right hand coming
from the top left, as in the real recordings.  ``right_handed=False`` gives the other hand.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from longvil.sim._pybullet import pb
from longvil.sim.meshes import Mesh, ellipsoid, tube

Vec3 = tuple[float, float, float]

SKIN_RGBA = (0.878, 0.675, 0.549, 1.0)
SKIN_SHADE_RGBA = (0.83, 0.62, 0.5, 1.0)
SLEEVE_RGBA = (0.19, 0.19, 0.21, 1.0)

PALM_HALF = (0.042, 0.048, 0.015)
FINGER_RADIUS = 0.0085
FINGER_SEGMENTS = (0.046, 0.036)
FINGER_X = (-0.03, -0.01, 0.01, 0.03)
THUMB_SEGMENTS = (0.038, 0.03)
FOREARM_LENGTH = 0.27
UPPER_ARM_LENGTH = 0.31
WRIST_BACK = 0.05  # wrist behind the palm centre, along the fingers' direction

#: Where the hand waits, out of the picture, before it enters and after it leaves.
HOME_Y = -1.3
HOME_Z = 0.42


@dataclass(frozen=True)
class HandPose:
    """The proxy's pose: ``palm`` centre, ``pitch`` (rad the fingers point below horizontal),
    ``curl`` (0 open … 1 fist) and the ``shoulder`` the arm hangs from."""

    palm: Vec3
    pitch: float
    curl: float
    shoulder: Vec3


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else v


def _quat_from_axes(
    x: NDArray[np.float64], y: NDArray[np.float64], z: NDArray[np.float64]
) -> list[float]:
    """Quaternion (x, y, z, w) of the rotation whose columns are the given unit axes."""
    m = np.column_stack([x, y, z])
    tr = float(m[0, 0] + m[1, 1] + m[2, 2])
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    if m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        return [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    if m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        return [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
    return [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]


def _along_y(direction: NDArray[np.float64], up_hint: NDArray[np.float64]) -> list[float]:
    """Orientation mapping the body's +y onto ``direction`` (its +z as close to ``up_hint``)."""
    y = _unit(direction)
    x = np.cross(y, up_hint)
    if float(np.linalg.norm(x)) < 1e-6:
        x = np.cross(y, np.array([1.0, 0.0, 0.0]))
    x = _unit(x)
    z = np.cross(x, y)
    return _quat_from_axes(x, y, z)


def _rotate(v: NDArray[np.float64], axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """Rodrigues' rotation of ``v`` about unit ``axis``."""
    c, s = math.cos(angle), math.sin(angle)
    out: NDArray[np.float64] = (
        v * c + np.cross(axis, v) * s + axis * float(np.dot(axis, v)) * (1 - c)
    )
    return out


def elbow_position(
    shoulder: NDArray[np.float64], wrist: NDArray[np.float64], outward: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(shoulder, elbow) for a wrist position: two-link IK, elbow up and out; the shoulder leans
    towards the wrist when the arm would not reach."""
    l1, l2 = UPPER_ARM_LENGTH, FOREARM_LENGTH
    d_vec = wrist - shoulder
    d = float(np.linalg.norm(d_vec))
    reach = (l1 + l2) * 0.97
    if d > reach:
        shoulder = wrist - _unit(d_vec) * reach
        d_vec = wrist - shoulder
        d = reach
    u = _unit(d_vec)
    a = (l1 * l1 - l2 * l2 + d * d) / (2 * d)
    h = math.sqrt(max(l1 * l1 - a * a, 0.0))
    hint = np.array([outward, 0.0, 1.0])
    v = _unit(hint - u * float(np.dot(hint, u)))
    return shoulder, shoulder + u * a + v * h


class HandProxy:
    """The hand-and-forearm bodies in one PyBullet client."""

    def __init__(
        self, client: int, right_handed: bool = True, skin: Sequence[float] = SKIN_RGBA
    ) -> None:
        self.client = client
        self.right_handed = right_handed
        #: thumb side in the hand frame's x (mirrored image: +x on screen is the world's +x)
        self.thumb_side = 1.0 if right_handed else -1.0
        shade = [max(0.0, c * 0.95) for c in skin[:3]] + [1.0]
        self.palm = self._body(ellipsoid(*PALM_HALF, rings=8, segments=16), skin)
        self.fingers: list[tuple[int, int]] = []
        for _ in FINGER_X:
            a = self._body(self._segment(FINGER_SEGMENTS[0], FINGER_RADIUS), skin)
            b = self._body(self._segment(FINGER_SEGMENTS[1], FINGER_RADIUS * 0.92), shade)
            self.fingers.append((a, b))
        self.thumb = (
            self._body(self._segment(THUMB_SEGMENTS[0], FINGER_RADIUS * 1.15), skin),
            self._body(self._segment(THUMB_SEGMENTS[1], FINGER_RADIUS * 1.05), shade),
        )
        forearm = tube(
            lambda s: (0.0, s * FOREARM_LENGTH, 0.0),
            lambda s: 0.025 + 0.014 * s**0.8,
            rings=8,
            segments=14,
        )
        self.forearm = self._body(forearm, skin)
        upper = tube(lambda s: (0.0, s * UPPER_ARM_LENGTH, 0.0), lambda s: 0.046 + 0.008 * s, 6, 14)
        self.upper_arm = self._body(upper, SLEEVE_RGBA)
        self.bodies = [
            self.palm,
            *[b for pair in self.fingers for b in pair],
            *self.thumb,
            self.forearm,
            self.upper_arm,
        ]
        self.hide()

    @staticmethod
    def _segment(length: float, radius: float) -> Mesh:
        return tube(lambda s: (0.0, s * length, 0.0), lambda s: radius, rings=4, segments=10)

    def _body(self, mesh: Mesh, rgba: Sequence[float]) -> int:
        vis = pb.createVisualShape(
            pb.GEOM_MESH,
            vertices=mesh.vertices,
            indices=mesh.indices,
            normals=mesh.normals,
            rgbaColor=list(rgba),
            physicsClientId=self.client,
        )
        return int(pb.createMultiBody(0.0, -1, vis, [0.0, -5.0, -5.0], physicsClientId=self.client))

    def hide(self) -> None:
        for b in self.bodies:
            pb.resetBasePositionAndOrientation(
                b, [0.0, -5.0, -5.0], [0.0, 0.0, 0.0, 1.0], physicsClientId=self.client
            )

    def _place(self, body: int, pos: NDArray[np.float64], orn: Sequence[float]) -> None:
        pb.resetBasePositionAndOrientation(
            body, list(map(float, pos)), list(orn), physicsClientId=self.client
        )

    def frame(
        self, pose: HandPose
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The hand frame (x across the knuckles, y along the fingers, z out of the back)."""
        palm = np.asarray(pose.palm, dtype=np.float64)
        shoulder = np.asarray(pose.shoulder, dtype=np.float64)
        flat = palm - shoulder
        flat[2] = 0.0
        heading = _unit(flat) if float(np.linalg.norm(flat)) > 1e-6 else np.array([0.0, 1.0, 0.0])
        cp, sp = math.cos(pose.pitch), math.sin(pose.pitch)
        y = _unit(heading * cp + np.array([0.0, 0.0, -sp]))
        z = _unit(heading * sp + np.array([0.0, 0.0, cp]))
        x = np.cross(y, z)
        return x, y, z

    def set_pose(self, pose: HandPose) -> None:
        palm = np.asarray(pose.palm, dtype=np.float64)
        x, y, z = self.frame(pose)
        self._place(self.palm, palm, _quat_from_axes(x, y, z))
        curl = min(max(pose.curl, 0.0), 1.0)
        knuckle_y = PALM_HALF[1] * 0.82
        for i, (prox, dist) in enumerate(self.fingers):
            fx = FINGER_X[i] * self.thumb_side
            length_scale = 0.88 if i in (0, 3) else 1.0
            base = palm + x * fx + y * knuckle_y - z * 0.002
            a1 = 0.25 + 1.05 * curl
            d1 = _rotate(y, x, -a1)
            self._place(prox, base, _along_y(d1, z))
            mid = base + d1 * FINGER_SEGMENTS[0] * length_scale
            d2 = _rotate(y, x, -(a1 + 0.2 + 0.95 * curl))
            self._place(dist, mid, _along_y(d2, z))
        side = self.thumb_side
        t_base = palm + x * (side * PALM_HALF[0] * 0.8) - y * 0.012 - z * 0.006
        t_dir = _unit(x * side * (0.75 - 0.35 * curl) + y * 0.55 - z * (0.35 + 0.4 * curl))
        self._place(self.thumb[0], t_base, _along_y(t_dir, z))
        t_mid = t_base + t_dir * THUMB_SEGMENTS[0]
        t_dir2 = _unit(t_dir - x * side * (0.5 + 0.6 * curl) + y * 0.2)
        self._place(self.thumb[1], t_mid, _along_y(t_dir2, z))
        wrist = palm - y * WRIST_BACK
        outward = -0.6 * side
        shoulder, elbow = elbow_position(
            np.asarray(pose.shoulder, dtype=np.float64), wrist, outward
        )
        self._place(self.forearm, wrist, _along_y(elbow - wrist, np.array([0.0, 0.0, 1.0])))
        self._place(self.upper_arm, elbow, _along_y(shoulder - elbow, np.array([0.0, 0.0, 1.0])))
