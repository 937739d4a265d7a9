"""The one catalog of the LongVILBench objects: what each is, what it looks like, how big it is.

Every table of object knowledge reads this module — the symbolic kernel (:mod:`longvil.domain`:
kinds, colour words, shapes), the offline vision backend (:mod:`longvil.perception.objects`:
physical size and silhouette cues) and the simulator (:mod:`longvil.sim.catalog`: bodies,
colours, masses, interiors, the drawer's geometry) — so a size is written once and what the
sampler places, the renderer draws and perception expects are the same object.

Pure data: dataclasses and enums, nothing heavy (no PyBullet, no OpenCV, no numpy), so the pure
kernel can import it.

Frame (the published table frame, also the PyBullet world frame): metres, table top at z = 0,
front = +y (towards the camera), behind = −y, left = −x, right = +x.  Every body's origin is the
centre of its bounding box; half extents are along x, y, z at yaw 0 (long vegetables lie along x).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

RGBA = tuple[float, float, float, float]


class ObjectKind(StrEnum):
    BLOCK = "block"
    CONTAINER = "container"
    DRAWER = "drawer"
    VEGETABLE = "vegetable"


class Shape(StrEnum):
    """The simulator's mesh of an object (:mod:`longvil.sim.shapes`)."""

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
class Silhouette:
    """How the object's coloured silhouette looks to a camera about 55° above the table —
    measured on the rendered objects (0 = derive from the physical size)."""

    #: width (m) of the silhouette at its bottom row, which is what a camera measures (thin tips,
    #: stems and leaves fall out of a colour mask; side faces and rims add to it)
    seen_width: float = 0.0
    #: width / height of the silhouette's bounding box
    seen_aspect: float = 0.0
    #: area / convex hull area
    solidity: float = 0.96
    #: area / bounding box area
    fill: float = 0.85
    #: bent (a banana), so its silhouette fills little of its box
    curved: bool = False
    #: round in plan view (bowl, tomato, glass)
    round: bool = False


@dataclass(frozen=True)
class Body:
    """What the simulator builds for the object (:mod:`longvil.sim.scene`)."""

    mesh: Shape
    rgba: RGBA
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


@dataclass(frozen=True)
class CatalogObject:
    """A known object: its kind, the colour word a person would use, its shape word, its
    physical size, its silhouette and (where the simulator has one) its body."""

    name: str
    kind: ObjectKind
    color: str
    shape: str
    #: half extents (m) of the axis-aligned bounding box at rest (yaw 0)
    half: tuple[float, float, float]
    silhouette: Silhouette = Silhouette()
    body: Body | None = None

    @property
    def size(self) -> tuple[float, float, float]:
        """Full extents (m): width along x, depth along y, height."""
        return (2 * self.half[0], 2 * self.half[1], 2 * self.half[2])

    @property
    def is_container(self) -> bool:
        """Something can be put into it (a container or the drawer)."""
        return self.kind in (ObjectKind.CONTAINER, ObjectKind.DRAWER)


_BOWL_HALF = (0.068, 0.068, 0.025)
_BOX_HALF = (0.068, 0.068, 0.035)
_BOX_WALL = 0.005

# The tray's usable floor is the part that clears the carcass when the drawer is open.
DRAWER_GEOMETRY = DrawerGeometry(
    carcass_half=(0.095, 0.08, 0.045),
    wall=0.007,
    tray_half=(0.085, 0.072, 0.03),
    tray_centre=(0.0, 0.004, -0.008),
    travel=0.12,
    handle_half=(0.032, 0.007, 0.006),
    handle_offset=(0.0, 0.087, 0.0),
    interior=Interior(hx=0.078, hy=0.05, floor_z=-0.033, max_height=0.055, cy=0.018),
)

# Colours keep clear of skin chromaticity (r−g > 0.035, 0.26 ≤ g ≤ 0.37, b ≥ 0.10 of R+G+B): the
# hand is found by its colour.  Hence the drawer's walnut stain is saturated (b < 0.06).
# Silhouette cues: (seen_width, seen_aspect, solidity, fill) measured on rendered frames.

#: The 14 objects of LongVILBench (plus ``glass``, which appears in published task files and has
#: no simulator body), by canonical name.
OBJECTS: dict[str, CatalogObject] = {
    o.name: o
    for o in (
        CatalogObject(
            "red cylinder", ObjectKind.BLOCK, "red", "cylinder", (0.024, 0.024, 0.03),
            Silhouette(0.054, 0.75, 0.96, 0.81),
            Body(Shape.CYLINDER, (0.86, 0.09, 0.10, 1.0), 0.04, flat_top=True, stackable=True),
        ),
        CatalogObject(
            "green cuboid", ObjectKind.BLOCK, "green", "cuboid", (0.036, 0.022, 0.022),
            Silhouette(0.081, 1.27, 0.98, 0.95),
            Body(Shape.CUBOID, (0.42, 0.78, 0.16, 1.0), 0.05, flat_top=True, stackable=True),
        ),
        CatalogObject(
            "blue hexagonalprism", ObjectKind.BLOCK, "blue", "hexagonal prism",
            (0.026, 0.0225, 0.025), Silhouette(0.061, 0.93, 0.96, 0.73),
            Body(Shape.HEXAGONAL_PRISM, (0.16, 0.36, 0.86, 1.0), 0.04, flat_top=True,
                 stackable=True),
        ),
        CatalogObject(
            "purple triangularprism", ObjectKind.BLOCK, "purple", "triangular prism",
            (0.03, 0.0225, 0.0175), Silhouette(0.06, 1.09, 0.97, 0.85),
            Body(Shape.TRIANGULAR_PRISM, (0.52, 0.18, 0.72, 1.0), 0.03, flat_top=False,
                 stackable=True),
        ),
        CatalogObject(
            "orange cube", ObjectKind.BLOCK, "orange", "cube", (0.025, 0.025, 0.025),
            Silhouette(0.061, 0.87, 0.97, 0.91),
            Body(Shape.CUBE, (1.0, 0.48, 0.05, 1.0), 0.05, flat_top=True, stackable=True),
        ),
        CatalogObject(
            "white bowl", ObjectKind.CONTAINER, "white", "bowl", _BOWL_HALF,
            Silhouette(0.11, 1.2, 0.98, 0.77, round=True),
            Body(Shape.BOWL, (0.97, 0.97, 0.96, 1.0), 0.15, movable=False,
                 interior=Interior(hx=0.055, hy=0.055, floor_z=-0.019, max_height=0.08,
                                   round=True)),
        ),
        CatalogObject(
            "blue box", ObjectKind.CONTAINER, "blue", "box", _BOX_HALF,
            Silhouette(0.171, 1.15, 0.98, 0.87),
            Body(Shape.BOX, (0.12, 0.42, 0.85, 1.0), 0.2, movable=False,
                 interior=Interior(hx=_BOX_HALF[0] - _BOX_WALL, hy=_BOX_HALF[1] - _BOX_WALL,
                                   floor_z=-_BOX_HALF[2] + _BOX_WALL, max_height=0.08)),
        ),
        CatalogObject(
            "drawer", ObjectKind.DRAWER, "brown", "drawer", DRAWER_GEOMETRY.carcass_half,
            Silhouette(0.237, 1.29, 0.96, 0.86),
            Body(Shape.DRAWER, (0.45, 0.24, 0.04, 1.0), 2.0, movable=False,
                 interior=DRAWER_GEOMETRY.interior, drawer=DRAWER_GEOMETRY,
                 accent=(0.16, 0.16, 0.17, 1.0)),
        ),
        CatalogObject(
            "banana", ObjectKind.VEGETABLE, "yellow", "banana", (0.062, 0.026, 0.017),
            Silhouette(0.118, 2.47, 0.91, 0.71, curved=True),
            Body(Shape.BANANA, (0.96, 0.83, 0.22, 1.0), 0.08, accent=(0.3, 0.3, 0.1, 1.0)),
        ),
        CatalogObject(
            "carrot", ObjectKind.VEGETABLE, "orange", "carrot", (0.058, 0.019, 0.019),
            Silhouette(0.094, 2.45, 0.93, 0.65),
            Body(Shape.CARROT, (0.98, 0.45, 0.08, 1.0), 0.06, accent=(0.22, 0.55, 0.16, 1.0)),
        ),
        CatalogObject(
            "chili", ObjectKind.VEGETABLE, "red", "chili", (0.05, 0.02, 0.014),
            Silhouette(0.076, 2.18, 0.82, 0.60),
            Body(Shape.CHILI, (0.82, 0.06, 0.07, 1.0), 0.03, accent=(0.2, 0.5, 0.14, 1.0)),
        ),
        CatalogObject(
            "corn", ObjectKind.VEGETABLE, "yellow", "corn", (0.056, 0.022, 0.022),
            Silhouette(0.099, 2.18, 0.96, 0.87),
            Body(Shape.CORN, (0.98, 0.82, 0.3, 1.0), 0.08, accent=(0.45, 0.66, 0.25, 1.0)),
        ),
        CatalogObject(
            "eggplant", ObjectKind.VEGETABLE, "purple", "eggplant", (0.052, 0.028, 0.028),
            Silhouette(0.088, 1.67, 0.97, 0.82),
            Body(Shape.EGGPLANT, (0.36, 0.12, 0.42, 1.0), 0.09, accent=(0.2, 0.45, 0.15, 1.0)),
        ),
        CatalogObject(
            "tomato", ObjectKind.VEGETABLE, "red", "tomato", (0.028, 0.028, 0.023),
            Silhouette(0.057, 1.14, 0.84, 0.67, round=True),
            Body(Shape.TOMATO, (0.88, 0.1, 0.08, 1.0), 0.07, accent=(0.18, 0.45, 0.14, 1.0)),
        ),
        CatalogObject(
            "glass", ObjectKind.CONTAINER, "white", "glass", (0.035, 0.035, 0.05),
            Silhouette(round=True),
        ),
    )
}  # fmt: skip

#: Shape words with no catalog object of their own: a plain 5 cm block.
GENERIC_SHAPES: dict[str, CatalogObject] = {
    "block": CatalogObject(
        "block", ObjectKind.BLOCK, "unknown", "block", (0.025, 0.025, 0.025),
        Silhouette(0.058, 1.0, 0.96, 0.85),
    ),
}  # fmt: skip
#: What an object of unknown shape is taken to be: a 5 cm block, silhouette from its size.
UNKNOWN_OBJECT = CatalogObject(
    "unknown", ObjectKind.BLOCK, "unknown", "block", (0.025, 0.025, 0.025)
)

#: Published names that mean a catalog object: ``box`` is the blue box.
ALIASES: dict[str, str] = {"box": "blue box"}


__all__ = [
    "ALIASES",
    "DRAWER_GEOMETRY",
    "GENERIC_SHAPES",
    "OBJECTS",
    "RGBA",
    "UNKNOWN_OBJECT",
    "Body",
    "CatalogObject",
    "DrawerGeometry",
    "Interior",
    "ObjectKind",
    "Shape",
    "Silhouette",
]
