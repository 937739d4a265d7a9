"""The table plane: image points to table coordinates, so relations are judged in table terms.

The table's side edges, where they are visible against the floor, are parallel lines on the
table; in the picture they meet at a vanishing point, which fixes the direction of the table's
depth axis as seen from the camera.  With the principal point at the image centre and a typical
field of view, that is a full plane-to-image homography up to scale: every pixel's ray is cut
with the plane.  Where the edges are not visible (a table that fills the picture), a default
camera pitch stands in — front is still nearer the camera, with a plausible foreshortening.

Coordinates are those of the published table frame, up to a scale the caller measures from the
objects (:attr:`TablePlane.metres_per_unit`): ``x`` to the right in the picture (which the
benchmark calls +x, *right*), ``y`` towards the camera (+y, *front*).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from longvil.perception.config.scene import SCENE_DEFAULTS, TableConfig
from longvil.perception.segment import Image, Mask

#: Assumed vertical field of view (degrees): :attr:`TableConfig.vertical_fov_deg`'s default.
DEFAULT_VFOV = SCENE_DEFAULTS.table.vertical_fov_deg
#: Camera pitch below the horizon when no vanishing point is found (degrees; the default of
#: :attr:`TableConfig.default_pitch_deg`).
DEFAULT_PITCH = SCENE_DEFAULTS.table.default_pitch_deg
#: numerical guards (a ray at the horizon; a point at the camera's height), not thresholds
_EPS = 1e-6
_MIN_RAY = 0.05
_PARALLEL = 1e-3


@dataclass(frozen=True)
class TablePlane:
    """Ray-plane intersection in a camera whose forward (table depth) axis is known."""

    width: int
    height: int
    focal: float
    forward: tuple[float, float, float]  # table depth axis (away from the camera), camera frame
    up: tuple[float, float, float]
    right: tuple[float, float, float]
    source: str
    vanishing_point: tuple[float, float] | None = None
    edges: dict[str, tuple[float, float]] = field(default_factory=dict)  # side: (slope, offset)
    metres_per_unit: float = 1.0

    @staticmethod
    def from_forward(
        width: int,
        height: int,
        forward: npt.NDArray[np.float64],
        source: str,
        focal: float | None = None,
        vp: tuple[float, float] | None = None,
        edges: dict[str, tuple[float, float]] | None = None,
        vfov_deg: float = DEFAULT_VFOV,
    ) -> TablePlane:
        f = focal or (height / 2.0) / math.tan(math.radians(vfov_deg) / 2.0)
        fwd = forward / np.linalg.norm(forward)
        cam_up = np.array([0.0, -1.0, 0.0])
        up = cam_up - float(cam_up @ fwd) * fwd
        up /= np.linalg.norm(up)
        right = np.cross(fwd, up)
        return TablePlane(
            width,
            height,
            float(f),
            (float(fwd[0]), float(fwd[1]), float(fwd[2])),
            (float(up[0]), float(up[1]), float(up[2])),
            (float(right[0]), float(right[1]), float(right[2])),
            source,
            vp,
            dict(edges or {}),
        )

    @staticmethod
    def default(
        width: int, height: int, pitch_deg: float = DEFAULT_PITCH, vfov_deg: float = DEFAULT_VFOV
    ) -> TablePlane:
        p = math.radians(pitch_deg)
        return TablePlane.from_forward(
            width,
            height,
            np.array([0.0, -math.sin(p), math.cos(p)]),
            "default pitch",
            vfov_deg=vfov_deg,
        )

    @property
    def pitch_deg(self) -> float:
        """How far the camera looks down from the table's depth axis."""
        return float(math.degrees(math.asin(max(-1.0, min(1.0, -self.forward[1])))))

    def with_scale(self, metres_per_unit: float) -> TablePlane:
        return replace(self, metres_per_unit=float(metres_per_unit))

    def to_table(self, u: float, v: float, z: float = 0.0) -> tuple[float, float]:
        """Table coordinates (metres once scaled) of image point (u, v) lying ``z`` metres above
        the table: x right, y front."""
        d = np.array(
            [(u - self.width / 2.0) / self.focal, (v - self.height / 2.0) / self.focal, 1.0]
        )
        up = np.array(self.up)
        down = -float(up @ d)
        if down <= _EPS:  # at or above the horizon: clamp far away
            down = _EPS
        t = max(_MIN_RAY, 1.0 - z / self.metres_per_unit) / down
        p = t * d
        x = float(np.array(self.right) @ p) * self.metres_per_unit
        y = -float(np.array(self.forward) @ p) * self.metres_per_unit
        return x, y

    def to_image(self, x: float, y: float, z: float = 0.0) -> tuple[float, float]:
        """The pixel of table point (x, y) at height ``z`` (metres)."""
        m = self.metres_per_unit
        p = (
            np.array(self.right) * (x / m)
            - np.array(self.forward) * (y / m)
            + np.array(self.up) * (z / m - 1.0)
        )
        if p[2] <= _EPS:
            return math.nan, math.nan
        return (
            float(self.width / 2.0 + self.focal * p[0] / p[2]),
            float(self.height / 2.0 + self.focal * p[1] / p[2]),
        )

    def local_scale(self, u: float, v: float) -> tuple[float, float]:
        """Metres per pixel along image x and image y at (u, v)."""
        x0, y0 = self.to_table(u, v)
        x1, _ = self.to_table(u + 1.0, v)
        _, y2 = self.to_table(u, v + 1.0)
        return abs(x1 - x0), abs(y2 - y0)

    def describe(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "pitch_deg": round(self.pitch_deg, 1),
            "focal_px": round(self.focal, 1),
            "vanishing_point": None
            if self.vanishing_point is None
            else [round(self.vanishing_point[0], 1), round(self.vanishing_point[1], 1)],
            "metres_per_unit": round(self.metres_per_unit, 4),
        }


def table_region(rgb: Image, config: TableConfig = SCENE_DEFAULTS.table) -> Mask:
    """The table: the region of table-coloured pixels around the bottom centre of the picture
    (objects on it are filled in)."""
    c = config
    h, w = rgb.shape[:2]
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).astype(np.float32)
    (r0, r1), (c0, c1) = c.patch_rows_frac, c.patch_cols_frac
    patch = lab[int(h * r0) : int(h * r1), int(w * c0) : int(w * c1)].reshape(-1, 3)
    ref = np.median(patch, axis=0)
    mad = np.median(np.abs(patch - ref), axis=0) + 1.0
    tol_l = max(c.lightness_tol_min, c.tol_mad * float(mad[0]))
    tol_c = max(c.chroma_tol_min, c.tol_mad * float(max(mad[1], mad[2])))
    dl = np.abs(lab[..., 0] - ref[0])
    dc = np.hypot(lab[..., 1] - ref[1], lab[..., 2] - ref[2])
    like = ((dl <= tol_l) & (dc <= tol_c)).astype(np.uint8)
    k = max(c.close_kernel_min_px, (w // c.close_kernel_divisor) | 1)
    like = cv2.morphologyEx(like, cv2.MORPH_CLOSE, np.ones((k, k), np.uint8))
    n, lab_i, stats, _ = cv2.connectedComponentsWithStats(like)
    if n <= 1:
        return np.ones((h, w), dtype=bool)
    seed = lab_i[int(h * c.seed_row_frac), w // 2]
    if seed == 0:
        seed = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    region = (lab_i == seed).astype(np.uint8)
    # fill holes (objects standing on the table)
    contours, _ = cv2.findContours(region, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    filled = np.zeros_like(region)
    cv2.drawContours(filled, contours, -1, (1,), thickness=-1)
    out: Mask = filled.astype(bool)
    return out


def _fit_line(
    ys: npt.NDArray[np.float64],
    xs: npt.NDArray[np.float64],
    config: TableConfig = SCENE_DEFAULTS.table,
) -> tuple[float, float] | None:
    """Robust x = a*y + b through boundary points."""
    c = config
    if len(ys) < c.line_min_points or float(ys.max() - ys.min()) < c.line_min_span_px:
        return None
    keep = np.ones(len(ys), dtype=bool)
    a, b = 0.0, 0.0
    for _ in range(c.line_iterations):
        if keep.sum() < c.line_min_kept:
            return None
        a, b = np.polyfit(ys[keep], xs[keep], 1)
        res = np.abs(xs - (a * ys + b))
        thr = max(c.line_residual_min_px, c.line_residual_median * float(np.median(res[keep])))
        keep = res <= thr
    if keep.sum() < c.line_min_kept_frac * len(ys):
        return None
    return float(a), float(b)


def estimate_table_plane(
    rgb: Image, config: TableConfig = SCENE_DEFAULTS.table
) -> tuple[TablePlane, Mask]:
    """The table plane from the outline of the table in a (hand-free) frame."""
    c = config
    h, w = rgb.shape[:2]
    region = table_region(rgb, c)
    rows = np.arange(h)
    has = region.any(axis=1)
    left = np.where(has, region.argmax(axis=1), -1)
    right = np.where(has, w - 1 - region[:, ::-1].argmax(axis=1), -1)
    edges: dict[str, tuple[float, float]] = {}
    margin = c.edge_margin_px
    hw = c.edge_slope_half_window_rows
    for side, xs in (("left", left), ("right", right)):
        ok = has & (xs > margin) & (xs < w - 1 - margin) & (rows >= margin)
        # where the far edge of the table turns the outline sideways the boundary runs flat:
        # keep only steep stretches (side edges)
        xf = xs.astype(np.float64)
        slope = np.full(h, np.inf)
        slope[hw:-hw] = (xf[2 * hw :] - xf[: -2 * hw]) / (2.0 * hw)
        ok &= np.abs(slope) <= c.edge_slope_max
        ok[hw:-hw] &= ok[: -2 * hw] & ok[2 * hw :]
        line = _fit_line(rows[ok].astype(np.float64), xs[ok].astype(np.float64), c)
        if line is not None:
            edges[side] = line
    plane = TablePlane.default(w, h, c.default_pitch_deg, c.vertical_fov_deg)
    if "left" in edges and "right" in edges:
        (al, bl), (ar, br) = edges["left"], edges["right"]
        # left edge leans right going up (x grows as y shrinks): al < 0 < ar for a camera in front
        if al - ar < -_PARALLEL or al - ar > _PARALLEL:
            vy = (br - bl) / (al - ar)
            vx = al * vy + bl
            if vy < 0 and al < 0 < ar and -w <= vx <= 2 * w:
                f = (h / 2.0) / math.tan(math.radians(c.vertical_fov_deg) / 2.0)
                fwd = np.array([(vx - w / 2.0) / f, (vy - h / 2.0) / f, 1.0])
                pitch = math.degrees(math.atan2(-fwd[1], 1.0))
                if c.pitch_min_deg <= pitch <= c.pitch_max_deg:
                    plane = TablePlane.from_forward(
                        w, h, fwd, "vanishing point of the table's side edges", f, (vx, vy), edges
                    )
    if plane.source.startswith("default"):
        plane = replace(plane, edges=edges)
    return plane, region
