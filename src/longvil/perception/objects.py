"""Object appearance from names, and what the first hand-free frame teaches about it.

A name's colour word (red, green, blue, purple, orange, yellow, white, brown, black) gives a hue
prior; a name without one takes the catalog's colour (carrot orange, eggplant purple, corn and
banana yellow, the drawer brown, ...).  Where colours collide, shape tells objects apart: every
known shape has a physical size (width along the table's x, depth, height — from the one object
catalog, :mod:`longvil.catalog`, that the simulator builds its bodies from; not ground truth of any
task) from which the *relative* image size and the silhouette's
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

from longvil.catalog import GENERIC_SHAPES, OBJECTS, UNKNOWN_OBJECT, CatalogObject
from longvil.domain import CATALOG, ObjectKind, canonical_name, object_kind
from longvil.perception.config.scene import SCENE_DEFAULTS, AppearanceConfig

#: a guard against division by zero, not a threshold
_EPS = 1e-6

#: The chromatic colour words (their hues: :attr:`AppearanceConfig.prior_hue_hsv`).
HUES: tuple[str, ...] = tuple(SCENE_DEFAULTS.appearance.prior_hue_hsv)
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
    seen_width: float
    #: silhouette measurements of the rendered objects seen from about 55° (0 = derive from
    #: the size): width / height of the bounding box, area / convex hull, area / bounding box
    seen_aspect: float
    solidity: float
    fill: float
    curved: bool = False
    round: bool = False
    container: bool = False
    #: a round container's floor radius (m; 0 = none known)
    floor_radius: float = 0.0

    @property
    def apparent_width(self) -> float:
        return self.seen_width or self.width

    def image_aspect(
        self, elevation_deg: float = SCENE_DEFAULTS.appearance.camera_elevation_deg
    ) -> float:
        """Width / height of the silhouette seen from a camera ``elevation_deg`` above the table."""
        if self.seen_aspect:
            return self.seen_aspect
        elevation = math.radians(elevation_deg)
        if self.round:
            return self.apparent_width / max(self.height, self.depth * math.sin(elevation))
        tall = self.depth * math.sin(elevation) + self.height * math.cos(elevation)
        return self.apparent_width / max(tall, _EPS)

    @classmethod
    def of(cls, obj: CatalogObject) -> ShapePrior:
        """The prior of a catalog object: its physical size and measured silhouette."""
        width, depth, height = obj.size
        cue = obj.silhouette
        inside = obj.body.interior if obj.body is not None else None
        floor = inside.hx if inside is not None and inside.round else 0.0
        return cls(
            width, depth, height, cue.seen_width, cue.seen_aspect, cue.solidity, cue.fill,
            curved=cue.curved, round=cue.round, container=obj.is_container,
            floor_radius=floor,
        )  # fmt: skip


def _shapes() -> dict[str, ShapePrior]:
    out: dict[str, ShapePrior] = {}
    for obj in OBJECTS.values():
        out.setdefault(obj.shape, ShapePrior.of(obj))
        if obj.shape == "cube":  # the generic word keeps its place in the longest-match order
            out["block"] = GENERIC_BLOCK
    return out


#: A shape word for which the catalog has no object: a plain block.
GENERIC_BLOCK = ShapePrior.of(GENERIC_SHAPES["block"])
#: Shapes of the LongVILBench objects (from the catalog, :mod:`longvil.catalog`) and the generic
#: ``block``, by shape word.
SHAPES: dict[str, ShapePrior] = _shapes()
DEFAULT_SHAPE = ShapePrior.of(UNKNOWN_OBJECT)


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


def appearance_from_name(
    name: str, config: AppearanceConfig = SCENE_DEFAULTS.appearance
) -> Appearance:
    """The prior appearance of ``name`` (before anything was seen)."""
    color = color_word(name)
    shape_name = shape_word(name)
    hue = config.prior_hue_hsv.get(color)
    dark = color in ("brown", "black")
    return Appearance(
        name=name,
        color=color,
        hue=hue,
        hue_tol=config.prior_hue_tol_hsv,
        sat_min=config.prior_sat_min_hsv if hue is not None else 0.0,
        val_min=config.prior_val_min_dark_hsv if dark else config.prior_val_min_hsv,
        val_max=config.prior_val_max_dark_hsv if dark else 255.0,
        shape_name=shape_name,
        shape=SHAPES.get(shape_name, DEFAULT_SHAPE),
        kind=object_kind(name),
    )


def appearances_for(
    object_list: Sequence[str], config: AppearanceConfig = SCENE_DEFAULTS.appearance
) -> dict[str, Appearance]:
    return {name: appearance_from_name(name, config) for name in object_list}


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


def learn(
    app: Appearance,
    pixels_hsv: npt.NDArray[np.uint8],
    area: float,
    config: AppearanceConfig = SCENE_DEFAULTS.appearance,
) -> Appearance:
    """Adapt an appearance to the HSV ``pixels`` (N×3) of its silhouette in the video."""
    if len(pixels_hsv) == 0:
        return app
    c = config
    sat = float(np.median(pixels_hsv[:, 1]))
    val = float(np.median(pixels_hsv[:, 2]))
    lo_v = float(np.percentile(pixels_hsv[:, 2], c.learned_val_low_percentile))
    hi_v = float(np.percentile(pixels_hsv[:, 2], c.learned_val_high_percentile))
    if not app.chromatic:
        return replace(app, learned=True, area=area, val=val, sat=sat)
    hue = circular_median_hue(pixels_hsv[:, 0])
    spread = float(
        np.percentile(hue_distance(pixels_hsv[:, 0], hue), c.learned_hue_spread_percentile)
    )
    dark = app.color in ("brown", "black")
    sat_floor = c.learned_sat_min_dark_hsv if dark else c.learned_sat_min_hsv
    return replace(
        app,
        hue=hue,
        hue_tol=float(
            np.clip(
                spread + c.learned_hue_tol_margin_hsv,
                c.learned_hue_tol_min_hsv,
                c.learned_hue_tol_max_hsv,
            )
        ),
        sat_min=float(max(sat_floor, c.learned_sat_min_ratio * sat)),
        val_min=float(max(c.learned_val_min_hsv, c.learned_val_min_ratio * lo_v)),
        val_max=float(
            min(255.0, hi_v * c.learned_val_max_dark_gain + c.learned_val_max_dark_margin_hsv)
        )
        if dark
        else 255.0,
        learned=True,
        area=float(area),
        val=val,
        sat=sat,
    )
