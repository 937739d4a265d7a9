"""The simulator's view of the object catalog (:mod:`longvil.catalog`), and the table's layout.

The synthetic-task sampler's plausibility checks (free targets, containers big enough, stable
stacks), the PyBullet scene (:mod:`longvil.sim.scene`) and the demonstrator all read
:data:`SPECS` (built from the one catalog that perception reads too), so what the sampler accepts
is what the scene can hold.  No PyBullet here.

Frame (the published table frame, also the PyBullet world frame): metres, table top at z = 0,
front = +y (towards the camera), behind = −y (towards the demonstrator), left = −x, right = +x.
Every body's origin is the centre of its bounding box; it rests on the table at
z = :attr:`ObjectSpec.rest_z`.  Every object keeps yaw 0 (long vegetables lie along x), so a
sample's ``positions`` alone reproduce the scene.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from longvil.catalog import (
    ALIASES,
    OBJECTS,
    RGBA,
    CatalogObject,
    DrawerGeometry,
    Interior,
    ObjectKind,
    Shape,
)
from longvil.domain import canonical_name
from longvil.errors import ConfigError


@dataclass(frozen=True)
class ObjectSpec:
    """Geometry and role of one catalog object."""

    name: str
    kind: ObjectKind
    shape: Shape
    rgba: RGBA
    #: half extents of the axis-aligned bounding box at rest (yaw 0)
    half: tuple[float, float, float]
    mass: float
    #: something can be stacked on its top face
    flat_top: bool = False
    #: it can be put on top of another object
    stackable: bool = False
    #: the hand can pick it up
    movable: bool = True
    interior: Interior | None = None
    drawer: DrawerGeometry | None = None
    #: colour of a secondary part (stem, leaves, husk) or ``None``
    accent: RGBA | None = None

    @property
    def rest_z(self) -> float:
        """z of the origin when the object stands on the table."""
        return self.half[2]

    @property
    def height(self) -> float:
        return 2 * self.half[2]

    @property
    def footprint(self) -> tuple[float, float]:
        """Half extents (x, y) of what it covers on the table."""
        return self.half[0], self.half[1]

    @property
    def is_container(self) -> bool:
        return self.interior is not None and self.drawer is None


def _spec(o: CatalogObject) -> ObjectSpec:
    assert o.body is not None, o.name
    b = o.body
    return ObjectSpec(
        o.name, o.kind, b.mesh, b.rgba, o.half, b.mass, flat_top=b.flat_top,
        stackable=b.stackable, movable=b.movable, interior=b.interior, drawer=b.drawer,
        accent=b.accent,
    )  # fmt: skip


#: The simulator's view of the catalog (:data:`longvil.catalog.OBJECTS`): every object with a body.
SPECS: dict[str, ObjectSpec] = {n: _spec(o) for n, o in OBJECTS.items() if o.body is not None}

#: Where fixtures and free objects may stand (x0, y0, x1, y1): targets of relational places must
#: lie inside, with their whole footprint.
WORKSPACE: tuple[float, float, float, float] = (-0.43, -0.8, 0.43, -0.16)
#: Where the initial positions of movable objects are drawn (the published table frame).
INITIAL_REGION: tuple[float, float, float, float] = (-0.35, -0.73, 0.35, -0.22)
#: Gap kept between footprints on the table.
CLEARANCE = 0.008

#: Where the Panda's base stands (x, y): on the table's far edge, centred (:mod:`longvil.sim.robot`).
ARM_BASE_XY: tuple[float, float] = (0.0, -0.95)
#: The arm's reachable ring (m, distance in the table plane from :data:`ARM_BASE_XY`): the
#: Panda reaches every point of it with an upright gripper at every tool height the executor
#: uses (3 cm for a grasp up to 25 cm for a hover over a stack), with both finger axes.
#: ``benchmarks/execute_reach.py --radial`` measures it: everything is reached from 0.28 m to
#: 0.78 m at 3, 10, 18 and 25 cm; at 0.26 m a 25 cm hover already misses, at 0.80 m a grasp
#: misses.  The ring keeps 1–2 cm inside those bounds (a grasp is rarely dead centre).
REACH_MIN = 0.29
REACH_MAX = 0.76


def within_reach(x: float, y: float) -> bool:
    """Is (x, y) on the table inside the arm's reachable ring?"""
    d = math.hypot(x - ARM_BASE_XY[0], y - ARM_BASE_XY[1])
    return REACH_MIN <= d <= REACH_MAX


def rect_within_reach(rect: tuple[float, float, float, float]) -> bool:
    """Does the whole rectangle (x0, y0, x1, y1) lie inside the reachable ring?"""
    bx, by = ARM_BASE_XY
    far = max(math.hypot(x - bx, y - by) for x in (rect[0], rect[2]) for y in (rect[1], rect[3]))
    nx, ny = min(max(bx, rect[0]), rect[2]), min(max(by, rect[1]), rect[3])
    return math.hypot(nx - bx, ny - by) >= REACH_MIN and far <= REACH_MAX


#: Tallest stack (objects standing on each other, the bottom one included).
MAX_STACK = 3

#: The table: a plain slab whose top is z = 0.
TABLE_HALF: tuple[float, float, float] = (0.62, 0.5, 0.02)
TABLE_CENTRE: tuple[float, float] = (0.0, -0.47)


def spec_of(name: str) -> ObjectSpec:
    """The catalog entry of an object name (``ConfigError`` naming the catalog when unknown)."""
    key = canonical_name(name)
    key = ALIASES.get(key, key)
    spec = SPECS.get(key)
    if spec is None:
        known = ", ".join(sorted(SPECS))
        raise ConfigError(f"no simulation model for object {name!r} (the catalog has: {known})")
    return spec


def specs_of(names: Iterable[str]) -> dict[str, ObjectSpec]:
    return {n: spec_of(n) for n in names}


__all__ = [
    "ALIASES",
    "ARM_BASE_XY",
    "CLEARANCE",
    "INITIAL_REGION",
    "MAX_STACK",
    "REACH_MAX",
    "REACH_MIN",
    "RGBA",
    "SPECS",
    "TABLE_CENTRE",
    "TABLE_HALF",
    "WORKSPACE",
    "DrawerGeometry",
    "Interior",
    "ObjectSpec",
    "Shape",
    "rect_within_reach",
    "spec_of",
    "specs_of",
    "within_reach",
]
