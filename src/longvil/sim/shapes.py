"""The look and the collision geometry of every catalog object, as plain data.

:func:`body_model` turns an :class:`~longvil.sim.catalog.ObjectSpec` into a :class:`BodyModel`: a
main-colour mesh, an optional accent mesh (stem, leaves, husk) and the collision primitives, all in
the body's frame (origin at the bounding-box centre).  The drawer unit has three parts
(:func:`drawer_model`).  :mod:`longvil.sim.scene` hands these to PyBullet; the tests check them
against the catalog sizes without PyBullet.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

from longvil.sim.catalog import DrawerGeometry, ObjectSpec, Shape
from longvil.sim.meshes import (
    Mesh,
    box_mesh,
    extrude_y,
    extrude_z,
    lathe,
    regular_polygon,
    translated,
    tube,
)

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Collider:
    """One collision primitive in the body frame: a box (``half``), a cylinder (``radius``,
    ``length`` along z) or a convex hull of ``points``."""

    kind: Literal["box", "cylinder", "hull"]
    pos: Vec3 = (0.0, 0.0, 0.0)
    half: Vec3 = (0.0, 0.0, 0.0)
    radius: float = 0.0
    length: float = 0.0
    points: tuple[Vec3, ...] = ()


@dataclass
class BodyModel:
    visual: Mesh
    colliders: list[Collider]
    accent: Mesh | None = None
    #: primitive visual (``cylinder``/``box``) when a PyBullet primitive renders better than a mesh
    primitive: Collider | None = None


@dataclass
class DrawerModel:
    carcass: Mesh
    carcass_colliders: list[Collider]
    tray: Mesh
    tray_colliders: list[Collider]
    handle: Mesh
    handle_half: Vec3
    tray_centre: Vec3
    extra: dict[str, float] = field(default_factory=dict)


def _hull(mesh: Mesh) -> Collider:
    pts = tuple((float(v[0]), float(v[1]), float(v[2])) for v in mesh.vertices)
    return Collider("hull", points=pts)


def _boxes(parts: list[tuple[Vec3, Vec3]]) -> tuple[Mesh, list[Collider]]:
    mesh = Mesh()
    cols: list[Collider] = []
    for half, pos in parts:
        mesh.extend(box_mesh(half, pos))
        cols.append(Collider("box", pos=pos, half=half))
    return mesh, cols


def body_model(spec: ObjectSpec) -> BodyModel:
    """Meshes and colliders of a (non-drawer) catalog object."""
    hx, hy, hz = spec.half
    shape = spec.shape
    if shape is Shape.CYLINDER:
        prim = Collider("cylinder", radius=hx, length=2 * hz)
        mesh = lathe([(hx, -hz), (hx, hz)], 28)
        rim = regular_polygon(28, hx)
        mesh.add_face([(x, y, hz) for x, y in rim], (0.0, 0.0, 1.0))
        mesh.add_face([(x, y, -hz) for x, y in reversed(rim)], (0.0, 0.0, -1.0))
        return BodyModel(mesh, [prim])
    if shape in (Shape.CUBOID, Shape.CUBE):
        prim = Collider("box", half=(hx, hy, hz))
        return BodyModel(box_mesh((hx, hy, hz)), [prim], primitive=prim)
    if shape is Shape.HEXAGONAL_PRISM:
        mesh = extrude_z(regular_polygon(6, hx), 2 * hz)
        return BodyModel(mesh, [_hull(mesh)])
    if shape is Shape.TRIANGULAR_PRISM:
        mesh = extrude_y([(-hx, -hz), (hx, -hz), (0.0, hz)], 2 * hy)
        return BodyModel(mesh, [_hull(mesh)])
    if shape is Shape.BOWL:
        return _bowl(spec)
    if shape is Shape.BOX:
        return _open_box(spec)
    vegetables = {
        Shape.BANANA: _banana,
        Shape.CARROT: _carrot,
        Shape.CHILI: _chili,
        Shape.CORN: _corn,
        Shape.EGGPLANT: _eggplant,
        Shape.TOMATO: _tomato,
    }
    if shape in vegetables:
        return _fit(vegetables[shape](spec), spec.half)
    raise ValueError(f"no body model for shape {shape}")  # pragma: no cover - drawer handled apart


def _fit(model: BodyModel, half: Vec3) -> BodyModel:
    """Centre and scale a model so that its bounding box (accent included) is exactly ``half``:
    the catalog's sizes are then the rendered and the colliding sizes."""
    parts = [model.visual] + ([model.accent] if model.accent is not None else [])
    lo = [min(p.bounds()[0][i] for p in parts) for i in range(3)]
    hi = [max(p.bounds()[1][i] for p in parts) for i in range(3)]
    centre = [(a + b) / 2 for a, b in zip(lo, hi, strict=True)]
    scale = [h / max((b - a) / 2, 1e-9) for h, a, b in zip(half, lo, hi, strict=True)]

    def fit(mesh: Mesh) -> Mesh:
        out = Mesh(indices=list(mesh.indices))
        for v, n in zip(mesh.vertices, mesh.normals, strict=True):
            out.vertices.append([(v[i] - centre[i]) * scale[i] for i in range(3)])
            nn = [n[i] / scale[i] for i in range(3)]
            norm = math.sqrt(sum(c * c for c in nn)) or 1.0
            out.normals.append([c / norm for c in nn])
        return out

    visual = fit(model.visual)
    accent = fit(model.accent) if model.accent is not None else None
    return BodyModel(visual, [_hull(visual)], accent=accent)


# -- containers -------------------------------------------------------------------------------


def _bowl(spec: ObjectSpec) -> BodyModel:
    """A bowl with a flat floor as wide as its usable interior and walls flaring to the rim;
    colliders: a floor disc and a ring of wall slabs tilted like the wall."""
    r_rim, _, hz = spec.half
    assert spec.interior is not None
    wall, floor = 0.005, 0.006
    r_base = spec.interior.hx + wall + 0.001
    profile = [
        (0.0, -hz),
        (r_base, -hz),
        (r_base + 0.45 * (r_rim - r_base), -hz + 0.55 * 2 * hz),
        (r_rim, hz),
        (r_rim - wall, hz),
        (r_base - wall + 0.45 * (r_rim - r_base), -hz + 0.58 * 2 * hz),
        (r_base - wall, -hz + floor),
        (0.0, -hz + floor),
    ]
    mesh = lathe(profile, 28)
    cols = [Collider("cylinder", pos=(0.0, 0.0, -hz + floor / 2), radius=r_base, length=floor)]
    n = 16
    r_c = (r_rim + r_base) / 2 - wall / 2
    slant = math.hypot(r_rim - r_base, 2 * hz)
    seg = 2 * math.pi * r_rim / n
    for k in range(n):
        th = 2 * math.pi * k / n
        cols.append(
            Collider(
                "box",
                pos=(r_c * math.cos(th), r_c * math.sin(th), 0.0),
                half=(seg / 2 * 1.1, wall / 2, slant / 2),
            )
        )
    return BodyModel(mesh, cols)


def bowl_wall_orientations(model: BodyModel, spec: ObjectSpec) -> list[Vec3]:
    """Euler angles (roll, pitch, yaw) of each wall slab of a bowl model (after the floor)."""
    r_rim, _, hz = spec.half
    assert spec.interior is not None
    r_base = spec.interior.hx + 0.005 + 0.001
    tilt = math.atan2(r_rim - r_base, 2 * hz)
    return [(tilt, 0.0, math.atan2(c.pos[1], c.pos[0]) + math.pi / 2) for c in model.colliders[1:]]


def _open_box(spec: ObjectSpec) -> BodyModel:
    hx, hy, hz = spec.half
    w = 0.005
    parts: list[tuple[Vec3, Vec3]] = [
        ((hx, hy, w / 2), (0.0, 0.0, -hz + w / 2)),
        ((w / 2, hy, hz), (hx - w / 2, 0.0, 0.0)),
        ((w / 2, hy, hz), (-hx + w / 2, 0.0, 0.0)),
        ((hx - w, w / 2, hz), (0.0, hy - w / 2, 0.0)),
        ((hx - w, w / 2, hz), (0.0, -hy + w / 2, 0.0)),
    ]
    mesh, cols = _boxes(parts)
    return BodyModel(mesh, cols)


# -- vegetables -------------------------------------------------------------------------------


def _arc(chord: float, sag: float, z: float = 0.0) -> Callable[[float], Vec3]:
    """Centre line of a gentle arc along x bulging towards +y by ``sag`` at the middle."""

    def c(s: float) -> Vec3:
        x = (s - 0.5) * chord
        y = sag * (1.0 - (2 * s - 1.0) ** 2) - sag / 2
        return (x, y, z)

    return c


def _ray(x0: float, dx: float, dy: float, length: float, z: float = 0.0) -> Callable[[float], Vec3]:
    """A straight centre line from (x0, 0, z) along (dx, dy), rising slightly."""

    def c(s: float) -> Vec3:
        return (x0 + dx * length * s, dy * length * s, z + 0.004 * s)

    return c


def _const(r: float) -> Callable[[float], float]:
    def f(s: float) -> float:
        return r

    return f


def _banana(spec: ObjectSpec) -> BodyModel:
    hx, hy, hz = spec.half
    chord, sag = 2 * hx * 0.94, 2 * hy - 2 * hz
    centre = _arc(chord, sag)

    def radius(s: float) -> float:
        return float(hz * (0.35 + 0.65 * math.sin(math.pi * s) ** 0.6))

    mesh = tube(centre, radius, rings=18, segments=12)
    x0, y0, _ = centre(0.0)
    stem = translated(tube(lambda s: (-0.012 * s, 0.0, 0.0), lambda s: 0.0045, 4, 8), (x0, y0, 0.0))
    return BodyModel(mesh, [_hull(mesh)], accent=stem)


def _carrot(spec: ObjectSpec) -> BodyModel:
    hx, _, hz = spec.half
    body_len = 2 * hx * 0.82
    x_top = -hx + 2 * hx * 0.18

    def radius(s: float) -> float:
        return max(0.002, hz * (1.0 - s) ** 0.8) if s > 0.04 else hz * 0.8

    mesh = tube(lambda s: (x_top + s * body_len, 0.0, 0.0), radius, rings=14, segments=14)
    leaves = Mesh()
    length = 2 * hx * 0.2
    for ang in (-0.35, 0.0, 0.35):
        leaves.extend(
            tube(_ray(x_top, -math.cos(ang), math.sin(ang), length), _const(0.0035), 4, 6)
        )
    return BodyModel(mesh, [_hull(mesh)], accent=leaves)


def _chili(spec: ObjectSpec) -> BodyModel:
    hx, hy, hz = spec.half
    centre = _arc(2 * hx * 0.86, 2 * hy - 2 * hz)

    def radius(s: float) -> float:
        return max(
            0.0015,
            float(hz * (1.0 - s**1.4) * (0.75 + 0.25 * math.sin(math.pi * min(1.0, 3 * s)))),
        )

    mesh = tube(centre, radius, rings=16, segments=12)
    x0, y0, _ = centre(0.0)
    stem = translated(
        tube(lambda s: (-0.014 * s, 0.0, 0.003 * s), lambda s: 0.004, 4, 8), (x0, y0, 0.0)
    )
    return BodyModel(mesh, [_hull(mesh)], accent=stem)


def _corn(spec: ObjectSpec) -> BodyModel:
    hx, _, hz = spec.half
    length = 2 * hx * 0.8
    x0 = -hx + 2 * hx * 0.2

    def radius(s: float) -> float:
        return hz * (0.55 + 0.45 * math.sin(math.pi * (0.15 + 0.7 * s)))

    mesh = tube(lambda s: (x0 + s * length, 0.0, 0.0), radius, rings=14, segments=14)
    husk = tube(
        lambda s: (x0 - 2 * hx * 0.2 * s + 0.006, 0.0, 0.0),
        lambda s: hz * 0.75 * (1.0 - 0.7 * s),
        5,
        10,
    )
    return BodyModel(mesh, [_hull(mesh)], accent=husk)


def _eggplant(spec: ObjectSpec) -> BodyModel:
    hx, _, hz = spec.half
    length = 2 * hx * 0.86
    x0 = -hx + 2 * hx * 0.14

    def radius(s: float) -> float:
        bulb = float(math.sin(math.pi * min(1.0, 0.2 + 0.8 * s)) ** 0.5)
        return float(hz * (0.45 + 0.55 * s**0.7) * max(bulb, 0.25))

    mesh = tube(lambda s: (x0 + s * length, 0.0, 0.0), radius, rings=16, segments=14)
    cap = tube(
        lambda s: (x0 + 0.004 - 2 * hx * 0.14 * s, 0.0, 0.0),
        lambda s: hz * 0.55 * (1.0 - 0.75 * s),
        5,
        10,
    )
    return BodyModel(mesh, [_hull(mesh)], accent=cap)


def _tomato(spec: ObjectSpec) -> BodyModel:
    r, _, hz = spec.half
    profile = [(0.0, -hz)]
    for k in range(1, 12):
        t = -math.pi / 2 + math.pi * k / 12
        profile.append((r * math.cos(t), hz * math.sin(t)))
    profile.append((0.0, hz))
    mesh = lathe(profile, 22)
    cap = Mesh()
    for k in range(5):
        ang = 2 * math.pi * k / 5
        sepal = _ray(0.0, math.cos(ang), math.sin(ang), 0.011, z=hz - 0.001)
        cap.extend(tube(sepal, _const(0.003), 3, 6))
    return BodyModel(mesh, [_hull(mesh)], accent=cap)


# -- the drawer unit --------------------------------------------------------------------------


def drawer_model(geom: DrawerGeometry) -> DrawerModel:
    """Carcass (open at +y), tray (floor, walls, front panel) and handle of a drawer unit."""
    hx, hy, hz = geom.carcass_half
    w = geom.wall
    carcass_parts: list[tuple[Vec3, Vec3]] = [
        ((hx, hy, w / 2), (0.0, 0.0, hz - w / 2)),
        ((hx, hy, w / 2), (0.0, 0.0, -hz + w / 2)),
        ((w / 2, hy, hz - w), (hx - w / 2, 0.0, 0.0)),
        ((w / 2, hy, hz - w), (-hx + w / 2, 0.0, 0.0)),
        ((hx - w, w / 2, hz - w), (0.0, -hy + w / 2, 0.0)),
    ]
    carcass, carcass_cols = _boxes(carcass_parts)
    tx, ty, tz = geom.tray_half
    tw = 0.005
    front_half: Vec3 = (hx - 0.003, 0.006, hz - 0.003)
    # Tray parts relative to the tray link origin (= tray_centre in the unit frame).
    cy = geom.tray_centre
    front_y = hy - front_half[1] - cy[1]
    tray_parts: list[tuple[Vec3, Vec3]] = [
        ((tx, ty, tw / 2), (0.0, 0.0, -tz + tw / 2)),
        ((tw / 2, ty, tz), (tx - tw / 2, 0.0, 0.0)),
        ((tw / 2, ty, tz), (-tx + tw / 2, 0.0, 0.0)),
        ((tx, tw / 2, tz), (0.0, -ty + tw / 2, 0.0)),
        (front_half, (0.0, front_y, -cy[2])),
    ]
    tray, tray_cols = _boxes(tray_parts)
    handle = box_mesh(geom.handle_half)
    return DrawerModel(
        carcass,
        carcass_cols,
        tray,
        tray_cols,
        handle,
        geom.handle_half,
        geom.tray_centre,
    )
