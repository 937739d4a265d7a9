"""Object appearance from names, and what the first hand-free frame teaches about it.

A name's colour word (red, green, blue, purple, orange, yellow, white, brown, black) gives a hue
prior; a name without one takes the catalog's colour (carrot orange, eggplant purple, corn and
banana yellow, the drawer brown, ...).  Where colours collide, shape tells objects apart: every
known shape has an approximate physical size (width along the table's x, depth, height — catalog
knowledge, not ground truth of any task) from which the *relative* image size and the silhouette's
aspect follow, plus cues such as curvature (a banana is bent, an ear of corn is straight) and fill
(how much of its bounding box a silhouette covers).

:func:`learn` then replaces the priors by what the video shows — the object's hue, saturation and
brightness range and its area in the first frame where it is unoccluded — so lighting, white
balance and camera differences adapt.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from longvil.domain import CATALOG, ObjectKind, canonical_name, object_kind

#: OpenCV hue (0–180) of each chromatic colour word.
HUES: dict[str, float] = {
    "red": 179.0,
    "orange": 12.0,
    "brown": 14.0,
    "yellow": 25.0,
    "green": 50.0,
    "blue": 110.0,
    "purple": 141.0,
    "pink": 165.0,
}
ACHROMATIC = ("white", "black", "grey")
COLOR_WORDS = (*HUES, *ACHROMATIC, "gray")


@dataclass(frozen=True)
class ShapePrior:
    """Approximate physical size (metres: width along the table's x, depth along y, height) and
    silhouette cues of a kind of object."""

    width: float
    depth: float
    height: float
    #: width of the coloured silhouette at its bottom row, which is what a camera measures (thin
    #: tips, stems and leaves fall out of a colour mask; side faces and rims add to it)
    seen_width: float = 0.0
    #: silhouette measurements of the rendered objects seen from about 55° (0 = derive from
    #: the size): width / height of the bounding box, area / convex hull, area / bounding box
    seen_aspect: float = 0.0
    solidity: float = 0.96
    fill: float = 0.85
    curved: bool = False
    round: bool = False
    container: bool = False

    @property
    def apparent_width(self) -> float:
        return self.seen_width or self.width

    def image_aspect(self, elevation: float = math.radians(55.0)) -> float:
        """Width / height of the silhouette seen from a camera ``elevation`` above the table."""
        if self.seen_aspect:
            return self.seen_aspect
        if self.round:
            return self.apparent_width / max(self.height, self.depth * math.sin(elevation))
        tall = self.depth * math.sin(elevation) + self.height * math.cos(elevation)
        return self.apparent_width / max(tall, 1e-6)

    def image_area(self, elevation: float = math.radians(55.0)) -> float:
        """Relative silhouette area (m²)."""
        tall = self.depth * math.sin(elevation) + self.height * math.cos(elevation)
        fill = 0.55 if self.curved else (0.8 if self.round else 0.9)
        return self.width * tall * fill


#: Shapes of the LongVILBench objects (and a few generic words).
SHAPES: dict[str, ShapePrior] = {
    "cylinder": ShapePrior(0.048, 0.048, 0.06, 0.054, 0.75, 0.96, 0.81),
    "cuboid": ShapePrior(0.072, 0.044, 0.044, 0.081, 1.27, 0.98, 0.95),
    "hexagonal prism": ShapePrior(0.052, 0.045, 0.05, 0.061, 0.93, 0.96, 0.73),
    "triangular prism": ShapePrior(0.06, 0.045, 0.035, 0.06, 1.09, 0.97, 0.85),
    "cube": ShapePrior(0.05, 0.05, 0.05, 0.061, 0.87, 0.97, 0.91),
    "block": ShapePrior(0.05, 0.05, 0.05, 0.058, 1.0, 0.96, 0.85),
    "bowl": ShapePrior(0.136, 0.136, 0.05, 0.11, 1.2, 0.98, 0.77, round=True, container=True),
    "box": ShapePrior(0.136, 0.136, 0.07, 0.171, 1.15, 0.98, 0.87, container=True),
    "drawer": ShapePrior(0.19, 0.16, 0.09, 0.237, 1.29, 0.96, 0.86, container=True),
    "banana": ShapePrior(0.124, 0.052, 0.034, 0.118, 2.47, 0.91, 0.71, curved=True),
    "carrot": ShapePrior(0.116, 0.038, 0.038, 0.094, 2.45, 0.93, 0.65),
    "chili": ShapePrior(0.10, 0.04, 0.028, 0.076, 2.18, 0.82, 0.60),
    "corn": ShapePrior(0.112, 0.044, 0.044, 0.099, 2.18, 0.96, 0.87),
    "eggplant": ShapePrior(0.104, 0.056, 0.056, 0.088, 1.67, 0.97, 0.82),
    "tomato": ShapePrior(0.056, 0.056, 0.046, 0.057, 1.14, 0.84, 0.67, round=True),
    "glass": ShapePrior(0.07, 0.07, 0.1, round=True, container=True),
}
DEFAULT_SHAPE = ShapePrior(0.05, 0.05, 0.05)


@dataclass(frozen=True)
class Appearance:
    """What an object looks like.  ``hue`` is ``None`` for achromatic (white, grey, black)
    objects.  Ranges are OpenCV HSV (hue 0–180, saturation and value 0–255)."""

    name: str
    color: str
    hue: float | None
    hue_tol: float
    sat_min: float
    val_min: float
    val_max: float
    shape_name: str
    shape: ShapePrior
    kind: ObjectKind
    learned: bool = False
    #: once learned: silhouette area (pixels of the analysed frames), median value and saturation
    area: float = 0.0
    val: float = 0.0
    sat: float = 0.0

    @property
    def chromatic(self) -> bool:
        return self.hue is not None

    @property
    def static(self) -> bool:
        """Fixtures (containers, drawers) are never carried in LongVILBench."""
        return self.kind in (ObjectKind.CONTAINER, ObjectKind.DRAWER)

    def describe(self) -> dict[str, object]:
        return {
            "color": self.color,
            "hue": None if self.hue is None else round(self.hue, 1),
            "hue_tol": round(self.hue_tol, 1),
            "sat_min": round(self.sat_min, 1),
            "val": [round(self.val_min, 1), round(self.val_max, 1)],
            "shape": self.shape_name,
            "learned": self.learned,
            "area_px": round(self.area, 1),
        }


def color_word(name: str) -> str:
    """The colour a person would name: a colour word in the name, else the catalog's colour."""
    for w in canonical_name(name).replace("-", " ").split():
        if w in COLOR_WORDS:
            return "grey" if w == "gray" else w
    entry = CATALOG.get(canonical_name(name))
    if entry is not None:
        return entry.color
    return "unknown"


def shape_word(name: str) -> str:
    """The shape of a name: the catalog's, else a known shape word in it, else ``block``."""
    entry = CATALOG.get(canonical_name(name))
    if entry is not None:
        return entry.shape
    low = canonical_name(name).replace(" ", "")
    for shape in sorted(SHAPES, key=len, reverse=True):
        if shape.replace(" ", "") in low:
            return shape
    return "block"


def appearance_from_name(name: str) -> Appearance:
    """The prior appearance of ``name`` (before anything was seen)."""
    color = color_word(name)
    shape_name = shape_word(name)
    hue = HUES.get(color)
    dark = color in ("brown", "black")
    return Appearance(
        name=name,
        color=color,
        hue=hue,
        hue_tol=10.0,
        sat_min=90.0 if hue is not None else 0.0,
        val_min=25.0 if dark else 60.0,
        val_max=170.0 if dark else 255.0,
        shape_name=shape_name,
        shape=SHAPES.get(shape_name, DEFAULT_SHAPE),
        kind=object_kind(name),
    )


def appearances_for(object_list: Sequence[str]) -> dict[str, Appearance]:
    return {name: appearance_from_name(name) for name in object_list}


def hue_distance(h: npt.ArrayLike, h0: float) -> npt.NDArray[np.float32]:
    """Circular distance on OpenCV's 0–180 hue circle."""
    d = np.abs(np.asarray(h, dtype=np.float32) - np.float32(h0))
    out: npt.NDArray[np.float32] = np.minimum(d, np.float32(180.0) - d)
    return out


def circular_median_hue(hues: npt.NDArray[np.uint8]) -> float:
    """Median hue that survives the wrap at red (0 ≡ 180)."""
    h = hues.astype(np.float32)
    shifted = (h + 90.0) % 180.0
    if np.std(shifted) < np.std(h):
        return float((np.median(shifted) - 90.0) % 180.0)
    return float(np.median(h))


def learn(app: Appearance, pixels_hsv: npt.NDArray[np.uint8], area: float) -> Appearance:
    """Adapt an appearance to the HSV ``pixels`` (N×3) of its silhouette in the video."""
    if len(pixels_hsv) == 0:
        return app
    sat = float(np.median(pixels_hsv[:, 1]))
    val = float(np.median(pixels_hsv[:, 2]))
    lo_v = float(np.percentile(pixels_hsv[:, 2], 3))
    hi_v = float(np.percentile(pixels_hsv[:, 2], 97))
    if not app.chromatic:
        return replace(app, learned=True, area=area, val=val, sat=sat)
    hue = circular_median_hue(pixels_hsv[:, 0])
    spread = float(np.percentile(hue_distance(pixels_hsv[:, 0], hue), 90))
    dark = app.color in ("brown", "black")
    return replace(
        app,
        hue=hue,
        hue_tol=float(np.clip(spread + 4.0, 6.0, 12.0)),
        sat_min=float(max(60.0 if dark else 55.0, 0.55 * sat)),
        val_min=float(max(20.0, 0.55 * lo_v)),
        val_max=float(min(255.0, hi_v * 1.25 + 10.0)) if dark else 255.0,
        learned=True,
        area=float(area),
        val=val,
        sat=sat,
    )
