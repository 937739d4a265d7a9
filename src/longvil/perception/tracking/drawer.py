"""The drawer's state machine.  The carcass never moves; the tray does, and is measured as the
lowest row of the drawer's colour under the carcass: a step down (towards the camera) is an
``open``, a step up a ``close``.  What lay in the tray rides along — it vanishes when the
drawer shuts and comes back when it opens, which is not a pick."""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

import numpy as np

from longvil.perception import hand
from longvil.perception.detect import Detection
from longvil.perception.segment import Mask, components_touching
from longvil.perception.tracking.footprints import EPS
from longvil.perception.tracking.records import DrawerEvent, DrawerReading, Tracking
from longvil.perception.tracking.state import TrackState


def init_drawer(st: TrackState, d: Detection) -> None:
    """Where the tray is read (the drawer's columns less an inset, below its first row, the top
    ``1/drawer_carcass_share`` being carcass) and whether it starts open: a closed unit is
    wider than tall in the picture (top and front faces), an open one shows the tray below it
    too (aspect below ``drawer_open_aspect_ratio`` of the closed unit's).  Origin not recorded."""
    cfg, tray, b = st.config, st.tray, d.blob
    inset = max(1, b.width // cfg.drawer_inset_share)
    tray.cols = (b.x0 + inset, b.x1 - inset)
    tray.top = b.y0
    tray.carcass_rows = max(1, b.height // cfg.drawer_carcass_share)
    aspect = st.apps[d.name].shape.image_aspect(st.scene.appearance.camera_elevation_deg)
    ratio = b.aspect / max(EPS, aspect)
    st.drawer_open_at_start = bool(ratio < cfg.drawer_open_aspect_ratio)
    st.drawer_boxes["open" if st.drawer_open_at_start else "closed"] = (b.x0, b.y0, b.x1, b.y1)


def in_drawer_box(st: TrackState, x: float, y: float) -> bool:
    """Does ``(x, y)`` lie in the open tray's box (once the tray has been seen open)?"""
    box = st.drawer_boxes.get("open")
    if box is None:
        return False
    x0, y0, x1, y1 = box
    return x0 <= x <= x1 and y0 <= y <= y1


def tray_bottom(st: TrackState, occ: Mask, dmask: Mask) -> float | None:
    """The tray's level in this frame: the median lowest drawer-coloured row of the drawer's
    columns, counting only drawer colour joined to the carcass — an orange object in front of
    the drawer under a warm light is not the tray (drawer_untouched_complex.mp4, seed 777
    level3_18_tabletopcleanup_1, commit 144b441) — and read only where at least
    ``tray_min_visible_fraction`` of the columns are free of the occluder."""
    tray = st.tray
    assert tray.cols is not None
    c0, c1 = tray.cols
    region = dmask[tray.top :, c0:c1]
    seed = np.zeros_like(region)
    seed[: max(1, tray.carcass_rows)] = True
    region = components_touching(region, seed)
    occ_cols = occ[tray.top :, c0:c1].any(axis=0)
    has = region.any(axis=0)
    bottoms = region.shape[0] - 1 - np.argmax(region[::-1, :], axis=0)
    ok = has & ~occ_cols
    if ok.sum() >= st.config.tray_min_visible_fraction * len(ok):
        return float(np.median(bottoms[ok])) + tray.top
    return None


def update_drawer(st: TrackState, frame: int, occ: Mask, dmask: Mask | None) -> None:
    """Read the tray and step its state machine: readings within ``tray_still_px`` of each
    other for ``confirm_frames`` frames are a rest; a rest more than max(``tray_min_travel_px``,
    ``tray_travel_fraction`` × the drawer's height) from the last one is an open (lower) or a
    close (higher), spanning the last frame of the rest before to the first of the rest after.
    Origin not recorded."""
    if dmask is None:
        return
    value = tray_bottom(st, occ, dmask)
    st.drawer_readings.append(DrawerReading(frame, value))
    tray = st.tray
    if value is None:
        tray.run.clear()
        return
    run = tray.run
    if run and abs(value - float(np.median([v for _, v in run]))) > st.config.tray_still_px:
        run.clear()
    run.append((frame, value))
    if len(run) < st.confirm_frames + 1:
        return
    level = float(np.median([v for _, v in run]))
    if tray.rest is None:
        tray.rest = (run[0][0], frame, level)
        return
    start, last, prev_level = tray.rest
    travel = max(st.config.tray_min_travel_px, st.config.tray_travel_fraction * drawer_height(st))
    if abs(level - prev_level) <= travel:
        tray.rest = (start, frame, prev_level)
        return
    op: Literal["open", "close"] = "open" if level > prev_level else "close"
    event = DrawerEvent(op, last, run[0][0], prev_level, level)
    st.drawer_events.append(event)
    if st.drawer_open_at_start is None or (
        len(st.drawer_events) == 1 and st.drawer_open_at_start != (op == "close")
    ):
        # the first event says how the drawer started, whatever its first look said
        st.drawer_open_at_start = op == "close"
    tray.rest = (run[0][0], frame, level)
    after_drawer(st, event)


def drawer_height(st: TrackState) -> float:
    """The drawer's height in the picture (analysed pixels)."""
    box = st.drawer_box()
    assert box is not None
    return float(box[3] - box[1])


def after_drawer(st: TrackState, event: DrawerEvent) -> None:
    """Objects in the tray ride along: those that vanished from the open tray's box within
    ``tray_ride_margin_strides`` analysed frames of a close are hidden in it (their departure
    undone); the open tray's box is remembered (objects arriving there are in the drawer).
    Origin not recorded."""
    d = st.tracks[st.drawer] if st.drawer else None
    if d is None or d.rest is None:
        return
    b = d.rest.blob
    if event.op == "open":
        st.drawer_boxes["open"] = (b.x0, b.y0, b.x1, round(event.after) + 1)
        return
    if "open" not in st.drawer_boxes:
        st.drawer_boxes["open"] = (b.x0, b.y0, b.x1, round(event.before) + 1)
    margin = st.config.tray_ride_margin_strides * st.stride
    for t in st.tracks.values():
        dep = t.departed
        if t.state != "missing" or dep is None:
            continue
        if dep.frame < event.start - margin or dep.frame > event.end + margin:
            continue
        rb = dep.rest.blob
        if in_drawer_box(st, rb.cx, rb.cy):
            t.state = "hidden"
            if dep in st.departures:
                st.departures.remove(dep)
            t.departed = None
            dep.rest.end = event.end


def close_box(st: TrackState) -> None:
    """A drawer first seen open gets its closed box from the first event's closed level."""
    if st.drawer is None or "closed" in st.drawer_boxes:
        return
    box = st.drawer_boxes.get("open")
    if box is not None and st.drawer_events:
        first = st.drawer_events[0]
        closed_bottom = first.before if first.op == "open" else first.after
        st.drawer_boxes["closed"] = (box[0], box[1], box[2], round(closed_bottom) + 1)


def timed_by_hand(tr: Tracking) -> list[DrawerEvent]:
    """The drawer events, each ended by the hand's pull (push) of the tray where the hand shows
    one between the tray's rests that ends before the tray was seen moved
    (:func:`longvil.perception.hand.tray_pull`).  The tray is often out of sight from before the
    drawer action until after the next put-down (the arm reaching past it), and the put-down
    would seem to come first (drawer_hidden_by_the_arm_clean.mp4, seed 3030
    level3_13_vegetablesorting_1, commit 6d19898).  Applying it twice changes nothing."""
    box = tr.drawer_boxes.get("closed") or tr.drawer_boxes.get("open")
    if box is None or not tr.drawer_events:
        return list(tr.drawer_events)
    idx = hand.dwells(tr.hand_tip, tr.frames, tr.fps, config=tr.hand_config)
    out: list[DrawerEvent] = []
    for e in tr.drawer_events:
        travel = abs(e.after - e.before)
        pull = hand.tray_pull(
            tr.hand_tip, tr.frames, idx, (box[0], box[2]), e.op, travel, e.start, e.end,
            config=tr.hand_config,
        )  # fmt: skip
        if pull is None or pull[1] >= e.end:
            out.append(e)  # no pull, or the tray was seen moved first
            continue
        out.append(replace(e, start=max(e.start, pull[0]), end=pull[1], timed_by="hand"))
    return out
