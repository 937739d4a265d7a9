"""Is a resting object still where it rests?  Each frame, each footprint is judged: under the
hand it says nothing (the object is *held or hidden*, not gone); visible and still showing the
object's colour it is there (and followed for camera drift); visible and bare table it is empty,
and the object left."""

from __future__ import annotations

import math

import numpy as np

from longvil.perception.segment import Blob, Image, Mask
from longvil.perception.tracking.departures import depart, refresh
from longvil.perception.tracking.footprints import EPS, overlap_fraction
from longvil.perception.tracking.records import ObjectTrack
from longvil.perception.tracking.state import TrackState

#: (track, its footprint, its colour's mask) of an object present at its place
Present = tuple[ObjectTrack, Blob, Mask]


def bare_mask(st: TrackState, hsv: Image, occ: Mask) -> Mask:
    """What an empty place looks like: the table (or a shadow on it) — unsaturated (below
    ``bare_max_saturation``) and not dark (above ``bare_min_value_fraction`` of the table's
    brightness) — and not under the occluder.  Origin not recorded."""
    cfg = st.config
    return (
        (hsv[..., 1] < cfg.bare_max_saturation)
        & (hsv[..., 2] > cfg.bare_min_value_fraction * st.table_val)
        & ~occ
    )


def stood_on(tr: ObjectTrack, present: list[Present]) -> Mask:
    """Within ``tr``'s footprint, what shows the colour of an object that rested there before
    it (what it stood on or in), by that object's silhouette now and as first confirmed: what
    stood on it hid part of it meanwhile, and its footprint followed what was left to see — an
    object taken off another is gone once its place shows the one below as first confirmed
    (top_taken_off_clean.mp4, seed 2027 level3_16_tabletopcleanup_1, commit 6d19898)."""
    assert tr.rest is not None
    b, start = tr.rest.blob, tr.rest.start
    under = np.zeros(b.mask.shape, dtype=bool)
    for t, ob, gm in present:
        if t is tr or t.rest is None or t.rest.start >= start:
            continue
        for fb in (ob, t.rest.first):
            x0, y0 = max(b.x0, fb.x0), max(b.y0, fb.y0)
            x1, y1 = min(b.x1, fb.x1), min(b.y1, fb.y1)
            if x0 >= x1 or y0 >= y1:
                continue
            under[y0 - b.y0 : y1 - b.y0, x0 - b.x0 : x1 - b.x0] |= (
                fb.mask[y0 - fb.y0 : y1 - fb.y0, x0 - fb.x0 : x1 - fb.x0] & gm[y0:y1, x0:x1]
            )
    return under


def empty_and_cover(
    st: TrackState,
    tr: ObjectTrack,
    masks: dict[str, Mask],
    coloured: Mask,
    bare: Mask,
    occ: Mask,
    present: list[Present],
) -> tuple[Mask, Mask]:
    """What counts as empty and what as covered in ``tr``'s footprint.  What another coloured
    object covers is hidden, not empty — unless that object was resting there first (what this
    one stood on or in: :func:`stood_on`), which counts as empty, as does the colour of a
    chromatic container it rests in (:func:`holder`).  Origin not recorded."""
    own = masks.get(tr.group)
    if own is None or tr.rest is None or tr.state != "present":
        return bare, occ
    empty = bare
    cover = occ | (coloured & ~own)
    b = tr.rest.blob
    under = stood_on(tr, present)
    if under.any():
        empty = bare.copy()
        empty[b.y0 : b.y1, b.x0 : b.x1] |= under
        cover = cover.copy()
        cover[b.y0 : b.y1, b.x0 : b.x1] &= ~under
    group = holder(st, tr)
    if group is not None and group in masks:
        empty = empty | masks[group]
        cover = cover & ~masks[group]
    return empty, cover


def in_container(st: TrackState, b: Blob) -> bool:
    """Does ``b``'s centre lie within a container's silhouette (box, bowl or drawer)?  There no
    put-down nearby is looked for: what is put in next hides and jostles what lies inside
    (commit e68221f, with moved_nearby_complex.mp4)."""
    for name, t in st.tracks.items():
        if t.static and t.rests and st.apps[name].shape.container:
            cb = t.rests[0].blob
            if cb.x0 <= b.cx <= cb.x1 and cb.y0 <= b.cy <= cb.y1:
                return True
    return False


def holder(st: TrackState, tr: ObjectTrack) -> str | None:
    """The colour group of a chromatic container (box, drawer) ``tr`` rests in, if any: its
    colour inside ``tr``'s footprint is the container's floor, not a cover.  Origin not
    recorded."""
    rest = tr.rest
    if rest is None or tr.static:
        return None
    for name, t in st.tracks.items():
        if not t.static or not t.rests or st.apps[name].hue is None:
            continue
        cb = t.rests[0].blob
        box = st.drawer_boxes.get("open") if name == st.drawer else None
        x0, y0, x1, y1 = box if box is not None else (cb.x0, cb.y0, cb.x1, cb.y1)
        if x0 <= rest.blob.cx <= x1 and y0 <= rest.blob.cy <= y1:
            return t.group
    return None


def update_present(
    st: TrackState,
    tr: ObjectTrack,
    frame: int,
    hand: Mask,
    cover: Mask,
    gmask: Mask | None,
    empty: Mask,
) -> bool:
    """Judge a present object's footprint in this frame; returns whether the hand touches it
    (``touch_min_fraction`` of it under the hand region).  Judged only while at least
    ``judge_min_visible_fraction`` is uncovered: less than ``absent_match_fraction`` of its
    colour and at least ``bare_min_fraction`` bare for ``absent_frames`` frames, it left; at
    least ``present_match_fraction`` of its colour with the hand away, its footprint follows
    camera drift; and touched before, the hand gone, half bare and not in a container, it may
    have been put down so near that the places overlap (moved_nearby_complex.mp4, seed 7373
    level3_10_blockmanipulation_1, commit e68221f).  The thresholds' origin is not recorded."""
    cfg = st.config
    rest = tr.rest
    if rest is None or tr.state != "present":
        return False
    b = rest.blob
    touched = overlap_fraction(b, hand) > cfg.touch_min_fraction
    if touched:
        tr.touch_last = frame
        if rest.touched_since is None:
            rest.touched_since = frame
    if tr.static or gmask is None:
        return touched
    sub_o = cover[b.y0 : b.y1, b.x0 : b.x1] & b.mask
    vis_frac = 1.0 - float(sub_o.sum()) / max(1, b.area)
    if vis_frac < cfg.judge_min_visible_fraction:
        return touched
    sub_g = gmask[b.y0 : b.y1, b.x0 : b.x1] & b.mask
    visible = b.area - int(sub_o.sum())
    match = float((sub_g & ~sub_o).sum()) / max(1, visible)
    bare = float((empty[b.y0 : b.y1, b.x0 : b.x1] & b.mask & ~sub_o).sum()) / max(1, visible)
    if match < cfg.absent_match_fraction and bare >= cfg.bare_min_fraction:
        tr.absent_run += 1
        if tr.absent_run >= cfg.absent_frames:
            depart(st, tr, frame)
        return touched
    tr.absent_run = 0
    if match >= cfg.present_match_fraction and not touched:
        refresh(st, tr, rest, frame, gmask, hand)
    elif (
        rest.touched_since is not None
        and not touched
        and bare >= cfg.bare_min_fraction
        and not in_container(st, b)
    ):
        # a quarter to a half of its place still shows its colour, the rest bare table, the
        # hand gone: it may have been put down so near that the two places overlap (not in
        # a container, where what is put in next hides and jostles it)
        refresh(st, tr, rest, frame, gmask, hand, nearby_only=True)
    return touched


def hand_region(st: TrackState, occ: Mask, tip: tuple[float, float]) -> Mask:
    """The part of the occluder within ``hand_reach_m`` (on the table) of the hand's lowest
    point: what the hand can hold.  The forearm lying beside an object does not hold it."""
    if math.isnan(tip[0]) or st.plane is None:
        return np.zeros_like(occ)
    sx, _ = st.plane.local_scale(tip[0], tip[1])
    radius = st.config.hand_reach_m / max(sx, EPS)
    h, w = occ.shape
    r = math.ceil(radius)
    x0, x1 = max(0, int(tip[0]) - r), min(w, int(tip[0]) + r + 1)
    y0, y1 = max(0, int(tip[1]) - r), min(h, int(tip[1]) + r + 1)
    out = np.zeros_like(occ)
    if x0 >= x1 or y0 >= y1:
        return out
    yy, xx = np.mgrid[y0:y1, x0:x1]
    disc = (xx - tip[0]) ** 2 + (yy - tip[1]) ** 2 <= radius**2
    out[y0:y1, x0:x1] = occ[y0:y1, x0:x1] & disc
    return out
