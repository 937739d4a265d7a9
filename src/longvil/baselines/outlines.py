"""SeeDo's visual prompt: object outlines and numeric IDs drawn onto the frames the model sees.

The original segments the objects with GroundingDINO + SAM, tracks them through the video with
SAM2, and draws each object's contour in its own colour with its ID.  Those models' weights
cannot be had here, so the overlay step is an interface, :class:`ObjectOutlines`: a provider
returns, for every requested frame, the outlined objects (a contour and an ID that stays the same
for the same object across frames), and :func:`draw_outlines` draws them.

Providers (:func:`get_outlines`; packages add theirs with :func:`register_outline_provider`):

* ``colour`` (:class:`ColourOutlines`, the default): saturated-colour segmentation in HSV —
  LongVILBench's blocks, vegetables and the blue box stand out from the white table, the skin of
  the demonstrator's arm is far less saturated — with IDs carried from frame to frame by hue and
  nearest centroid.  Weakly coloured objects (the white bowl, the glass) get no outline; the
  prompts say, as the original's do, that outlines may miss objects.
* ``none``: no overlay (SeeDo without its visual prompt).

The vision backend's tracker (issue E, ``longvil.perception``) is meant to become a provider
here (tracked masks and IDs in place of SAM2's).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from longvil.agent.frames import FrameSource
from longvil.errors import ConfigError
from longvil.registry import Registry, callable_entry


@dataclass(frozen=True)
class Outline:
    """One outlined object on one frame: ``contour`` is an ``(K, 2)`` polygon of pixel
    ``x, y`` in the frame's own resolution; ``object_id`` names the same object on every frame."""

    object_id: int
    contour: npt.NDArray[np.int32]
    centroid: tuple[float, float]
    area: float
    hue: float = -1.0  # OpenCV hue 0..180 of the region (-1: unknown)
    name: str | None = None  # an object-list name, when the provider knows it


@runtime_checkable
class ObjectOutlines(Protocol):
    """Outlines and stable IDs of the objects on a video's frames."""

    name: str
    #: how the outlines are made, for ``trace.json`` / ``run.json``
    description: str

    def outline(
        self, frames: FrameSource, indices: Sequence[int], objects: Sequence[str]
    ) -> dict[int, list[Outline]]: ...


class NoOutlines:
    """No overlay at all."""

    name = "none"
    description = "none (frames are sent as recorded)"

    def outline(
        self, frames: FrameSource, indices: Sequence[int], objects: Sequence[str]
    ) -> dict[int, list[Outline]]:
        return {int(i): [] for i in indices}


#: OpenCV hue bands (0..180) segmented separately: red (wrapping), orange, yellow, green,
#: cyan-blue, purple-magenta.  LongVILBench's colours sit well inside one band each.
HUE_BANDS: tuple[tuple[int, int], ...] = (
    (170, 8),
    (8, 22),
    (22, 35),
    (35, 85),
    (85, 130),
    (130, 170),
)


def _hue_distance(a: float, b: float) -> float:
    d = abs(a - b) % 180.0
    return min(d, 180.0 - d)


@dataclass
class ColourOutlines:
    """Outlines of saturated-colour regions, with IDs carried across frames.

    A pixel belongs to an object when its HSV saturation is at least ``min_saturation`` and its
    value at least ``min_value``; regions between ``min_area`` and ``max_area`` (fractions of the
    frame) are objects.  Frames are processed in order; a region takes the ID of the nearest
    region seen before whose hue is within ``hue_tolerance`` (and within ``max_jump`` of the frame
    diagonal), else a new ID (IDs count from 0, left to right on the first frame).
    """

    min_saturation: int = 100
    min_value: int = 50
    min_area: float = 0.0002
    max_area: float = 0.06
    hue_tolerance: float = 12.0
    max_jump: float = 0.5
    work_side: int = 640
    name: str = "colour"
    description: str = field(
        default=(
            "colour-segmentation outlines with tracked IDs "
            "(GroundingDINO+SAM+SAM2 unavailable offline)"
        )
    )

    def regions(self, rgb: npt.NDArray[np.uint8]) -> list[Outline]:
        """The coloured regions of one frame (IDs are -1: not yet assigned)."""
        import cv2

        h, w = rgb.shape[:2]
        scale = min(1.0, self.work_side / max(h, w))
        small = (
            cv2.resize(rgb, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA)
            if scale < 1.0
            else rgb
        )
        hsv = cv2.cvtColor(np.ascontiguousarray(small), cv2.COLOR_RGB2HSV)
        mask = ((hsv[:, :, 1] >= self.min_saturation) & (hsv[:, :, 2] >= self.min_value)).astype(
            np.uint8
        )
        kernel = np.ones((3, 3), np.uint8)
        total = float(mask.shape[0] * mask.shape[1])
        hue_img = hsv[:, :, 0]
        out: list[Outline] = []
        for lo, hi in HUE_BANDS:  # one colour at a time: touching objects of two colours stay two
            in_band = (
                (hue_img >= lo) & (hue_img < hi) if lo < hi else (hue_img >= lo) | (hue_img < hi)
            )
            raw_band = (mask & in_band).astype(np.uint8)
            band = cv2.morphologyEx(
                cv2.morphologyEx(raw_band, cv2.MORPH_OPEN, kernel), cv2.MORPH_CLOSE, kernel
            )
            n, labels, stats, centroids = cv2.connectedComponentsWithStats(band, connectivity=8)
            for k in range(1, n):
                area = float(stats[k, cv2.CC_STAT_AREA])
                if not self.min_area * total <= area <= self.max_area * total:
                    continue
                region = (labels == k).astype(np.uint8)
                contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
                if not contours:
                    continue
                contour = max(contours, key=cv2.contourArea).reshape(-1, 2).astype(float) / scale
                hues = hue_img[region.astype(bool)].astype(float) * (np.pi / 90.0)
                hue = float(np.degrees(np.arctan2(np.sin(hues).mean(), np.cos(hues).mean())) / 2.0)
                cx, cy = centroids[k]
                out.append(
                    Outline(
                        -1,
                        np.round(contour).astype(np.int32),
                        (float(cx / scale), float(cy / scale)),
                        area / (scale * scale),
                        hue % 180.0,
                    )
                )
        return out

    def outline(
        self, frames: FrameSource, indices: Sequence[int], objects: Sequence[str]
    ) -> dict[int, list[Outline]]:
        known: dict[int, Outline] = {}  # last sighting of each ID
        result: dict[int, list[Outline]] = {}
        next_id = 0
        for index in sorted({int(i) for i in indices}):
            rgb = np.asarray(frames.read(index), dtype=np.uint8)
            diag = float(np.hypot(float(rgb.shape[0]), float(rgb.shape[1])))
            regions = sorted(self.regions(rgb), key=lambda o: o.centroid)
            pairs = []
            for r_i, r in enumerate(regions):
                for oid, o in known.items():
                    if _hue_distance(r.hue, o.hue) > self.hue_tolerance:
                        continue
                    d = float(
                        np.hypot(r.centroid[0] - o.centroid[0], r.centroid[1] - o.centroid[1])
                    )
                    if d <= self.max_jump * diag:
                        pairs.append((d, r_i, oid))
            taken_r: dict[int, int] = {}
            taken_id: set[int] = set()
            for _, r_i, oid in sorted(pairs):
                if r_i not in taken_r and oid not in taken_id:
                    taken_r[r_i] = oid
                    taken_id.add(oid)
            found: list[Outline] = []
            for r_i, r in enumerate(regions):
                if r_i in taken_r:
                    oid = taken_r[r_i]
                else:
                    oid, next_id = next_id, next_id + 1
                o = Outline(oid, r.contour, r.centroid, r.area, r.hue)
                known[oid] = o
                found.append(o)
            result[index] = sorted(found, key=lambda o: o.object_id)
        return result


#: One colour per ID (RGB), distinct on a white table.
PALETTE: tuple[tuple[int, int, int], ...] = (
    (230, 25, 75), (60, 180, 75), (0, 130, 200), (245, 130, 48), (145, 30, 180),
    (70, 240, 240), (240, 50, 230), (128, 128, 0), (0, 128, 128), (170, 110, 40),
    (128, 0, 0), (0, 0, 128),
)  # fmt: skip


def draw_outlines(
    rgb: npt.NDArray[np.uint8], outlines: Sequence[Outline], thickness: int = 2
) -> npt.NDArray[np.uint8]:
    """A copy of ``rgb`` with each outline's contour in its ID's colour and the ID written at
    the top of the object."""
    import cv2

    img = np.ascontiguousarray(np.asarray(rgb, dtype=np.uint8).copy())
    scale = max(0.5, max(img.shape[:2]) / 1000.0)
    for o in outlines:
        color = PALETTE[o.object_id % len(PALETTE)]
        cv2.polylines(img, [o.contour.reshape(-1, 1, 2)], True, color, thickness, cv2.LINE_AA)
        x = int(o.contour[:, 0].min())
        y = max(12, int(o.contour[:, 1].min()) - 4)
        text = str(o.object_id)
        for ink, width in (((255, 255, 255), 4), (color, 2)):
            cv2.putText(
                img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, 0.6 * scale, ink, width, cv2.LINE_AA
            )
    return img


OutlineFactory = Callable[[], ObjectOutlines]

#: the outline providers by name (SeeDo's ``--method-option outlines=NAME``); packages add theirs
#: through the ``longvil.outline_providers`` entry-point group — the target is a factory
#: ``() -> ObjectOutlines`` (docs/extending.md)
OUTLINE_PROVIDERS: Registry[OutlineFactory] = Registry(
    "outline provider", "longvil.outline_providers", check=callable_entry("outline provider")
)
OUTLINE_PROVIDERS.register("colour", ColourOutlines)
OUTLINE_PROVIDERS.register("color", ColourOutlines)
OUTLINE_PROVIDERS.register("none", NoOutlines)


def register_outline_provider(name: str, factory: str | OutlineFactory) -> None:
    """Add a provider: a factory, or a ``"module:attribute"`` path imported on first use."""
    OUTLINE_PROVIDERS.register(name, factory)


def outline_providers() -> list[str]:
    return OUTLINE_PROVIDERS.names()


def get_outlines(name: str) -> ObjectOutlines:
    provider: Any = OUTLINE_PROVIDERS.get(name)()
    if not isinstance(provider, ObjectOutlines):
        raise ConfigError(f"outline provider {name!r} does not implement ObjectOutlines")
    return provider
