"""An object leaving its place: its footprint followed while it stays (camera drift, or a put-down
so near that the places overlap), its departure recorded when the place empties, and the
clutter of its colour looked at again (it may be the object, put down where the arm hid it)."""

from __future__ import annotations

import math

import cv2
import numpy as np

from longvil.perception.segment import Blob, Mask, blob_of, blobs, dilate
from longvil.perception.tracking.footprints import CONNECTIVITY, adjoins
from longvil.perception.tracking.records import Departure, ObjectTrack, Rest
from longvil.perception.tracking.state import TrackState


def refresh(
    st: TrackState,
    tr: ObjectTrack,
    rest: Rest,
    frame: int,
    gmask: Mask,
    hand: Mask,
    nearby_only: bool = False,
) -> None:
    """Follow slow camera drift, and notice an object put down next to where it stood
    (``nearby_only``: only that, looked for up to one silhouette's size away).  The silhouette
    of its colour overlapping the footprint (within max(``refresh_pad_min_px``, half its size)),
    whole in the window, clear of the hand and within ``refresh_area_ratio_min``–``max`` of its
    area, becomes the footprint; shifted by more than ``moved_shift_ratio`` √area since the hand
    touched it, it is a move to a new rest "moved-nearby" (moved_nearby_complex.mp4, seed 7373
    level3_10_blockmanipulation_1, commit e68221f)."""
    cfg = st.config
    b = rest.blob
    pad = max(cfg.refresh_pad_min_px, b.width // 2, b.height // 2)
    if nearby_only:
        pad = max(b.width, b.height)
    h, w = st.shape
    x0, y0 = max(0, b.x0 - pad), max(0, b.y0 - pad)
    x1, y1 = min(w, b.x1 + pad), min(h, b.y1 + pad)
    sub = gmask[y0:y1, x0:x1] & ~hand[y0:y1, x0:x1]
    fp = np.zeros_like(sub)
    fp[b.y0 - y0 : b.y1 - y0, b.x0 - x0 : b.x1 - x0] = b.mask
    n, lab = cv2.connectedComponents(sub.astype(np.uint8), connectivity=CONNECTIVITY)
    if n <= 1:
        return
    hit = np.unique(lab[fp & sub])
    hit = hit[hit > 0]
    if len(hit) == 0:
        return
    union = np.isin(lab, hit)
    # a component reaching the window's edge is not this object alone
    if union[0, :].any() or union[-1, :].any() or union[:, 0].any() or union[:, -1].any():
        return
    if (dilate(union, cfg.in_hand_margin_px) & hand[y0:y1, x0:x1]).any():  # still in the hand
        return
    nb = blob_of(union, x0, y0)
    if nb is None:
        return
    ratio = nb.area / max(1, b.area)
    if not cfg.refresh_area_ratio_min <= ratio <= cfg.refresh_area_ratio_max:
        return
    touched_since = rest.touched_since
    shift = math.hypot(nb.cx - b.cx, nb.cy - b.cy)
    if touched_since is not None and shift > cfg.moved_shift_ratio * math.sqrt(max(1, b.area)):
        # picked and put down so near that the footprints overlap
        rest.touched_since = None
        rest.end = st.frames[-2] if len(st.frames) > 1 else frame
        st.departures.append(Departure(tr.name, touched_since, touched_since, rest))
        tr.rests.append(Rest(tr.name, touched_since, frame, nb, nb, "moved-nearby"))
        return
    if nearby_only:
        return  # (nothing moved: the hand's contact goes on counting)
    rest.touched_since = None
    rest.blob = nb


def unclutter(st: TrackState, tr: ObjectTrack, b: Blob) -> None:
    """Of its colour, what stood next to where an object just left — or, anywhere, showed up
    since the start at least ``unclutter_area_fraction`` of the object's size, not adjoining
    the others of its colour (``adjoin_pad_ratio``) — may be that object, put down so near that
    its old place still looked taken or while the arm hid its old place (what no footprint
    explained while nothing of the colour was away was learned as clutter): it is clutter no
    more (same_colour_handed_back_to_back_clean.mp4, seed 2027 level3_18_vegetablesorting_1,
    commit e68221f)."""
    g = st.groups.get(tr.group)
    if g is None or g.clutter is None:
        return
    pad = max(b.width, b.height)
    h, w = st.shape
    y0, y1 = max(0, b.y0 - pad), min(h, b.y1 + pad)
    x0, x1 = max(0, b.x0 - pad), min(w, b.x1 + pad)
    g.clutter = g.clutter.copy()
    g.clutter[y0:y1, x0:x1] = False
    area = st.apps[tr.name].area
    if g.clutter_first is None or not area:
        return
    others = [
        t.rest.blob for n in g.members if n != tr.name and (t := st.tracks[n]).rest is not None
    ]
    pad_ratio = st.config.adjoin_pad_ratio
    for c in blobs(g.clutter & ~g.clutter_first, int(st.config.unclutter_area_fraction * area)):
        if not any(adjoins(c, o, pad_ratio) for o in others):
            g.clutter[c.y0 : c.y1, c.x0 : c.x1] &= ~c.mask


def depart(st: TrackState, tr: ObjectTrack, frame: int) -> None:
    """``tr`` left its place, its footprint empty for the last ``absent_frames`` analysed
    frames: its rest ends at the frame before those, the departure at the first of them, and
    it is missing until an arrival is claimed for it."""
    rest = tr.rest
    assert rest is not None
    unclutter(st, tr, rest.blob)
    k = st.config.absent_frames
    prev = st.frames[-(k + 1)] if len(st.frames) >= k + 1 else rest.confirmed
    rest.end = max(rest.confirmed, prev)
    tr.state = "missing"
    tr.absent_run = 0
    dep = Departure(tr.name, st.frames[-k] if len(st.frames) >= k else frame, tr.touch_last, rest)
    tr.departed = dep
    st.departures.append(dep)


def depart_now(st: TrackState, tr: ObjectTrack, frame: int) -> None:
    """``tr``, put down and taken again under the hand, left at ``frame`` (its rest ends where
    it was confirmed)."""
    rest = tr.rest
    assert rest is not None
    unclutter(st, tr, rest.blob)
    rest.end = rest.confirmed
    tr.state = "missing"
    tr.absent_run = 0
    dep = Departure(tr.name, frame, rest.confirmed, rest)
    tr.departed = dep
    st.departures.append(dep)
