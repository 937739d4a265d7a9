"""Arrivals: new blobs of a colour that no resting footprint explains are candidates; one that
stays still, away from the hand, for a moment is an arrival and is claimed by the waiting
(missing, hidden or unseen) object of that colour it belongs to.  Identity therefore comes from
history, not from appearance, once the first frame has told same-coloured objects apart."""

from __future__ import annotations

import math

import numpy as np

from longvil.perception.segment import Blob, Mask, blobs, dilate, open_mask
from longvil.perception.tracking.departures import depart_now
from longvil.perception.tracking.drawer import in_drawer_box
from longvil.perception.tracking.footprints import box_iou, match_candidate, overlap_fraction
from longvil.perception.tracking.records import Candidate, Departure, Group, ObjectTrack, Rest
from longvil.perception.tracking.state import TrackState

#: a waiting object's state → the origin of the rest an arrival gives it
ORIGIN = {"missing": "placed", "hidden": "rode-drawer", "unseen": "late"}


def explained(st: TrackState, g: Group) -> Mask:
    """What the footprints of ``g``'s present objects explain (grown by
    ``explained_margin_px``)."""
    out = np.zeros(st.shape, dtype=bool)
    for n in g.members:
        r = st.tracks[n].rest
        if r is not None and st.tracks[n].state == "present":
            bb = r.blob
            out[bb.y0 : bb.y1, bb.x0 : bb.x1] |= bb.mask
    return dilate(out, st.config.explained_margin_px)


def learn_clutter(st: TrackState, g: Group, occ: Mask, gmask: Mask) -> None:
    """While nothing of ``g``'s colour is away, whatever of it no footprint explains, clear of
    the occluder by ``clutter_hand_margin_px``, is clutter (a vegetable's green stem next to the
    green block) — only what stays: seen now and ``clutter_refresh_s`` ago.  The first clutter
    learned is kept apart (:func:`~.departures.unclutter` looks again at what came since).
    Origin not recorded."""
    cfg = st.config
    every = max(1, round(cfg.clutter_refresh_s * st.fps / st.stride))
    if len(st.frames) % every == 1 or g.clutter is None:
        away = ~dilate(occ, cfg.clutter_hand_margin_px)
        free = open_mask(gmask & ~explained(st, g) & away, cfg.speck_open_px)
        seen_free = dilate(free, cfg.clutter_dilate_px)
        g.clutter = seen_free if g.clutter_seen is None else seen_free & g.clutter_seen
        g.clutter_seen = seen_free
        if g.clutter_first is None:
            g.clutter_first = dilate(seen_free, cfg.clutter_first_margin_px)


def is_still(st: TrackState, c: Blob, prev: Candidate) -> bool:
    """Has the candidate stayed where it first stood: its centre within max(``still_shift_min_px``,
    ``still_shift_ratio`` √area) and its area within ``still_area_ratio_min``–``max`` of its
    first?  Origin not recorded."""
    cfg = st.config
    near = math.hypot(c.cx - prev.anchor.cx, c.cy - prev.anchor.cy) <= max(
        cfg.still_shift_min_px, cfg.still_shift_ratio * math.sqrt(c.area)
    )
    return near and cfg.still_area_ratio_min <= c.area / max(1, prev.anchor.area) <= (
        cfg.still_area_ratio_max
    )


def carried_off(st: TrackState, c: Blob, parked: Candidate) -> bool:
    """Is ``c`` more than ``carried_off_ratio`` √area from where ``parked`` stood?"""
    away = math.hypot(c.cx - parked.anchor.cx, c.cy - parked.anchor.cy)
    return away > st.config.carried_off_ratio * math.sqrt(parked.anchor.area)


def above_the_table(st: TrackState, c: Blob) -> bool:
    """Does more than ``arrival_above_table_fraction`` of ``c`` lie above the table's far edge?
    Nothing is put down there."""
    top = st.table_top_px
    if top is None:
        return False
    ys, xs = np.nonzero(c.mask)
    above = (ys + c.y0) < top[np.clip(xs + c.x0, 0, len(top) - 1)]
    return float(above.mean()) > st.config.arrival_above_table_fraction if len(ys) else False


def follow(
    st: TrackState,
    c: Blob,
    prev: Candidate | None,
    frame: int,
    touching: bool,
    long_still: int,
    retaken: list[Candidate],
) -> Candidate:
    """The candidate blob ``c`` is this frame: new, still (its counts go on) or moved (it
    starts again; if it had stood still ``long_still`` frames it was put down there and is
    remembered as *parked* — carried off from there, it was taken again: appended to
    ``retaken``; put_down_under_the_hand_clean.mp4, seed 3030 level3_16_vegetablesorting_1)."""
    if prev is None:
        cand = Candidate(c, c, frame, frame, 0 if touching else 1, 1, frame)
    elif is_still(st, c, prev):
        untouched = 0 if touching else prev.untouched + 1
        cand = Candidate(
            c, prev.anchor, prev.first, prev.static_since, untouched, prev.still + 1, frame
        )
        cand.parked = prev.parked
    else:
        parked = prev if prev.still >= long_still else prev.parked
        cand = Candidate(c, c, prev.first, frame, 0 if touching else 1, 1, frame, parked=parked)
        if parked is not None and carried_off(st, c, parked):
            retaken.append(parked)  # it is being carried off
            cand.parked = None
    history = prev.history if prev is not None else []
    cand.history = [*history[-st.config.candidate_history_frames :], (frame, c.cx, c.cy)]
    return cand


def keep_unseen(
    st: TrackState,
    g: Group,
    new: list[Candidate],
    retaken: list[Candidate],
    long_still: int,
) -> None:
    """Last frame's candidates not seen now: one that stood still ``long_still`` frames under
    the hand was put down — out of sight now, under the hand or carried off?  Carried off once
    it shows up elsewhere (``carried_off_ratio``) or after ``parked_missing_s`` (to
    ``retaken``), else kept; any other is kept for ``flicker_keep_s`` (a flicker of the mask is
    not a pick-up).  Origin not recorded."""
    cfg = st.config
    matched_prev = {id(m) for m in (match_candidate(c.blob, g.candidates, cfg) for c in new) if m}
    fresh = [c for c in new if c.still <= 1]
    for old in g.candidates:
        if id(old) in matched_prev:
            continue
        old.missed += 1
        if old.still >= long_still:
            elsewhere = any(carried_off(st, c.blob, old) for c in fresh)
            if elsewhere or old.missed > st.frames_for(cfg.parked_missing_s):
                retaken.append(old)
            else:
                new.append(old)
            continue
        if old.missed <= max(cfg.flicker_keep_min_frames, st.frames_for(cfg.flicker_keep_s)):
            new.append(old)


def arrivals(st: TrackState, g: Group, frame: int, occ: Mask, hand: Mask, gmask: Mask) -> None:
    """One frame of ``g``'s candidates: follow them, let the ones put down and taken again
    depart, and give each confirmed one (seen now, still and clear of the hand for
    ``confirm_frames``) to the waiting object it belongs to (:func:`claim`)."""
    cfg = st.config
    waiting = [st.tracks[n] for n in g.members if st.tracks[n].state in ORIGIN]
    if not waiting:
        g.candidates.clear()
        learn_clutter(st, g, occ, gmask)
        return
    free = open_mask(gmask & ~explained(st, g), cfg.speck_open_px)
    if g.clutter is not None:
        free &= ~g.clutter
    smallest = min(st.apps[t.name].area or cfg.arrival_default_area_px for t in waiting)
    min_area = max(cfg.arrival_min_area_px, int(cfg.arrival_min_visible_fraction * smallest))
    occ_wide = dilate(hand, cfg.hand_contact_margin_px)
    long_still = max(st.confirm_frames + 1, st.frames_for(cfg.long_still_s))
    new: list[Candidate] = []
    retaken: list[Candidate] = []
    for c in blobs(free, min_area):
        if above_the_table(st, c):
            continue
        prev = match_candidate(c, g.candidates, cfg)
        touching = overlap_fraction(c, occ_wide) > 0.0
        new.append(follow(st, c, prev, frame, touching, long_still, retaken))
    keep_unseen(st, g, new, retaken, long_still)
    for old in retaken:
        who = claim(st, g, old, waiting, old.last)
        if who is None:
            continue
        t = st.tracks[who]
        assert t.rest is not None
        t.rest.origin = "placed-retaken"
        depart_now(st, t, frame)
        waiting = [w for w in waiting if w.name != who] + [t]
    g.candidates = new
    need = st.confirm_frames
    for cand in list(g.candidates):
        if cand.missed == 0 and cand.untouched >= need and cand.still >= need:
            who = claim(st, g, cand, waiting, frame)
            if who is not None:
                g.candidates.remove(cand)
                waiting = [t for t in waiting if t.name != who]
                if not waiting:
                    g.candidates.clear()
                    return


def taken_at(d: Departure) -> int:
    """The earliest the hand can have taken the object that left: when its last contact with
    it began (the hand may hide the place until after the put-down, so the contact's end is
    no bound), else when its place was first seen empty."""
    if d.rest.touched_since is not None:
        return min(d.rest.touched_since, d.frame)
    return d.frame if d.touched is None else min(d.touched, d.frame)


def claim_score(st: TrackState, t: ObjectTrack, c: Blob, frame: int, in_tray: bool) -> float:
    """How badly ``t`` fits the arrival ``c`` (lower is better): the log of their area ratio,
    ``claim_recency_per_s`` for each second since it left, less ``claim_in_tray_bonus`` for an
    object hidden in the drawer arriving in the open tray, plus ``claim_hidden_penalty`` for
    one arriving elsewhere.  Origin not recorded."""
    cfg = st.config
    a = st.apps[t.name]
    size = abs(math.log(max(1.0, c.area) / max(1.0, a.area or c.area)))
    recency = 0.0
    if t.departed is not None:
        recency = (frame - t.departed.frame) / max(1.0, st.fps) * cfg.claim_recency_per_s
    bonus = -cfg.claim_in_tray_bonus if (t.state == "hidden" and in_tray) else 0.0
    if t.state == "hidden" and not in_tray:
        bonus = cfg.claim_hidden_penalty
    return size + recency + bonus


def claim(
    st: TrackState, g: Group, cand: Candidate, waiting: list[ObjectTrack], frame: int
) -> str | None:
    """Give a confirmed arrival to the waiting object it belongs to: one never taken
    (:func:`never_taken`), else the best scored (:func:`claim_score`) of those taken from their
    place at least ``min_carry_s`` before it arrived (what stood there sooner, or since before,
    is another object of its colour: same_colour_handed_back_to_back_clean.mp4, seed 2027
    level3_18_vegetablesorting_1, commit e68221f) and then of the others, whose silhouette area
    is within ``arrival_min_visible_fraction``–``arrival_max_area_ratio`` of the arrival's."""
    cfg = st.config
    c = cand.blob
    in_tray = in_drawer_box(st, c.cx, c.cy)
    for t in waiting:
        if never_taken(st, t, c):
            return t.name
    ranked = sorted(waiting, key=lambda t: claim_score(st, t, c, frame, in_tray))
    arrived = cand.arrived(cfg.arrival_settle_radius_ratio)
    carried = [
        t
        for t in ranked
        if t.departed is None or arrived >= taken_at(t.departed) + cfg.min_carry_s * st.fps
    ]
    ranked = carried + [t for t in ranked if t not in carried]
    for t in ranked:
        a = st.apps[t.name]
        if a.area and not (
            cfg.arrival_min_visible_fraction <= c.area / a.area <= cfg.arrival_max_area_ratio
        ):
            continue
        origin = ORIGIN[t.state]
        t.state = "present"
        t.absent_run = 0
        t.rests.append(Rest(t.name, arrived, frame, c, c, origin))
        return t.name
    return None


def never_taken(st: TrackState, t: ObjectTrack, c: Blob) -> bool:
    """Was ``t``, judged put down and taken again while the hand hid it, never taken: it
    shows up again just where it was put down (box overlap at least ``retake_min_box_iou``),
    and was "taken" within ``retake_mate_s`` of another object of its colour leaving its place
    (the hand carried that one past it)?  Then that rest goes on, and the departure is undone
    (same_colour_handed_back_to_back_clean.mp4, commit e68221f)."""
    cfg = st.config
    dep = t.departed
    if t.state != "missing" or dep is None or not t.rests:
        return False
    rest = t.rests[-1]
    if (
        rest.origin != "placed-retaken"
        or dep.rest is not rest
        or box_iou(c, rest.blob) < cfg.retake_min_box_iou
    ):
        return False
    g = st.groups.get(t.group)
    mates = set(g.members) - {t.name} if g is not None else set()
    if not any(
        d.obj in mates and abs(d.frame - dep.frame) <= cfg.retake_mate_s * st.fps
        for d in st.departures
    ):
        return False
    rest.end = None
    rest.origin = "placed"
    st.departures.remove(dep)
    t.departed = next((d for d in reversed(st.departures) if d.obj == t.name), None)
    t.state = "present"
    t.absent_run = 0
    return True
