"""One catalog of sizes, colours and physical roles for the 14 LongVILBench objects.

The synthetic-task sampler's plausibility checks (free targets, containers big enough, stable
stacks), the PyBullet scene (:mod:`longvil.sim.scene`) and the demonstrator all read this table, so
what the sampler accepts is what the scene can hold.  No PyBullet here.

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
from enum import StrEnum

from longvil.domain import CATALOG, ObjectKind, canonical_name
from longvil.errors import ConfigError

RGBA = tuple[float, float, float, float]


class Shape(StrEnum):
    CYLINDER = "cylinder"
    CUBOID = "cuboid"
    HEXAGONAL_PRISM = "hexagonalprism"
    TRIANGULAR_PRISM = "triangularprism"
    CUBE = "cube"
    BOWL = "bowl"
    BOX = "box"
    DRAWER = "drawer"
    BANANA = "banana"
    CARROT = "carrot"
    CHILI = "chili"
    CORN = "corn"
    EGGPLANT = "eggplant"
    TOMATO = "tomato"


@dataclass(frozen=True)
class Interior:
    """The usable inside of a container, relative to the container's origin.

    ``round``: a bowl (``hx == hy`` is the usable radius); otherwise a rectangle of half extents
    (``hx``, ``hy``).  Contents rest with their bottom at ``floor_z``; ``max_height`` is the tallest
    content that fits (the drawer must still close over it).
    """

    hx: float
    hy: float
    floor_z: float
    max_height: float
    round: bool = False
    #: centre of the usable area relative to the origin (the drawer's: relative to the closed tray)
    cx: float = 0.0
    cy: float = 0.0


@dataclass(frozen=True)
class DrawerGeometry:
    """A drawer unit: a carcass (base) and one tray on a prismatic joint along +y.

    The tray slides out towards the camera (+y) by up to ``travel``; its handle is on the tray's
    front panel (the +y face).  All offsets are relative to the unit's origin (the carcass centre).
    """

    carcass_half: tuple[float, float, float]
    wall: float
    tray_half: tuple[float, float, float]
    tray_centre: tuple[float, float, float]
    travel: float
    handle_half: tuple[float, float, float]
    handle_offset: tuple[float, float, float]
    interior: Interior

    def handle_position(self, extension: float) -> tuple[float, float, float]:
        """The handle's centre relative to the unit origin, the tray pulled out by ``extension``."""
        x, y, z = self.handle_offset
        return (x, y + extension, z)

    def open_footprint(self) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1) relative to the origin: the floor the unit and its open tray cover."""
        hx, hy, _ = self.carcass_half
        return (-hx, -hy, hx, self.handle_offset[1] + self.handle_half[1] + self.travel)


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


_BOWL_HALF = (0.068, 0.068, 0.025)
_BOX_HALF = (0.068, 0.068, 0.035)
_BOX_WALL = 0.005

# The tray's usable floor is the part that clears the carcass when the drawer is open.
_DRAWER = DrawerGeometry(
    carcass_half=(0.095, 0.08, 0.045),
    wall=0.007,
    tray_half=(0.085, 0.072, 0.03),
    tray_centre=(0.0, 0.004, -0.008),
    travel=0.12,
    handle_half=(0.032, 0.007, 0.006),
    handle_offset=(0.0, 0.087, 0.0),
    interior=Interior(hx=0.078, hy=0.05, floor_z=-0.033, max_height=0.055, cy=0.018),
)

SPECS: dict[str, ObjectSpec] = {
    s.name: s
    for s in (
        ObjectSpec(
            "red cylinder", ObjectKind.BLOCK, Shape.CYLINDER, (0.86, 0.09, 0.10, 1.0),
            (0.024, 0.024, 0.03), 0.04, flat_top=True, stackable=True,
        ),
        ObjectSpec(
            "green cuboid", ObjectKind.BLOCK, Shape.CUBOID, (0.42, 0.78, 0.16, 1.0),
            (0.036, 0.022, 0.022), 0.05, flat_top=True, stackable=True,
        ),
        ObjectSpec(
            "blue hexagonalprism", ObjectKind.BLOCK, Shape.HEXAGONAL_PRISM, (0.16, 0.36, 0.86, 1.0),
            (0.026, 0.0225, 0.025), 0.04, flat_top=True, stackable=True,
        ),
        ObjectSpec(
            "purple triangularprism", ObjectKind.BLOCK, Shape.TRIANGULAR_PRISM,
            (0.52, 0.18, 0.72, 1.0), (0.03, 0.0225, 0.0175), 0.03, flat_top=False, stackable=True,
        ),
        ObjectSpec(
            "orange cube", ObjectKind.BLOCK, Shape.CUBE, (1.0, 0.48, 0.05, 1.0),
            (0.025, 0.025, 0.025), 0.05, flat_top=True, stackable=True,
        ),
        ObjectSpec(
            "white bowl", ObjectKind.CONTAINER, Shape.BOWL, (0.97, 0.97, 0.96, 1.0), _BOWL_HALF, 0.15,
            movable=False,
            interior=Interior(hx=0.055, hy=0.055, floor_z=-0.019, max_height=0.08, round=True),
        ),
        ObjectSpec(
            "blue box", ObjectKind.CONTAINER, Shape.BOX, (0.12, 0.42, 0.85, 1.0), _BOX_HALF, 0.2,
            movable=False,
            interior=Interior(
                hx=_BOX_HALF[0] - _BOX_WALL, hy=_BOX_HALF[1] - _BOX_WALL,
                floor_z=-_BOX_HALF[2] + _BOX_WALL, max_height=0.08,
            ),
        ),
        ObjectSpec(
            "drawer", ObjectKind.DRAWER, Shape.DRAWER, (0.45, 0.24, 0.04, 1.0), _DRAWER.carcass_half,
            2.0, movable=False, interior=_DRAWER.interior, drawer=_DRAWER,
            accent=(0.16, 0.16, 0.17, 1.0),
        ),
        ObjectSpec(
            "banana", ObjectKind.VEGETABLE, Shape.BANANA, (0.96, 0.83, 0.22, 1.0),
            (0.062, 0.026, 0.017), 0.08, accent=(0.3, 0.3, 0.1, 1.0),
        ),
        ObjectSpec(
            "carrot", ObjectKind.VEGETABLE, Shape.CARROT, (0.98, 0.45, 0.08, 1.0),
            (0.058, 0.019, 0.019), 0.06, accent=(0.22, 0.55, 0.16, 1.0),
        ),
        ObjectSpec(
            "chili", ObjectKind.VEGETABLE, Shape.CHILI, (0.82, 0.06, 0.07, 1.0),
            (0.05, 0.02, 0.014), 0.03, accent=(0.2, 0.5, 0.14, 1.0),
        ),
        ObjectSpec(
            "corn", ObjectKind.VEGETABLE, Shape.CORN, (0.98, 0.82, 0.3, 1.0),
            (0.056, 0.022, 0.022), 0.08, accent=(0.45, 0.66, 0.25, 1.0),
        ),
        ObjectSpec(
            "eggplant", ObjectKind.VEGETABLE, Shape.EGGPLANT, (0.36, 0.12, 0.42, 1.0),
            (0.052, 0.028, 0.028), 0.09, accent=(0.2, 0.45, 0.15, 1.0),
        ),
        ObjectSpec(
            "tomato", ObjectKind.VEGETABLE, Shape.TOMATO, (0.88, 0.1, 0.08, 1.0),
            (0.028, 0.028, 0.023), 0.07, accent=(0.18, 0.45, 0.14, 1.0),
        ),
    )
}  # fmt: skip

# Colours keep clear of skin chromaticity (r−g > 0.035, 0.26 ≤ g ≤ 0.37, b ≥ 0.10 of R+G+B): the
# hand is found by its colour.  Hence the drawer's walnut stain is saturated (b < 0.06).

#: The published name ``box`` is the blue box.
ALIASES: dict[str, str] = {"box": "blue box"}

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


def _check_catalog() -> None:
    for name, spec in SPECS.items():
        entry = CATALOG[name]
        assert entry.kind is spec.kind, name


_check_catalog()
