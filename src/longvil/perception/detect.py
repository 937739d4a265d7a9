"""Finding the named objects in a hand-free frame and telling same-coloured ones apart.

Every chromatic name has a colour family; the family's mask gives candidate blobs.  Each blob's
physical width follows from the table plane up to one unknown scale (the camera's height), which
is found as the scale that makes the most blobs agree with their objects' catalog widths.  Then
objects and blobs are matched by a cost of colour, size and silhouette (aspect, fill, curvature)
— a chili is long and thin, a tomato round; a banana is bent, an ear of corn straight; a blue box
is large, a hexagonal prism small.  White objects (the bowl) are found as the whitest compact
region on the table, brown fixtures (the drawer) as the large dark-orange one.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from longvil.perception.assignment import linear_sum_assignment
from longvil.perception.config.scene import SCENE_DEFAULTS, DetectConfig, SceneConfig
from longvil.perception.objects import Appearance, hue_distance
from longvil.perception.rim import find_rim
from longvil.perception.segment import (
    Blob,
    Image,
    Mask,
    blob_of,
    blobs,
    color_mask,
    dilate,
    erode,
    open_mask,
    whiteness,
)
from longvil.perception.table import TablePlane

#: guards against logarithms of zero, not thresholds
_EPS_WIDTH = 1e-4


@dataclass(frozen=True)
class Detection:
    name: str
    blob: Blob
    cost: float


def blob_width_m(plane: TablePlane, b: Blob) -> float:
    """Physical width of a blob at its bottom row, in plane units (camera heights)."""
    sx, _ = plane.with_scale(1.0).local_scale(b.cx, float(b.y1 - 1))
    return b.width * sx


def _shape_cost(
    app: Appearance, b: Blob, width_m: float, config: SceneConfig = SCENE_DEFAULTS
) -> float:
    c = config.detect
    prior = app.shape
    elevation = config.appearance.camera_elevation_deg
    cost = c.width_cost_weight * abs(math.log(max(width_m, _EPS_WIDTH) / prior.apparent_width))
    cost += c.aspect_cost_weight * abs(
        math.log(max(b.aspect, c.aspect_min) / prior.image_aspect(elevation))
    )
    cost += c.solidity_cost_weight * abs(b.solidity - prior.solidity)
    cost += c.fill_cost_weight * abs(b.fill - prior.fill)
    return cost


def _color_cost(
    app: Appearance, pixels: npt.NDArray[np.uint8], config: DetectConfig = SCENE_DEFAULTS.detect
) -> float:
    if app.hue is None:
        return 0.0
    c = config
    dh = float(np.median(hue_distance(pixels[:, 0], app.hue)))
    v = float(np.median(pixels[:, 2]))
    cost = dh / c.hue_cost_scale_hsv
    if app.color in ("brown", "black") and v > c.dark_val_max_hsv:
        cost += (v - c.dark_val_max_hsv) / c.val_cost_scale_hsv
    if app.color not in ("brown", "black") and v < c.bright_val_min_hsv:
        cost += (c.bright_val_min_hsv - v) / c.val_cost_scale_hsv
    return cost


def estimate_scale(
    plane: TablePlane,
    pairs: Sequence[tuple[Appearance, Blob]],
    config: DetectConfig = SCENE_DEFAULTS.detect,
) -> tuple[float, int]:
    """Camera height (metres per plane unit) that makes the most blobs agree with their objects'
    widths: the mode of the implied scales (in log space), with the number that agree."""
    logs = []
    for app, b in pairs:
        w = blob_width_m(plane, b)
        if w > 0:
            logs.append(math.log(app.shape.apparent_width / w))
    if not logs:
        return 1.0, 0
    arr = np.array(logs)
    best, best_n = float(np.median(arr)), 0
    for c in arr:
        near = np.abs(arr - c) <= config.scale_vote_tol_log
        n = int(near.sum())
        if n > best_n or (n == best_n and abs(c - np.median(arr)) < abs(best - np.median(arr))):
            best, best_n = float(np.median(arr[near])), n
    return float(math.exp(best)), best_n


def _white_candidates(
    hsv: Image, table: Mask, min_area: int, config: DetectConfig = SCENE_DEFAULTS.detect
) -> list[Blob]:
    c = config
    w = whiteness(hsv, c.whiteness_sat_weight)
    inside = table & (hsv[..., 1] < c.white_sat_max_hsv)
    if not inside.any():
        return []
    ref = float(np.median(w[table]))
    mad = float(np.median(np.abs(w[table] - ref))) + 1.0
    mask = (w > ref + max(c.white_margin_min, c.white_margin_mad * mad)) & inside
    mask = open_mask(mask, c.open_px)
    return [b for b in blobs(dilate(mask, c.white_dilate_px), min_area)]


def _assignment_costs(
    apps: dict[str, Appearance],
    names: list[str],
    cands: list[Blob],
    cand_pixels: list[npt.NDArray[np.uint8]],
    plane: TablePlane,
    config: SceneConfig = SCENE_DEFAULTS,
) -> npt.NDArray[np.float64]:
    """Shape + colour cost of naming each candidate region after each object."""
    cost = np.empty((len(names), len(cands)))
    for i, n in enumerate(names):
        for j, b in enumerate(cands):
            wm = blob_width_m(plane, b)
            cost[i, j] = _shape_cost(apps[n], b, wm, config) + _color_cost(
                apps[n], cand_pixels[j], config.detect
            )
    return cost


def _white_tophat_candidates(
    hsv: Image, table: Mask, min_area: int, config: DetectConfig = SCENE_DEFAULTS.detect
) -> list[Blob]:
    """White regions whiter than their surroundings within a window wider than any object (a
    white top-hat): on a checked or patterned cloth the table has white patches of its own,
    which swallow a white object standing on or beside them.  Used only where the plain
    whiteness finds nothing that fits."""
    c = config
    return _white_morph_candidates(
        hsv, table, min_area, c, dark=False, margin=(c.tophat_margin_min, c.tophat_margin_mad)
    )


def _white_shading_candidates(
    hsv: Image,
    table: Mask,
    min_area: int,
    coloured: Mask,
    config: DetectConfig = SCENE_DEFAULTS.detect,
) -> list[Blob]:
    """Unsaturated regions darker than their surroundings within the same window (a black-hat
    of the whiteness): a white object on a table as bright as itself — an over-exposed frame
    clips both to the same white — shows by its shading (a bowl's wall and its inside), and its
    convex hull is its footprint.  Shading against a ``coloured`` object is that one's shadow.
    Used, like the top-hat, only where the plain whiteness finds nothing that fits."""
    c = config
    shape = (int(hsv.shape[0]), int(hsv.shape[1]))
    return [
        fill_hull(b, shape)
        for b in _white_morph_candidates(
            hsv, table, min_area, c, dark=True, margin=(c.shading_margin_min, c.shading_margin_mad)
        )
        if not (dilate(b.full_mask(shape), c.white_dilate_px) & coloured).any()
    ]


def _white_morph_candidates(
    hsv: Image,
    table: Mask,
    min_area: int,
    c: DetectConfig,
    dark: bool,
    margin: tuple[float, float],
) -> list[Blob]:
    """Unsaturated regions of the table brighter than the whiteness around them (a top-hat) or,
    with ``dark``, darker (a black-hat), by ``margin``: a floor, or a multiple of the table's
    median absolute response, whichever is larger; patches cut off by the table's edge are the
    cloth, not objects on it."""
    import cv2

    w = np.clip(whiteness(hsv, c.whiteness_sat_weight), 0, 255).astype(np.uint8)
    k = max(c.tophat_window_min_px, (hsv.shape[1] // c.tophat_window_frac) | 1)
    se = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    inside = table & (hsv[..., 1] < c.white_sat_max_hsv)
    if not inside.any():
        return []
    if dark:
        # a white object's shaded parts: a bowl's walls, darker than the table clipped around it
        hat = cv2.morphologyEx(w, cv2.MORPH_CLOSE, se).astype(np.float32) - w.astype(np.float32)
    else:
        hat = w.astype(np.float32) - cv2.morphologyEx(w, cv2.MORPH_OPEN, se).astype(np.float32)
    floor, per_mad = margin
    mad = float(np.median(np.abs(hat[table]))) + 1.0
    mask = open_mask((hat > max(floor, per_mad * mad)) & inside, c.open_px)
    rim = table & ~erode(table, c.tophat_rim_px)
    shape = (int(rim.shape[0]), int(rim.shape[1]))
    return [
        b
        for b in blobs(dilate(mask, c.white_dilate_px), min_area)
        if not (b.full_mask(shape) & rim).any()
    ]


def detect_objects(
    hsv: Image,
    apps: dict[str, Appearance],
    plane: TablePlane,
    table: Mask,
    exclude: Mask,
    config: SceneConfig = SCENE_DEFAULTS,
) -> tuple[dict[str, Detection], float, list[str]]:
    """Match every named object to a blob of a hand-free frame.

    Returns the detections, the camera-height scale (metres per plane unit) and notes."""
    c = config.detect
    max_white = c.white_max_cost_ratio * c.max_cost
    h, w = hsv.shape[:2]
    min_area = max(c.min_area_px, (h * w) // c.min_area_divisor)
    notes: list[str] = []
    candidates: dict[str, list[Blob]] = {}
    pixels: dict[tuple[str, int], npt.NDArray[np.uint8]] = {}
    by_color: dict[str, list[str]] = {}
    for name, app in apps.items():
        by_color.setdefault(app.color, []).append(name)
    coloured = np.zeros(hsv.shape[:2], dtype=bool)
    for color, names in by_color.items():
        app = apps[names[0]]
        if app.hue is not None:
            mask = color_mask(hsv, app) & ~exclude
            coloured |= mask
            cands = blobs(open_mask(mask, c.open_px), min_area)
        elif color in ("white", "grey", "unknown"):
            cands = _white_candidates(hsv, table & ~exclude, min_area * c.white_min_area_mult, c)
        else:
            cands = []
        cands = sorted(cands, key=lambda b: -b.area)[: len(names) + c.extra_candidates]
        candidates[color] = cands
        for i, b in enumerate(cands):
            sub = hsv[b.y0 : b.y1, b.x0 : b.x1][b.mask]
            pixels[(color, i)] = sub
    # the scale: every colour-compatible (object, blob) pair votes
    pairs = [
        (apps[n], b)
        for color, names in by_color.items()
        for n in names
        for i, b in enumerate(candidates.get(color, []))
        if _color_cost(apps[n], pixels[(color, i)], c) < c.scale_vote_colour_cost_max
    ]
    scale, agree = estimate_scale(plane, pairs, c)
    if agree < c.scale_min_votes:
        notes.append(f"object scale from {agree} blob(s) only")
    unit_plane = plane.with_scale(scale)
    out: dict[str, Detection] = {}
    for color, names in by_color.items():
        cands = candidates.get(color, [])
        cand_pixels = [pixels[(color, j)] for j in range(len(cands))]
        cost = _assignment_costs(apps, names, cands, cand_pixels, unit_plane, config)
        rows, cols = linear_sum_assignment(cost)
        white = apps[names[0]].hue is None
        if white and (
            not cands or any(cost[i, j] > max_white for i, j in zip(rows, cols, strict=True))
        ):
            # a white object lost in a white patch of the cloth (the top-hat's regions), or on
            # a table clipped as white as itself (the black-hat's: its shading) instead
            chosen = ""
            area = min_area * c.white_min_area_mult
            for hat, how in (
                (_white_tophat_candidates(hsv, table & ~exclude, area, c),
                 "against the cloth's pattern"),
                (_white_shading_candidates(hsv, table & ~exclude, area, coloured, c),
                 "by its shading (over-exposed)"),
            ):  # fmt: skip
                hat = sorted(hat, key=lambda b: -b.area)[: len(names) + c.extra_candidates]
                hat_pixels = [hsv[b.y0 : b.y1, b.x0 : b.x1][b.mask] for b in hat]
                alt = _assignment_costs(apps, names, hat, hat_pixels, unit_plane, config)
                a_rows, a_cols = linear_sum_assignment(alt)
                fits = bool(hat) and float(alt[a_rows, a_cols].max()) <= c.tophat_max_cost
                if fits and (not cands or alt[a_rows, a_cols].sum() < cost[rows, cols].sum()):
                    chosen = how
                    cands, cost, rows, cols = hat, alt, a_rows, a_cols
            if chosen:
                notes.append(f"{', '.join(names)}: found {chosen}")
        if not cands:
            notes.extend(f"{n}: no {color} region in the first frame" for n in names)
            continue
        for i, j in zip(rows, cols, strict=True):
            name = names[int(i)]
            fit = float(cost[i, j])
            if fit > (max_white if apps[name].hue is None else c.max_cost):
                notes.append(
                    f"{name}: best {color} region fits poorly (cost {fit:.1f}); not placed"
                )
                continue
            b = cands[int(j)]
            if apps[name].hue is None:
                b = fill_hull(b, (h, w))
            out[name] = Detection(name, b, fit)
        for n in names:
            if n not in out and not any(n in s for s in notes):
                notes.append(f"{n}: not found in the first frame")
    for name, app in apps.items():
        if app.hue is None and app.shape.round and app.shape.container:
            blocked = dilate(coloured, c.white_dilate_px) | exclude
            by_rim = _by_rim(name, app, out.get(name), hsv, table, blocked, unit_plane, config)
            if by_rim is not None:
                out[name] = by_rim
                notes.append(f"{name}: found by its rim")
    # refine the scale from what was matched (movable objects measure best)
    refined, n_ref = estimate_scale(
        plane, [(apps[d.name], d.blob) for d in out.values() if not apps[d.name].static], c
    )
    if n_ref >= c.scale_min_votes:
        scale = refined
    return out, scale, notes


def _by_rim(
    name: str,
    app: Appearance,
    found: Detection | None,
    hsv: Image,
    table: Mask,
    blocked: Mask,
    plane: TablePlane,
    config: SceneConfig,
) -> Detection | None:
    """A round white container's lit inside found by its rim (:mod:`perception.rim`), where
    the whiteness region ``found`` is missing, off the rim's lit inside or not its size
    (``RimConfig.keep_area_ratio``, ``keep_offset_frac``); ``None`` where ``found`` stands or
    no rim is seen."""
    centre_z = config.relations.bowl_centre_height_frac * app.shape.height
    fit = find_rim(hsv, table, blocked, plane, app.shape, centre_z, config.rim)
    if fit is None:
        return None
    if found is not None:
        lo, hi = config.rim.keep_area_ratio
        ratio = found.blob.area / max(fit.blob.area, 1)
        offset = math.hypot(found.blob.cx - fit.blob.cx, found.blob.cy - fit.blob.cy)
        radius = math.sqrt(fit.blob.area / math.pi)
        if lo <= ratio <= hi and offset <= config.rim.keep_offset_frac * radius:
            return None
    width = blob_width_m(plane, fit.blob)
    return Detection(name, fit.blob, _shape_cost(app, fit.blob, width, config))


def fill_hull(b: Blob, shape: tuple[int, int]) -> Blob:
    """The convex hull of ``b``, filled: a white container's footprint from its bright parts
    (its shaded inside belongs to it too), or the table's outline without the objects' holes."""
    import cv2

    ys, xs = np.nonzero(b.mask)
    pts = np.stack([xs + b.x0, ys + b.y0], axis=1).astype(np.int32)
    hull = cv2.convexHull(pts)
    full = np.zeros(shape, dtype=np.uint8)
    cv2.fillConvexPoly(full, hull, (1,))
    out = blob_of(full.astype(bool))
    return out if out is not None else b


def same_color_pairs(apps: dict[str, Appearance]) -> list[tuple[str, str]]:
    names = sorted(apps)
    return [(a, b) for a, b in itertools.combinations(names, 2) if apps[a].color == apps[b].color]
