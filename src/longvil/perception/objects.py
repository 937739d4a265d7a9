"""Object appearance from names.

A name's colour word (red, green, blue, purple, orange, yellow, white, brown, black) gives a hue
prior; unnamed colours come from the catalog (carrot orange, eggplant purple, corn and banana
yellow, ...).  Where two objects share a colour, shape cues (elongation, size, fill) tell them apart
(chili vs tomato, blue box vs blue hexagonal prism).  :func:`learn_appearances` then measures each
object's actual colour and size in the first frame where it is unoccluded, so lighting and camera
differences adapt.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from longvil.domain import CATALOG, ObjectKind, canonical_name, object_kind

#: OpenCV hue (0–180) of each chromatic colour word.
HUES: dict[str, float] = {
    "red": 178.0,
    "orange": 12.0,
    "yellow": 27.0,
    "green": 55.0,
    "blue": 108.0,
    "purple": 140.0,
    "brown": 14.0,
}
ACHROMATIC = ("white", "black", "grey", "gray")
COLOR_WORDS = tuple(HUES) + ACHROMATIC

#: Shape cues: elongation = major/minor axis of the blob; rel_size = area relative to a block.
SHAPE_PRIORS: dict[str, tuple[float, float]] = {
    "cylinder": (1.6, 1.0),
    "cuboid": (1.6, 1.4),
    "hexagonal prism": (1.2, 1.0),
    "triangular prism": (1.5, 1.1),
    "cube": (1.1, 1.0),
    "bowl": (1.6, 4.0),
    "box": (1.3, 6.0),
    "drawer": (1.5, 12.0),
    "banana": (3.0, 2.0),
    "carrot": (3.5, 1.6),
    "chili": (3.2, 1.0),
    "corn": (3.0, 2.2),
    "eggplant": (2.4, 2.0),
    "tomato": (1.1, 1.2),
    "glass": (1.3, 1.5),
}


@dataclass(frozen=True)
class Appearance:
    """What an object looks like.  ``hue`` is ``None`` for achromatic (white/black) objects."""

    name: str
    color: str
    hue: float | None
    sat_min: float
    val_min: float
    hue_tol: float
    shape: str
    elongation: float
    rel_size: float
    kind: ObjectKind
    learned: bool = False
    area: float = 0.0  # pixels, once learned

    @property
    def chromatic(self) -> bool:
        return self.hue is not None


def color_word(name: str) -> str:
    words = canonical_name(name).split()
    for w in words:
        if w in COLOR_WORDS:
            return "grey" if w == "gray" else w
    entry = CATALOG.get(canonical_name(name))
    if entry is not None:
        return entry.color
    return "unknown"


def shape_word(name: str) -> str:
    entry = CATALOG.get(canonical_name(name))
    if entry is not None:
        return entry.shape
    low = canonical_name(name)
    for shape in sorted(SHAPE_PRIORS, key=len, reverse=True):
        if shape.replace(" ", "") in low.replace(" ", ""):
            return shape
    return "cube"


def appearance_from_name(name: str) -> Appearance:
    color = color_word(name)
    shape = shape_word(name)
    elong, size = SHAPE_PRIORS.get(shape, (1.3, 1.0))
    hue = HUES.get(color)
    return Appearance(
        name=name,
        color=color,
        hue=hue,
        sat_min=70.0 if hue is not None else 0.0,
        val_min=50.0,
        hue_tol=10.0 if color != "brown" else 8.0,
        shape=shape,
        elongation=elong,
        rel_size=size,
        kind=object_kind(name),
    )


def hue_distance(h: npt.ArrayLike, h0: float) -> npt.NDArray[np.float32]:
    d = np.abs(np.asarray(h, dtype=np.float32) - np.float32(h0))
    out: npt.NDArray[np.float32] = np.minimum(d, np.float32(180.0) - d)
    return out


def learned(app: Appearance, hue: float | None, sat: float, val: float, area: float) -> Appearance:
    """Adapt an appearance to what was measured in the video."""
    if hue is None or not app.chromatic:
        return replace(app, learned=True, area=area)
    return replace(
        app,
        hue=float(hue),
        sat_min=float(max(45.0, 0.55 * sat)),
        val_min=float(max(35.0, 0.45 * val)),
        hue_tol=9.0,
        learned=True,
        area=float(area),
    )


def appearances_for(object_list: Sequence[str]) -> dict[str, Appearance]:
    return {name: appearance_from_name(name) for name in object_list}
