"""Finding a round container (the white bowl) by its outline: the silhouette an upright
cylinder of the catalog's rim radius and height makes in the image, at the table plane's scale,
where the frame has an edge nearly all the way round.

A white object has no hue to find it by, and a whiteness threshold breaks where the light does:
on a two-tone checked cloth, under a lamp from one side (the bowl's shaded inside drops below the
cloth's whiteness), or with a tint left after colour correction.  Its outline survives all of
them, because it is an edge (the bowl against the cloth and its shadow), not a level.  The search
projects the outline at every place of the table and a few radii around the catalog's (the
plane's scale is an estimate), and scores each place by a lower quantile of the edge strength
across the outline, so that a straight cloth seam crossing it, or an object's outline touching
it, does not make a bowl.  The score is not a test of whether a bowl is there: a checked cloth
without one scores about 12 in its units, a bowl on it 5-70.  The detector calls the search
only for a container that was named, and uses it only where the whiteness region disagrees
with it (:func:`perception.detect._by_rim`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from longvil.perception.config.scene import SCENE_DEFAULTS, RimConfig
from longvil.perception.objects import ShapePrior
from longvil.perception.segment import Blob, Image, Mask, blob_of
from longvil.perception.table import TablePlane

#: a ray at or above the horizon has no table point: a guard, not a threshold
_EPS = 1e-6

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class RimFit:
    """The best rim found: its centre on the table (metres), the radius it was found at, its
    score (edge strength along its outline, in units of the table's median edge strength) and
    the region of its lit inside (:func:`lit_inside`)."""

    x: float
    y: float
    radius_m: float
    score: float
    blob: Blob


def project(
    plane: TablePlane, x: FloatArray, y: FloatArray, z: float
) -> tuple[FloatArray, FloatArray]:
    """Pixels of table points (``x``, ``y``) at height ``z`` (metres), vectorised
    :meth:`TablePlane.to_image`; NaN where a point is behind the camera."""
    return project_z(plane, x, y, np.full(x.shape, z, dtype=np.float64))


def unproject(
    plane: TablePlane, u: FloatArray, v: FloatArray, z: float
) -> tuple[FloatArray, FloatArray]:
    """Table points (metres) of pixels (``u``, ``v``) lying ``z`` above the table, vectorised
    :meth:`TablePlane.to_table` (pixels at or above the horizon are NaN)."""
    m = plane.metres_per_unit
    r, f, up = (np.asarray(a, dtype=np.float64) for a in (plane.right, plane.forward, plane.up))
    d = np.stack(
        [(u.ravel() - plane.width / 2.0) / plane.focal, (v.ravel() - plane.height / 2.0) / plane.focal,
         np.ones(u.size)]
    )  # fmt: skip
    down = -(up @ d)
    t = (1.0 - z / m) / np.where(down > _EPS, down, np.nan)
    p = t[None, :] * d
    return (r @ p * m).reshape(u.shape), (-(f @ p) * m).reshape(u.shape)


def edge_maps(hsv: Image, table: Mask, config: RimConfig = SCENE_DEFAULTS.rim) -> FloatArray:
    """Edge strength across each of ``edge_directions`` directions (the value channel's smoothed
    gradient along it, either sign), each spread by a maximum filter of ``edge_spread_px`` (a projected
    outline misses the drawn one by a pixel or so), in units of the gradient's median magnitude
    over the table — so exposure and the cloth's texture set the unit, not a fixed level."""
    import cv2

    val = cv2.GaussianBlur(hsv[..., 2].astype(np.float32), (0, 0), config.edge_blur_px)
    gx = cv2.Sobel(val, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(val, cv2.CV_32F, 0, 1, ksize=3)
    unit = float(np.median(cv2.magnitude(gx, gy)[table])) if table.any() else 0.0
    k = np.ones((2 * config.edge_spread_px + 1,) * 2, np.uint8)
    angles = np.linspace(0.0, np.pi, config.edge_directions, endpoint=False)
    maps = [cv2.dilate(np.abs(gx * float(np.cos(a)) + gy * float(np.sin(a))), k) for a in angles]
    return np.stack(maps).astype(np.float64) / max(unit, config.edge_unit_min)


def outline_edges(maps: FloatArray, u: FloatArray, v: FloatArray) -> FloatArray:
    """Edge strength across each outline point (from the map of its normal's direction).
    ``u``, ``v``: (candidates, points), the points in order round the outline."""
    _, h, w = maps.shape
    tu = np.roll(u, -1, axis=1) - np.roll(u, 1, axis=1)
    tv = np.roll(v, -1, axis=1) - np.roll(v, 1, axis=1)
    n = maps.shape[0]  # directions, evenly over a half turn
    normal = np.mod(np.arctan2(-tu, tv), np.pi)  # the normal's angle, either way
    k = np.round(normal / (np.pi / n)).astype(np.intp) % n
    ui = np.clip(np.round(u).astype(np.intp), 0, w - 1)
    vi = np.clip(np.round(v).astype(np.intp), 0, h - 1)
    out: FloatArray = maps[k, vi, ui]
    return out


def outline(
    plane: TablePlane, cx: FloatArray, cy: FloatArray, radius: float, height: float, points: int
) -> tuple[FloatArray, FloatArray]:
    """Pixels round the silhouette of an upright cylinder of ``radius`` and ``height`` standing at
    each (``cx``, ``cy``): the far half of its top circle, its right side down, the near half of
    its foot, its left side up — in order, (candidates, points)."""
    quarter = max(points // 4, 2)
    far = np.linspace(np.pi, 2 * np.pi, 2 * quarter)  # y - r: away from the camera
    near = np.linspace(0.0, np.pi, 2 * quarter)
    side = np.linspace(0.0, 1.0, quarter + 2)[1:-1]
    parts = [
        (cx[:, None] + radius * np.cos(far), cy[:, None] + radius * np.sin(far), height),
        (cx[:, None] + radius + 0 * side, cy[:, None] + 0 * side, height * (1 - side)),
        (cx[:, None] + radius * np.cos(near), cy[:, None] + radius * np.sin(near), 0.0),
        (cx[:, None] - radius + 0 * side, cy[:, None] + 0 * side, height * side),
    ]
    us, vs = [], []
    for px, py, z in parts:
        zz = np.broadcast_to(np.asarray(z, dtype=np.float64), px.shape)
        u, v = project_z(plane, px, py, zz)
        us.append(u)
        vs.append(v)
    return np.concatenate(us, axis=1), np.concatenate(vs, axis=1)


def project_z(
    plane: TablePlane, x: FloatArray, y: FloatArray, z: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """:func:`project` with a height per point."""
    m = plane.metres_per_unit
    r, f, up = (np.asarray(a, dtype=np.float64) for a in (plane.right, plane.forward, plane.up))
    p = (
        r[:, None] * (x.ravel() / m)[None, :]
        - f[:, None] * (y.ravel() / m)[None, :]
        + up[:, None] * (z.ravel() / m - 1.0)[None, :]
    )
    depth = np.where(p[2] > _EPS, p[2], np.nan)
    u = plane.width / 2.0 + plane.focal * p[0] / depth
    v = plane.height / 2.0 + plane.focal * p[1] / depth
    return u.reshape(x.shape), v.reshape(x.shape)


def find_rim(
    hsv: Image,
    table: Mask,
    blocked: Mask,
    plane: TablePlane,
    shape: ShapePrior,
    centre_height_m: float,
    config: RimConfig = SCENE_DEFAULTS.rim,
) -> RimFit | None:
    """The place on the table where the outline of a round container of ``shape``'s size, at
    ``plane``'s scale, lies best on the frame's edges; ``None`` when no place scores
    ``config.min_score``.  Outlines that run off the table or through ``blocked`` pixels (other
    objects, the hand) are not considered.  A coarse search over the table (every
    ``coarse_stride_px``, the coarse radii) is refined pixel by pixel round its best places."""
    c = config
    h, w = table.shape
    maps = edge_maps(hsv, table, c)
    off_table = ~table | blocked
    ys, xs = np.nonzero(table[:: c.coarse_stride_px, :: c.coarse_stride_px])
    coarse = _scores(
        maps, off_table, plane, shape, xs * c.coarse_stride_px, ys * c.coarse_stride_px,
        c.coarse_radius_factors, c,
    )  # fmt: skip
    if coarse is None:
        return None
    order = np.argsort(-coarse[0])[: c.refine_places]
    d = np.arange(-c.coarse_stride_px, c.coarse_stride_px + 1)
    du, dv = (a.ravel() for a in np.meshgrid(d, d))
    fu = (xs[order] * c.coarse_stride_px)[:, None] + du[None, :]
    fv = (ys[order] * c.coarse_stride_px)[:, None] + dv[None, :]
    fine = _scores(maps, off_table, plane, shape, fu.ravel(), fv.ravel(), c.radius_factors, c)
    if fine is None:
        return None
    score, x, y, radius = (float(a[int(np.argmax(fine[0]))]) for a in fine)
    if score < c.min_score:
        return None
    blob = lit_inside(plane, x, y, radius, shape, centre_height_m, (h, w), c.points)
    if blob is None:
        return None
    return RimFit(x, y, radius, score, blob)


def _scores(
    maps: FloatArray,
    off_table: Mask,
    plane: TablePlane,
    shape: ShapePrior,
    us: npt.NDArray[np.intp],
    vs: npt.NDArray[np.intp],
    factors: tuple[float, ...],
    c: RimConfig,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None:
    """Each place's best score over the radii ``factors`` × the catalog's, with its table point
    and radius: (score, x, y, radius) arrays, or ``None`` where no outline fits in the frame."""
    h, w = off_table.shape
    cx, cy = unproject(plane, us + 0.0, vs + 0.0, shape.height / 2)
    ok = np.isfinite(cx) & np.isfinite(cy)
    cx, cy = cx[ok], cy[ok]
    if cx.size == 0:
        return None
    best = np.full(cx.shape, -np.inf)
    best_r = np.zeros(cx.shape)
    for factor in factors:
        radius = factor * shape.width / 2.0
        u, v = outline(plane, cx, cy, radius, shape.height, c.points)
        fits = (np.isfinite(u) & (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)).all(axis=1)
        u, v = np.nan_to_num(u), np.nan_to_num(v)
        ui = np.clip(np.round(u).astype(np.intp), 0, w - 1)
        vi = np.clip(np.round(v).astype(np.intp), 0, h - 1)
        fits &= off_table[vi, ui].mean(axis=1) <= c.blocked_frac_max
        score = np.quantile(outline_edges(maps, u, v), c.score_quantile, axis=1)
        score = np.where(fits, score, -np.inf)
        better = score > best
        best = np.where(better, score, best)
        best_r = np.where(better, radius, best_r)
    if not np.isfinite(best).any():
        return None
    return best, cx, cy, best_r


def lit_inside(
    plane: TablePlane,
    x: float,
    y: float,
    radius: float,
    shape: ShapePrior,
    centre_height_m: float,
    size: tuple[int, int],
    points: int,
) -> Blob | None:
    """The part of a round container's inside a clean frame shows lit, as the region its
    whiteness finds: a disc of the container's floor radius (the catalog's, scaled as the rim
    was; the rim's own without a known floor) at ``centre_height_m`` above (``x``, ``y``) — the
    height at which :func:`perception.relations.container_centre` reads a bowl's centre from its
    region, so that the centre read from this disc is the rim's."""
    import cv2

    r = radius * (shape.floor_radius / (shape.width / 2) if shape.floor_radius > 0 else 1.0)
    theta = np.linspace(0.0, 2 * np.pi, points, endpoint=False)
    u, v = project(plane, x + r * np.cos(theta), y + r * np.sin(theta), centre_height_m)
    if not (np.isfinite(u).all() and np.isfinite(v).all()):
        return None
    disc = np.zeros(size, dtype=np.uint8)
    cv2.fillPoly(disc, [np.round(np.stack([u, v], axis=1)).astype(np.int32)], (1,))
    return blob_of(disc.astype(bool))
