"""Triangle meshes for the catalog's bodies, generated in code (no mesh files to ship).

Every generator returns a :class:`Mesh` — vertex list, triangle index list and per-vertex normals —
in the form ``pybullet.createVisualShape(GEOM_MESH, vertices=..., indices=..., normals=...)`` takes.
Faces meant to look flat (prisms) get their own vertices and a face normal; curved surfaces
(lathes, tubes) share vertices with smooth normals.  Pure numpy: the sampler's size checks and the
tests use these meshes without PyBullet.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Vec3 = tuple[float, float, float]


@dataclass
class Mesh:
    vertices: list[list[float]] = field(default_factory=list)
    indices: list[int] = field(default_factory=list)
    normals: list[list[float]] = field(default_factory=list)

    def add_face(self, points: Sequence[Sequence[float]], normal: Sequence[float]) -> None:
        """A flat convex polygon (counter-clockwise seen from ``normal``), fan-triangulated."""
        base = len(self.vertices)
        for q in points:
            self.vertices.append([float(c) for c in q])
            self.normals.append([float(c) for c in normal])
        for k in range(1, len(points) - 1):
            self.indices.extend([base, base + k, base + k + 1])

    def extend(self, other: Mesh) -> None:
        base = len(self.vertices)
        self.vertices.extend(other.vertices)
        self.normals.extend(other.normals)
        self.indices.extend(i + base for i in other.indices)

    def array(self) -> NDArray[np.float64]:
        return np.asarray(self.vertices, dtype=np.float64).reshape(-1, 3)

    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        v = self.array()
        return v.min(axis=0), v.max(axis=0)

    @property
    def n_triangles(self) -> int:
        return len(self.indices) // 3


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else v


def extrude_z(polygon: Sequence[tuple[float, float]], height: float) -> Mesh:
    """A right prism: ``polygon`` (counter-clockwise, in x-y) extruded along z, centred on z = 0."""
    m = Mesh()
    h = height / 2
    m.add_face([(x, y, h) for x, y in polygon], (0.0, 0.0, 1.0))
    m.add_face([(x, y, -h) for x, y in reversed(polygon)], (0.0, 0.0, -1.0))
    n = len(polygon)
    for k in range(n):
        (x0, y0), (x1, y1) = polygon[k], polygon[(k + 1) % n]
        nrm = _unit(np.array([y1 - y0, -(x1 - x0), 0.0]))
        m.add_face([(x0, y0, -h), (x1, y1, -h), (x1, y1, h), (x0, y0, h)], tuple(nrm))
    return m


def extrude_y(polygon: Sequence[tuple[float, float]], depth: float) -> Mesh:
    """A prism whose cross-section ``polygon`` lies in the x-z plane, extruded along y."""
    m = extrude_z(polygon, depth)
    # (x, y, z) -> (x, z, y) is a reflection; swap the winding back by reflecting y as well.
    out = Mesh()
    for v, nrm in zip(m.vertices, m.normals, strict=True):
        out.vertices.append([v[0], -v[2], v[1]])
        out.normals.append([nrm[0], -nrm[2], nrm[1]])
    out.indices = list(m.indices)
    return out


def regular_polygon(n: int, radius: float, phase: float = 0.0) -> list[tuple[float, float]]:
    return [
        (
            radius * math.cos(phase + 2 * math.pi * k / n),
            radius * math.sin(phase + 2 * math.pi * k / n),
        )
        for k in range(n)
    ]


def lathe(profile: Sequence[tuple[float, float]], segments: int = 20) -> Mesh:
    """A surface of revolution about z from a profile of (radius, z) points, smooth-shaded.

    The profile is walked in order; its outward side is on the right of the direction of travel
    (walk bottom → top on the outside, top → bottom on the inside).
    """
    m = Mesh()
    pts = [(float(r), float(z)) for r, z in profile]
    n_prof = len(pts)
    for i, (r, z) in enumerate(pts):
        a, b = pts[max(i - 1, 0)], pts[min(i + 1, n_prof - 1)]
        dr, dz = b[0] - a[0], b[1] - a[1]
        nr, nz = dz, -dr
        length = math.hypot(nr, nz) or 1.0
        nr, nz = nr / length, nz / length
        for k in range(segments):
            th = 2 * math.pi * k / segments
            c, s = math.cos(th), math.sin(th)
            m.vertices.append([r * c, r * s, z])
            m.normals.append([nr * c, nr * s, nz])
    for i in range(n_prof - 1):
        for k in range(segments):
            i0 = i * segments + k
            i1 = i * segments + (k + 1) % segments
            i2 = (i + 1) * segments + k
            i3 = (i + 1) * segments + (k + 1) % segments
            m.indices.extend([i0, i1, i3, i0, i3, i2])
    return m


def tube(
    centre: Callable[[float], Sequence[float]],
    radius: Callable[[float], float],
    rings: int = 16,
    segments: int = 14,
    up: Vec3 = (0.0, 0.0, 1.0),
) -> Mesh:
    """A closed tube swept along ``centre(s)``, ``s`` in [0, 1], with radius ``radius(s)``.

    The ends are closed with a cap vertex, so a radius that tapers towards the ends gives a smooth
    closed body (banana, chili, carrot, corn, eggplant).
    """
    m = Mesh()
    ss = np.linspace(0.0, 1.0, rings)
    cs = np.array([np.asarray(centre(float(s)), dtype=np.float64) for s in ss])
    upv = np.asarray(up, dtype=np.float64)
    ring_start: list[int] = []
    for i, s in enumerate(ss):
        t = _unit(cs[min(i + 1, rings - 1)] - cs[max(i - 1, 0)])
        side = _unit(np.cross(upv, t))
        if float(np.linalg.norm(side)) < 1e-9:
            side = np.array([1.0, 0.0, 0.0])
        top = np.cross(t, side)
        r = float(radius(float(s)))
        ring_start.append(len(m.vertices))
        for k in range(segments):
            th = 2 * math.pi * k / segments
            d = math.cos(th) * side + math.sin(th) * top
            m.vertices.append(list(cs[i] + r * d))
            m.normals.append(list(d))
    for i in range(rings - 1):
        for k in range(segments):
            i0 = ring_start[i] + k
            i1 = ring_start[i] + (k + 1) % segments
            i2 = ring_start[i + 1] + k
            i3 = ring_start[i + 1] + (k + 1) % segments
            m.indices.extend([i0, i1, i3, i0, i3, i2])
    for end, ring in ((0, ring_start[0]), (rings - 1, ring_start[-1])):
        t = _unit(cs[min(end + 1, rings - 1)] - cs[max(end - 1, 0)])
        outward = -t if end == 0 else t
        tip = len(m.vertices)
        m.vertices.append(list(cs[end] + outward * 0.35 * float(radius(float(ss[end])))))
        m.normals.append(list(outward))
        for k in range(segments):
            a, b = ring + k, ring + (k + 1) % segments
            if end == 0:
                m.indices.extend([tip, b, a])
            else:
                m.indices.extend([tip, a, b])
    return m


def box_mesh(half: Sequence[float], centre: Sequence[float] = (0.0, 0.0, 0.0)) -> Mesh:
    """An axis-aligned box, flat-shaded."""
    hx, hy, hz = (float(v) for v in half)
    cx, cy, cz = (float(v) for v in centre)
    m = Mesh()

    def pt(sx: int, sy: int, sz: int) -> tuple[float, float, float]:
        return (cx + sx * hx, cy + sy * hy, cz + sz * hz)

    m.add_face([pt(1, -1, -1), pt(1, 1, -1), pt(1, 1, 1), pt(1, -1, 1)], (1, 0, 0))
    m.add_face([pt(-1, 1, -1), pt(-1, -1, -1), pt(-1, -1, 1), pt(-1, 1, 1)], (-1, 0, 0))
    m.add_face([pt(1, 1, -1), pt(-1, 1, -1), pt(-1, 1, 1), pt(1, 1, 1)], (0, 1, 0))
    m.add_face([pt(-1, -1, -1), pt(1, -1, -1), pt(1, -1, 1), pt(-1, -1, 1)], (0, -1, 0))
    m.add_face([pt(-1, -1, 1), pt(1, -1, 1), pt(1, 1, 1), pt(-1, 1, 1)], (0, 0, 1))
    m.add_face([pt(-1, 1, -1), pt(1, 1, -1), pt(1, -1, -1), pt(-1, -1, -1)], (0, 0, -1))
    return m


def translated(mesh: Mesh, offset: Sequence[float]) -> Mesh:
    ox, oy, oz = (float(v) for v in offset)
    out = Mesh(
        [[v[0] + ox, v[1] + oy, v[2] + oz] for v in mesh.vertices],
        list(mesh.indices),
        [list(n) for n in mesh.normals],
    )
    return out


def ellipsoid(a: float, b: float, c: float, rings: int = 10, segments: int = 16) -> Mesh:
    """An ellipsoid with semi-axes (a, b, c) along (x, y, z), smooth-shaded."""
    m = Mesh()
    for i in range(rings + 1):
        phi = -math.pi / 2 + math.pi * i / rings
        for k in range(segments):
            th = 2 * math.pi * k / segments
            ux, uy, uz = math.cos(phi) * math.cos(th), math.cos(phi) * math.sin(th), math.sin(phi)
            m.vertices.append([a * ux, b * uy, c * uz])
            m.normals.append(list(_unit(np.array([ux / a, uy / b, uz / c]))))
    for i in range(rings):
        for k in range(segments):
            p = i * segments + k
            q = i * segments + (k + 1) % segments
            r = (i + 1) * segments + k
            s = (i + 1) * segments + (k + 1) % segments
            m.indices.extend([p, q, s, p, s, r])
    return m
