"""Tracking the named objects through a video, with the hand as the occluder.

Objects are remembered by *where they rest*.  Each resting object has a footprint (its silhouette
where it was last confirmed), and every analysed frame asks of it: is the footprint visible (not
under the hand region), and does it still show the object's colour?  A visible footprint that lost
its colour means the object left (it was picked); a footprint under the hand says nothing — the
object is *held or hidden*, not gone.  New blobs of a colour that no resting footprint explains
are candidates; one that stays still, away from the hand, for a moment is an arrival and goes to
the object of that colour that left most recently.  Identity therefore comes from history, not
from appearance, once the first frame has told same-coloured objects apart by shape.

Fixtures (bowl, box, drawer) never move; the drawer's tray does, and is measured as the lowest
row of the drawer's colour under its carcass: a step down is an ``open``, a step up a ``close``.
What lay in the tray rides along — it vanishes when the drawer shuts and comes back when it
opens, which is not a pick.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import cv2
import numpy as np
import numpy.typing as npt

from longvil.perception import hand
from longvil.perception.colour import ColourCast, estimate_cast
from longvil.perception.config.hand import HandConfig
from longvil.perception.config.scene import SCENE_DEFAULTS, SceneConfig
from longvil.perception.detect import Detection, detect_objects
from longvil.perception.hand_model import Occluder
from longvil.perception.objects import Appearance, appearances_for, hue_distance, learn
from longvil.perception.segment import (
    Blob,
    Image,
    Mask,
    blob_of,
    blobs,
    components_touching,
    dilate,
    open_mask,
    to_hsv,
)
from longvil.perception.table import TablePlane, estimate_table_plane, table_region

State = Literal["present", "missing", "hidden", "unseen"]
#: seconds a new blob must stay still, clear of the hand, to count as an arrival
CONFIRM_S = 0.2
#: the least of an object (fraction of its silhouette) that shows it arrived: behind the box's
#: wall only a sliver of a lying vegetable can be seen
MIN_VISIBLE = 0.12
#: how far from its lowest point (m) the hand reaches: what the occluder covers beyond is forearm
HAND_RADIUS_M = 0.10
#: fraction of a footprint's visible pixels that must keep the colour for the object to be there
PRESENT_MATCH = 0.55
#: How far (in √area) an object's silhouette, next to its place, must have shifted since the
#: hand touched it to be a move.
MOVED_SHIFT = 0.45
#: Clutter learned since the start, at least this fraction of a departed object's area (the
#: clutter mask is dilated), is no clutter once an object of its colour is away.
UNCLUTTER_AREA = 0.75
#: An object judged taken again under the hand within this long (s) of another of its colour
#: leaving its place, and seen again where it was put, was never taken.
RETAKE_MATE_S = 1.0
#: The least time (s) between the hand taking an object from its place and putting it down
#: elsewhere: an arrival seen sooner after (or before) is another object of its colour.
MIN_CARRY_S = 0.4
ABSENT_MATCH = 0.25


# --------------------------------------------------------------------------------------------
# Records


@dataclass
class Rest:
    """An object staying at one place."""

    obj: str
    start: int  # video frame it was first seen still here (the hand may still touch it)
    confirmed: int  # video frame it was confirmed here (the hand away)
    blob: Blob  # its footprint, refreshed while it is visible (camera drift)
    first: Blob  # its footprint when confirmed
    origin: str  # initial | placed | moved-nearby | rode-drawer | late (| under-hand: events)
    end: int | None = None  # last video frame seen here; None = still here
    touched_since: int | None = None  # first frame of the hand's current contact


@dataclass
class Departure:
    obj: str
    frame: int  # first frame its footprint was seen empty
    touched: int | None  # last frame the hand touched it before that
    rest: Rest


@dataclass
class DrawerReading:
    frame: int
    bottom: float | None  # lowest drawer-coloured row under the carcass (pixels)


@dataclass
class DrawerEvent:
    op: Literal["open", "close"]
    start: int  # last frame of the rest before (or the hand's first stop of its pull)
    end: int  # first frame of the rest after (or the hand's stop at the end of its pull)
    before: float
    after: float
    timed_by: Literal["tray", "hand"] = "tray"


@dataclass
class ObjectTrack:
    name: str
    group: str
    static: bool
    state: State
    rests: list[Rest] = field(default_factory=list)
    absent_run: int = 0
    touch_last: int | None = None
    departed: Departure | None = None

    @property
    def rest(self) -> Rest | None:
        if self.rests and self.rests[-1].end is None:
            return self.rests[-1]
        return None


@dataclass
class Candidate:
    blob: Blob
    anchor: Blob
    first: int
    static_since: int
    untouched: int
    still: int
    last: int = 0  # last frame it was seen
    missed: int = 0  # frames it has not been seen since
    parked: Candidate | None = None  # where it stood still for long before it started to move
    history: list[tuple[int, float, float]] = field(default_factory=list)

    def arrived(self) -> int:
        """The first frame from which it stayed near where it is now (partial occlusion by the
        hand moves a silhouette's centre a little, so this is earlier than ``static_since``)."""
        radius = 0.5 * math.sqrt(max(1, self.blob.area))
        first = self.history[-1][0] if self.history else self.static_since
        for f, x, y in reversed(self.history):
            if math.hypot(x - self.blob.cx, y - self.blob.cy) > radius:
                break
            first = f
        return min(first, self.static_since)


@dataclass
class Group:
    key: str
    members: list[str]
    hue: float
    tol: float
    sat_min: float
    val_min: float
    val_max: float
    val: float
    candidates: list[Candidate] = field(default_factory=list)
    clutter: Mask | None = None
    clutter_seen: Mask | None = None
    clutter_first: Mask | None = None  # the clutter as first learned (at the start)


@dataclass
class Tracking:
    """Everything the tracker learned about a video."""

    objects: list[str]
    fps: float
    frame_count: int
    size: tuple[int, int]  # analysed frame (width, height)
    scale: float  # analysed pixels per original pixel
    plane: TablePlane
    appearances: dict[str, Appearance]
    tracks: dict[str, ObjectTrack]
    departures: list[Departure]
    drawer: str | None
    drawer_readings: list[DrawerReading]
    drawer_events: list[DrawerEvent]
    drawer_open_at_start: bool | None
    drawer_boxes: dict[str, tuple[int, int, int, int]]  # 'closed'/'open': x0, y0, x1, y1
    frames: list[int]  # analysed video frames
    hand_tip: npt.NDArray[np.float64]  # (N, 2), NaN where no hand
    hand_area: npt.NDArray[np.float64]  # (N,)
    touching: dict[str, npt.NDArray[np.bool_]]  # per object: its footprint under the hand
    init_frame: int
    notes: list[str]
    colour: ColourCast = field(default_factory=ColourCast.none)
    #: what the hand model learned (:meth:`longvil.perception.hand_model.Occluder.describe`)
    hand_model: dict[str, Any] = field(default_factory=dict)

    def index(self, frame: int) -> int:
        """Index of the analysed frame nearest to ``frame``."""
        j = int(np.searchsorted(self.frames, frame))
        if j <= 0:
            return 0
        if j >= len(self.frames):
            return len(self.frames) - 1
        return j if self.frames[j] - frame < frame - self.frames[j - 1] else j - 1

    def rest_at(self, name: str, frame: int) -> Rest | None:
        """The rest of ``name`` that covers ``frame`` (confirmed by then), if any."""
        for r in self.tracks[name].rests:
            if r.confirmed <= frame and (r.end is None or frame <= r.end):
                return r
        return None

    def last_rest_before(self, name: str, frame: int) -> Rest | None:
        out = None
        for r in self.tracks[name].rests:
            if r.confirmed <= frame:
                out = r
        return out

    def unit_px(self) -> float:
        """A typical object width in analysed pixels."""
        widths = [
            math.sqrt(a.area) for n, a in self.appearances.items() if a.area > 0 and not a.static
        ]
        return float(np.median(widths)) if widths else 12.0

    def drawer_open_at(self, frame: int) -> bool | None:
        state = self.drawer_open_at_start
        for e in self.drawer_events:
            if e.end <= frame:
                state = e.op == "open"
        return state

    def describe(self) -> dict[str, Any]:
        return {
            "analysed_frames": len(self.frames),
            "size": list(self.size),
            "init_frame": self.init_frame,
            "table": self.plane.describe(),
            "colour_cast": self.colour.describe(),
            "hand_model": dict(self.hand_model),
            "appearances": {n: a.describe() for n, a in self.appearances.items()},
            "drawer_open_at_start": self.drawer_open_at_start,
            "notes": list(self.notes),
        }


def timed_by_hand(tr: Tracking) -> list[DrawerEvent]:
    """The drawer events, each ended by the hand's pull (push) of the tray where the hand shows
    one between the tray's rests that ends before the tray was seen moved
    (:func:`longvil.perception.hand.tray_pull`).  The tray is often out of sight from before the
    drawer action until after the next put-down (the arm reaching past it), and the put-down
    would seem to come first.  Applying it twice changes nothing."""
    box = tr.drawer_boxes.get("closed") or tr.drawer_boxes.get("open")
    if box is None or not tr.drawer_events:
        return list(tr.drawer_events)
    idx = hand.dwells(tr.hand_tip, tr.frames, tr.fps)
    out: list[DrawerEvent] = []
    for e in tr.drawer_events:
        travel = abs(e.after - e.before)
        pull = hand.tray_pull(
            tr.hand_tip, tr.frames, idx, (box[0], box[2]), e.op, travel, e.start, e.end
        )
        if pull is None or pull[1] >= e.end:
            out.append(e)  # no pull, or the tray was seen moved first
            continue
        out.append(replace(e, start=max(e.start, pull[0]), end=pull[1], timed_by="hand"))
    return out


# --------------------------------------------------------------------------------------------
# Colour groups


def _groups(apps: dict[str, Appearance]) -> dict[str, Group]:
    out: dict[str, Group] = {}
    for name, a in apps.items():
        if a.hue is None:
            continue
        out.setdefault(
            a.color, Group(a.color, [], a.hue, a.hue_tol, 255, 255, 0, 0)
        ).members.append(name)
    for g in out.values():
        ms = [apps[n] for n in g.members]
        hs = np.array([m.hue for m in ms if m.hue is not None], dtype=np.float64)
        ang = np.radians(hs * 2.0)
        g.hue = float((np.degrees(np.arctan2(np.sin(ang).mean(), np.cos(ang).mean())) / 2.0) % 180)
        g.tol = max(m.hue_tol for m in ms) + float(
            max((hue_distance(h, g.hue) for h in hs), default=0.0)
        )
        g.sat_min = min(m.sat_min for m in ms)
        g.val_min = min(m.val_min for m in ms)
        g.val_max = max(m.val_max for m in ms)
        vals = [m.val for m in ms if m.val > 0]
        g.val = float(np.median(vals)) if vals else 0.5 * (g.val_min + g.val_max)
    return out


def label_map(hsv: Image, groups: Sequence[Group]) -> npt.NDArray[np.int8]:
    """Each pixel's colour group (index into ``groups``) or −1: the nearest group in hue and
    brightness among those whose ranges admit it."""
    lab = np.full(hsv.shape[:2], -1, dtype=np.int8)
    if not groups:
        return lab
    h, s, v = (np.asarray(c, dtype=np.uint8) for c in cv2.split(np.ascontiguousarray(hsv)))
    # Every term depends on one 8-bit channel: it is worked out once per channel value (a
    # 256-entry table, with exactly the per-pixel arithmetic) and looked up per pixel — and
    # only for the pixels saturated enough for some group (the table and the hand are not).
    levels = np.arange(256, dtype=np.uint8)
    vf = levels.astype(np.float32)
    sat_ok = np.zeros(256, dtype=bool)
    for g in groups:
        sat_ok |= levels >= g.sat_min
    idx = np.flatnonzero(_lookup(s, sat_ok))
    if not idx.size:
        return lab
    hc, sc, vc = h.ravel()[idx], s.ravel()[idx], v.ravel()[idx]
    best = np.full(idx.size, np.inf, dtype=np.float32)
    out = np.full(idx.size, -1, dtype=np.int8)
    for gi, g in enumerate(groups):
        hue_d = hue_distance(levels, g.hue) / np.float32(g.tol)
        admit = (hue_d <= 1.0)[hc] & (levels >= g.sat_min)[sc]
        admit &= ((vf >= g.val_min) & (vf <= g.val_max))[vc]
        if not admit.any():
            continue
        spread = np.float32(max(30.0, 0.35 * g.val))
        d = hue_d[hc] + (np.float32(0.6) * np.abs(vf - np.float32(g.val)) / spread)[vc]
        better = admit & (d < best)
        best[better] = d[better]
        out[better] = gi
    lab.ravel()[idx] = out
    return lab


def _lookup(channel: Image, table: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """``table[channel]`` for an 8-bit channel and a 256-entry table (bool or float32), by
    OpenCV's table lookup (several times faster than NumPy's indexing)."""
    if table.dtype == np.bool_:
        return np.asarray(cv2.LUT(channel, table.astype(np.uint8)), dtype=np.uint8).view(np.bool_)
    return np.asarray(cv2.LUT(channel, table), dtype=table.dtype)


# --------------------------------------------------------------------------------------------
# The tracker


@dataclass
class TrackerParams:
    fps: float
    stride: int
    min_skin_area: int
    dilate_px: int

    @property
    def confirm_frames(self) -> int:
        return max(2, math.ceil(CONFIRM_S * self.fps / self.stride))


def _fp_mask(b: Blob, shape: tuple[int, int]) -> Mask:
    return b.full_mask(shape)


def _overlap_fraction(b: Blob, mask: Mask) -> float:
    sub = mask[b.y0 : b.y1, b.x0 : b.x1]
    return float((sub & b.mask).sum()) / max(1, b.area)


class Tracker:
    """Feeds on analysed frames in order; :meth:`finish` returns the :class:`Tracking`."""

    def __init__(
        self,
        object_list: Sequence[str],
        fps: float,
        frame_count: int,
        stride: int,
        scale: float,
        scene: SceneConfig = SCENE_DEFAULTS,
        hand_config: HandConfig | None = None,
    ) -> None:
        self.scene = scene
        self.hand_config = hand_config or HandConfig()
        self.objects = list(object_list)
        self.fps = fps
        self.frame_count = frame_count
        self.stride = stride
        self.scale = scale
        self.apps = appearances_for(self.objects, scene.appearance)
        self.notes: list[str] = []
        self.frames: list[int] = []
        self.tips: list[tuple[float, float]] = []
        self.hand_areas: list[float] = []
        self.touch_rows: list[dict[str, bool]] = []
        self.departures: list[Departure] = []
        self.tracks: dict[str, ObjectTrack] = {}
        self.groups: dict[str, Group] = {}
        self.group_list: list[Group] = []
        self.started = False
        self.drawer: str | None = next(
            (n for n in self.objects if self.apps[n].kind.value == "drawer"), None
        )
        self.drawer_readings: list[DrawerReading] = []
        self.drawer_events: list[DrawerEvent] = []
        self.drawer_boxes: dict[str, tuple[int, int, int, int]] = {}
        self.drawer_open_at_start: bool | None = None
        self._drawer_cols: tuple[int, int] | None = None
        self._drawer_top = 0
        self._carcass_rows = 1
        self._drawer_rest: tuple[int, int, float] | None = None  # (start, last, bottom)
        self._drawer_run: list[tuple[int, float]] = []
        self._drawer_state: bool | None = None
        self.init_frame = -1
        self.plane: TablePlane | None = None
        self.obj_scale = 1.0
        self.colour = ColourCast.none()

    # -- initialisation ---------------------------------------------------------------------

    def _start(self, frame: int, rgb: Image, hsv: Image) -> None:
        h, w = hsv.shape[:2]
        self.shape = (h, w)
        self.occluder = Occluder.start(rgb, hsv, self.fps, self.hand_config)
        op = self.occluder.params
        self.params = TrackerParams(self.fps, self.stride, op.min_skin_area, op.dilate_px)
        plane, table = estimate_table_plane(rgb, self.scene.table)
        self.table_val = float(np.median(hsv[..., 2][table])) if table.any() else 180.0
        occ = self.occluder.parts(hsv).region
        dets, obj_scale, notes = detect_objects(hsv, self.apps, plane, table, occ, self.scene)
        self.notes += notes
        self.obj_scale = obj_scale
        self.plane = plane.with_scale(obj_scale)
        self.init_frame = frame
        for name in self.objects:
            a = self.apps[name]
            d = dets.get(name)
            if d is not None:
                pix = hsv[d.blob.y0 : d.blob.y1, d.blob.x0 : d.blob.x1][d.blob.mask]
                self.apps[name] = learn(a, pix, float(d.blob.area), self.scene.appearance)
        self.occluder.add_objects(
            hsv,
            [d.blob.full_mask(self.shape) for n, d in dets.items() if self.apps[n].hue is not None],
        )
        self.groups = _groups(self.apps)
        self.group_list = list(self.groups.values())
        self._gindex = {g.key: i for i, g in enumerate(self.group_list)}
        # the learned colours see more of each object (its shaded side): grow the footprints
        lab = label_map(hsv, self.group_list)
        lab[occ] = -1
        taken = np.zeros(self.shape, dtype=bool)
        for d in dets.values():
            taken |= d.blob.full_mask(self.shape)
        for name, d in list(dets.items()):
            g = self.groups.get(self.apps[name].color)
            if g is None or self.apps[name].static:
                continue
            grown = _grow(d.blob, lab == self._gindex[g.key], taken)
            if grown is not None:
                dets[name] = Detection(name, grown, d.cost)
                self.apps[name] = replace(self.apps[name], area=float(grown.area))
        for name in self.objects:
            a = self.apps[name]
            d = dets.get(name)
            tr = ObjectTrack(name, a.color, a.static, "unseen")
            if d is not None:
                tr.state = "present"
                tr.rests.append(Rest(name, frame, frame, d.blob, d.blob, "initial"))
            elif a.hue is None:
                self.notes.append(f"{name}: achromatic and not found; it is not tracked")
            self.tracks[name] = tr
        if self.drawer is not None and self.drawer in dets:
            self._init_drawer(dets[self.drawer])
        self.started = True

    def _init_drawer(self, d: Detection) -> None:
        b = d.blob
        inset = max(1, b.width // 8)
        self._drawer_cols = (b.x0 + inset, b.x1 - inset)
        self._drawer_top = b.y0
        # rows at the top of the first sighting that are the carcass, open or closed
        self._carcass_rows = max(1, b.height // 4)
        # a closed unit is wider than tall in the picture (top and front faces); an open one
        # shows the tray below it too
        ratio = b.aspect / max(
            1e-6, self.apps[d.name].shape.image_aspect(self.scene.appearance.camera_elevation_deg)
        )
        self.drawer_open_at_start = bool(ratio < 0.85)
        self._drawer_state = self.drawer_open_at_start
        self.drawer_boxes["open" if self.drawer_open_at_start else "closed"] = (
            b.x0,
            b.y0,
            b.x1,
            b.y1,
        )

    # -- per frame --------------------------------------------------------------------------

    def feed(self, frame: int, rgb: Image) -> None:
        if not self.started:
            # the video's colour cast, from the table of the first (hand-free) frame: every
            # colour from here on is judged with it removed
            self.colour = estimate_cast(rgb, table_region(rgb, self.scene.table), self.hand_config)
        rgb = self.colour.apply(rgb)
        hsv = to_hsv(rgb)
        if not self.started:
            self._start(frame, rgb, hsv)
        parts = self.occluder.observe(frame, rgb, hsv)
        occ, core = parts.region, parts.core
        lab = label_map(hsv, self.group_list)
        lab[core] = -1
        self.frames.append(frame)
        self.hand_areas.append(float(core.sum()))
        tip = _tip(core)
        self.tips.append(tip)
        hand = self._hand_region(occ, tip)
        touch_row: dict[str, bool] = {}
        masks = {g.key: lab == i for i, g in enumerate(self.group_list)}
        coloured = lab >= 0
        # what an empty place looks like: the table (or a shadow on it), unsaturated, or an
        # object resting there that it stood on or in (its colour within its footprint)
        bare = (hsv[..., 1] < 70) & (hsv[..., 2] > 0.35 * self.table_val) & ~occ
        present = [
            (t, t.rest.blob, masks[t.group])
            for t in self.tracks.values()
            if t.rest is not None and t.state == "present" and t.group in masks
        ]
        for tr in self.tracks.values():
            own = masks.get(tr.group)
            empty = bare
            cover = occ
            if own is not None and tr.rest is not None and tr.state == "present":
                # what another coloured object covers is hidden, not empty — unless that object
                # was resting there first (it is what this one stood on or in)
                cover = occ | (coloured & ~own)
                b, start = tr.rest.blob, tr.rest.start
                under = np.zeros(b.mask.shape, dtype=bool)
                for t, ob, gm in present:
                    if t is tr or t.rest is None or t.rest.start >= start:
                        continue
                    # its silhouette now and when it was confirmed: what stood on it hid part
                    # of it meanwhile, and its footprint followed what was left to see
                    for fb in (ob, t.rest.first):
                        x0, y0 = max(b.x0, fb.x0), max(b.y0, fb.y0)
                        x1, y1 = min(b.x1, fb.x1), min(b.y1, fb.y1)
                        if x0 >= x1 or y0 >= y1:
                            continue
                        under[y0 - b.y0 : y1 - b.y0, x0 - b.x0 : x1 - b.x0] |= (
                            fb.mask[y0 - fb.y0 : y1 - fb.y0, x0 - fb.x0 : x1 - fb.x0]
                            & gm[y0:y1, x0:x1]
                        )
                if under.any():
                    empty = bare.copy()
                    empty[b.y0 : b.y1, b.x0 : b.x1] |= under
                    cover = cover.copy()
                    cover[b.y0 : b.y1, b.x0 : b.x1] &= ~under
                holder = self._holder(tr)
                if holder is not None and holder in masks:
                    empty = empty | masks[holder]
                    cover = cover & ~masks[holder]
            touch_row[tr.name] = self._update_present(tr, frame, hand, cover, own, empty)
        self.touch_rows.append(touch_row)
        for g in self.group_list:
            self._arrivals(g, frame, occ, hand, masks[g.key])
        if self.drawer is not None and self._drawer_cols is not None:
            self._update_drawer(frame, occ, masks.get(self.apps[self.drawer].color))

    def _in_container(self, b: Blob) -> bool:
        """Does ``b``'s centre lie within a container's silhouette (box, bowl or drawer)?"""
        for name, t in self.tracks.items():
            if t.static and t.rests and self.apps[name].shape.container:
                cb = t.rests[0].blob
                if cb.x0 <= b.cx <= cb.x1 and cb.y0 <= b.cy <= cb.y1:
                    return True
        return False

    def _holder(self, tr: ObjectTrack) -> str | None:
        """The colour group of a chromatic container (box, drawer) ``tr`` rests in, if any."""
        rest = tr.rest
        if rest is None or tr.static:
            return None
        for name, t in self.tracks.items():
            if not t.static or not t.rests or self.apps[name].hue is None:
                continue
            cb = t.rests[0].blob
            box = self.drawer_boxes.get("open") if name == self.drawer else None
            x0, y0, x1, y1 = box if box is not None else (cb.x0, cb.y0, cb.x1, cb.y1)
            if x0 <= rest.blob.cx <= x1 and y0 <= rest.blob.cy <= y1:
                return t.group
        return None

    def _update_present(
        self,
        tr: ObjectTrack,
        frame: int,
        occ: Mask,
        cover: Mask,
        gmask: Mask | None,
        empty: Mask,
    ) -> bool:
        rest = tr.rest
        if rest is None or tr.state != "present":
            return False
        b = rest.blob
        under = _overlap_fraction(b, occ)
        touched = under > 0.03
        if touched:
            tr.touch_last = frame
            if rest.touched_since is None:
                rest.touched_since = frame
        if tr.static or gmask is None:
            return touched
        sub_o = cover[b.y0 : b.y1, b.x0 : b.x1] & b.mask
        vis_frac = 1.0 - float(sub_o.sum()) / max(1, b.area)
        if vis_frac < 0.6:
            return touched
        sub_g = gmask[b.y0 : b.y1, b.x0 : b.x1] & b.mask
        visible = b.area - int(sub_o.sum())
        match = float((sub_g & ~sub_o).sum()) / max(1, visible)
        bare = float((empty[b.y0 : b.y1, b.x0 : b.x1] & b.mask & ~sub_o).sum()) / max(1, visible)
        if match < ABSENT_MATCH and bare >= 0.5:
            tr.absent_run += 1
            if tr.absent_run >= 2:
                self._depart(tr, frame)
            return touched
        tr.absent_run = 0
        if match >= PRESENT_MATCH and not touched:
            self._refresh(tr, rest, frame, gmask, occ)
        elif (
            rest.touched_since is not None
            and not touched
            and bare >= 0.5
            and not self._in_container(b)
        ):
            # a quarter to a half of its place still shows its colour, the rest bare table, the
            # hand gone: it may have been put down so near that the two places overlap (not in
            # a container, where what is put in next hides and jostles it)
            self._refresh(tr, rest, frame, gmask, occ, nearby_only=True)
        return touched

    def _refresh(
        self,
        tr: ObjectTrack,
        rest: Rest,
        frame: int,
        gmask: Mask,
        occ: Mask,
        nearby_only: bool = False,
    ) -> None:
        """Follow slow camera drift, and notice an object put down next to where it stood
        (``nearby_only``: only that, looked for up to one silhouette's size away)."""
        b = rest.blob
        pad = max(4, b.width // 2, b.height // 2)
        if nearby_only:
            pad = max(b.width, b.height)
        h, w = self.shape
        x0, y0 = max(0, b.x0 - pad), max(0, b.y0 - pad)
        x1, y1 = min(w, b.x1 + pad), min(h, b.y1 + pad)
        sub = gmask[y0:y1, x0:x1] & ~occ[y0:y1, x0:x1]
        fp = np.zeros_like(sub)
        fp[b.y0 - y0 : b.y1 - y0, b.x0 - x0 : b.x1 - x0] = b.mask
        import cv2

        n, lab = cv2.connectedComponents(sub.astype(np.uint8), connectivity=8)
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
        if (dilate(union, 2) & occ[y0:y1, x0:x1]).any():  # still in the hand
            return
        nb = blob_of(union, x0, y0)
        if nb is None:
            return
        ratio = nb.area / max(1, b.area)
        if not 0.75 <= ratio <= 1.33:
            return
        touched_since = rest.touched_since
        shift = math.hypot(nb.cx - b.cx, nb.cy - b.cy)
        if touched_since is not None and shift > MOVED_SHIFT * math.sqrt(max(1, b.area)):
            # picked and put down so near that the footprints overlap
            rest.touched_since = None
            rest.end = self.frames[-2] if len(self.frames) > 1 else frame
            dep = Departure(tr.name, touched_since, touched_since, rest)
            self.departures.append(dep)
            tr.rests.append(Rest(tr.name, touched_since, frame, nb, nb, "moved-nearby"))
            return
        if nearby_only:
            return  # (nothing moved: the hand's contact goes on counting)
        rest.touched_since = None
        rest.blob = nb

    def _unclutter(self, tr: ObjectTrack, b: Blob) -> None:
        """Of its colour, what stood next to where an object just left — or, anywhere, showed up
        since the start the size of the object — may be that object, put down so near that its
        old place still looked taken or while the arm hid its old place (what no footprint
        explained while nothing of the colour was away was learned as clutter): it is clutter
        no more."""
        g = self.groups.get(tr.group)
        if g is None or g.clutter is None:
            return
        pad = max(b.width, b.height)
        h, w = self.shape
        y0, y1 = max(0, b.y0 - pad), min(h, b.y1 + pad)
        x0, x1 = max(0, b.x0 - pad), min(w, b.x1 + pad)
        g.clutter = g.clutter.copy()
        g.clutter[y0:y1, x0:x1] = False
        area = self.apps[tr.name].area
        if g.clutter_first is None or not area:
            return
        # an object's worth of its colour that showed up unexplained since the start, away from
        # the others of its colour, may be this object, put down while its old place still
        # looked taken (the arm hid it)
        others = [
            t.rest.blob
            for n in g.members
            if n != tr.name and (t := self.tracks[n]).rest is not None
        ]
        for c in blobs(g.clutter & ~g.clutter_first, int(UNCLUTTER_AREA * area)):
            if not any(_adjoins(c, o) for o in others):
                g.clutter[c.y0 : c.y1, c.x0 : c.x1] &= ~c.mask

    def _depart(self, tr: ObjectTrack, frame: int) -> None:
        rest = tr.rest
        assert rest is not None
        self._unclutter(tr, rest.blob)
        prev = self.frames[-3] if len(self.frames) >= 3 else rest.confirmed
        rest.end = max(rest.confirmed, prev)
        tr.state = "missing"
        tr.absent_run = 0
        dep = Departure(
            tr.name, self.frames[-2] if len(self.frames) >= 2 else frame, tr.touch_last, rest
        )
        tr.departed = dep
        self.departures.append(dep)

    def _depart_now(self, tr: ObjectTrack, frame: int) -> None:
        rest = tr.rest
        assert rest is not None
        self._unclutter(tr, rest.blob)
        rest.end = rest.confirmed
        tr.state = "missing"
        tr.absent_run = 0
        dep = Departure(tr.name, frame, rest.confirmed, rest)
        tr.departed = dep
        self.departures.append(dep)

    def _explained(self, g: Group) -> Mask:
        explained = np.zeros(self.shape, dtype=bool)
        for n in g.members:
            r = self.tracks[n].rest
            if r is not None and self.tracks[n].state == "present":
                bb = r.blob
                explained[bb.y0 : bb.y1, bb.x0 : bb.x1] |= bb.mask
        return dilate(explained, 2)

    def _hand_region(self, occ: Mask, tip: tuple[float, float]) -> Mask:
        """The part of the occluder around the hand (its lowest point): what the hand can hold.
        The forearm lying beside an object does not hold it."""
        if math.isnan(tip[0]) or self.plane is None:
            return np.zeros_like(occ)
        sx, _ = self.plane.local_scale(tip[0], tip[1])
        radius = HAND_RADIUS_M / max(sx, 1e-6)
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

    def _arrivals(self, g: Group, frame: int, occ: Mask, hand: Mask, gmask: Mask) -> None:
        waiting = [
            self.tracks[n]
            for n in g.members
            if self.tracks[n].state in ("missing", "hidden", "unseen")
        ]
        if not waiting:
            g.candidates.clear()
            # while nothing of this colour is away, whatever of it no footprint explains is
            # clutter (a vegetable's green stem next to the green block): remember it
            every = max(1, round(0.5 * self.fps / self.stride))
            if len(self.frames) % every == 1 or g.clutter is None:
                free = open_mask(gmask & ~self._explained(g) & ~dilate(occ, 6), 1)
                # only what stays: seen now and half a second ago
                seen_free = dilate(free, 3)
                g.clutter = seen_free if g.clutter_seen is None else seen_free & g.clutter_seen
                g.clutter_seen = seen_free
                if g.clutter_first is None:
                    g.clutter_first = dilate(seen_free, 2)
            return
        free = open_mask(gmask & ~self._explained(g), 1)
        if g.clutter is not None:
            free &= ~g.clutter
        min_area = max(8, int(MIN_VISIBLE * min(self.apps[t.name].area or 40.0 for t in waiting)))
        comps = blobs(free, min_area)
        occ_wide = dilate(hand, 1)
        long_still = max(self.params.confirm_frames + 1, math.ceil(1.0 * self.fps / self.stride))
        new: list[Candidate] = []
        retaken: list[Candidate] = []
        for c in comps:
            prev = _match_candidate(c, g.candidates)
            touching = _overlap_fraction(c, occ_wide) > 0.0
            if prev is None:
                cand = Candidate(c, c, frame, frame, 0 if touching else 1, 1, frame)
            else:
                still = (
                    math.hypot(c.cx - prev.anchor.cx, c.cy - prev.anchor.cy)
                    <= max(2.5, 0.15 * math.sqrt(c.area))
                    and 0.65 <= c.area / max(1, prev.anchor.area) <= 1.5
                )
                if still:
                    cand = Candidate(
                        c,
                        prev.anchor,
                        prev.first,
                        prev.static_since,
                        0 if touching else prev.untouched + 1,
                        prev.still + 1,
                        frame,
                        parked=prev.parked,
                    )
                else:
                    parked = prev if prev.still >= long_still else prev.parked
                    cand = Candidate(
                        c, c, prev.first, frame, 0 if touching else 1, 1, frame, parked=parked
                    )
                    if parked is not None:
                        away = math.hypot(c.cx - parked.anchor.cx, c.cy - parked.anchor.cy)
                        if away > 0.6 * math.sqrt(parked.anchor.area):
                            retaken.append(parked)  # it is being carried off
                            cand.parked = None
            cand.history = [*(prev.history if prev is not None else [])[-200:], (frame, c.cx, c.cy)]
            new.append(cand)
        # a candidate that stood still under the hand for a while and has been gone for a moment
        # was put down and taken again without the hand ever leaving it
        matched_prev = {id(m) for m in (_match_candidate(c.blob, g.candidates) for c in new) if m}
        fresh = [c for c in new if c.still <= 1]
        for old in g.candidates:
            if id(old) in matched_prev:
                continue
            old.missed += 1
            if old.still >= long_still:
                # it stood still for long under the hand: it was put down.  Out of sight now —
                # under the hand, or carried off?  Carried off once it shows up elsewhere.
                elsewhere = any(
                    math.hypot(c.blob.cx - old.anchor.cx, c.blob.cy - old.anchor.cy)
                    > 0.6 * math.sqrt(old.anchor.area)
                    for c in fresh
                )
                if elsewhere or old.missed > math.ceil(1.5 * self.fps / self.stride):
                    retaken.append(old)
                else:
                    new.append(old)
                continue
            if old.missed <= max(2, math.ceil(0.25 * self.fps / self.stride)):
                new.append(old)  # keep it a moment: a flicker of the mask is not a pick-up
        for old in retaken:
            who = self._claim(g, old, waiting, old.last)
            if who is None:
                continue
            t = self.tracks[who]
            assert t.rest is not None
            t.rest.origin = "placed-retaken"
            self._depart_now(t, frame)
            waiting = [w for w in waiting if w.name != who] + [t]
        g.candidates = new
        need = self.params.confirm_frames
        for cand in list(g.candidates):
            if cand.missed == 0 and cand.untouched >= need and cand.still >= need:
                who = self._claim(g, cand, waiting, frame)
                if who is not None:
                    g.candidates.remove(cand)
                    waiting = [t for t in waiting if t.name != who]
                    if not waiting:
                        g.candidates.clear()
                        return

    def _claim(
        self, g: Group, cand: Candidate, waiting: list[ObjectTrack], frame: int
    ) -> str | None:
        """Give a confirmed arrival to the waiting object it belongs to."""
        c = cand.blob
        in_tray = self._in_drawer_box(c.cx, c.cy)

        def score(t: ObjectTrack) -> float:
            a = self.apps[t.name]
            size = abs(math.log(max(1.0, c.area) / max(1.0, a.area or c.area)))
            recency = 0.0
            if t.departed is not None:
                recency = (frame - t.departed.frame) / max(1.0, self.fps) * 0.05
            bonus = -1.0 if (t.state == "hidden" and in_tray) else 0.0
            if t.state == "hidden" and not in_tray:
                bonus = 3.0
            return size + recency + bonus

        for t in waiting:
            if self._never_taken(t, c):
                return t.name
        ranked = sorted(waiting, key=score)
        # an object put down there was taken from its place a carry's time before: what stood
        # there sooner (or since before) is another object
        arrived = cand.arrived()
        carried = [
            t
            for t in ranked
            if t.departed is None or arrived >= _taken_at(t.departed) + MIN_CARRY_S * self.fps
        ]
        ranked = carried + [t for t in ranked if t not in carried]
        for t in ranked:
            a = self.apps[t.name]
            if a.area and not MIN_VISIBLE <= c.area / a.area <= 3.0:
                continue
            origin = {"missing": "placed", "hidden": "rode-drawer", "unseen": "late"}[t.state]
            t.state = "present"
            t.absent_run = 0
            t.rests.append(Rest(t.name, cand.arrived(), frame, c, c, origin))
            return t.name
        return None

    def _never_taken(self, t: ObjectTrack, c: Blob) -> bool:
        """Was ``t``, judged put down and taken again while the hand hid it, never taken: it
        shows up again just where it was put down, and was "taken" just as another object of
        its colour left its place (the hand carried that one past it)?  Then that rest goes on,
        and the departure is undone."""
        dep = t.departed
        if t.state != "missing" or dep is None or not t.rests:
            return False
        rest = t.rests[-1]
        if rest.origin != "placed-retaken" or dep.rest is not rest or _box_iou(c, rest.blob) < 0.5:
            return False
        # ... just as the hand took another object of its colour (carried past it)
        g = self.groups.get(t.group)
        mates = set(g.members) - {t.name} if g is not None else set()
        if not any(
            d.obj in mates and abs(d.frame - dep.frame) <= RETAKE_MATE_S * self.fps
            for d in self.departures
        ):
            return False
        rest.end = None
        rest.origin = "placed"
        self.departures.remove(dep)
        t.departed = next((d for d in reversed(self.departures) if d.obj == t.name), None)
        t.state = "present"
        t.absent_run = 0
        return True

    # -- the drawer -------------------------------------------------------------------------

    def _in_drawer_box(self, x: float, y: float) -> bool:
        box = self.drawer_boxes.get("open")
        if box is None:
            return False
        x0, y0, x1, y1 = box
        return x0 <= x <= x1 and y0 <= y <= y1

    def _update_drawer(self, frame: int, occ: Mask, dmask: Mask | None) -> None:
        assert self._drawer_cols is not None
        if dmask is None:
            return
        c0, c1 = self._drawer_cols
        region = dmask[self._drawer_top :, c0:c1]
        # the tray is joined to the carcass: drawer-coloured pixels apart from it (an orange
        # object in front of the drawer under a warm light) are not the tray
        seed = np.zeros_like(region)
        seed[: max(1, self._carcass_rows)] = True
        region = components_touching(region, seed)
        occ_cols = occ[self._drawer_top :, c0:c1].any(axis=0)
        has = region.any(axis=0)
        bottoms = region.shape[0] - 1 - np.argmax(region[::-1, :], axis=0)
        ok = has & ~occ_cols
        value: float | None = None
        if ok.sum() >= 0.4 * len(ok):
            value = float(np.median(bottoms[ok])) + self._drawer_top
        self.drawer_readings.append(DrawerReading(frame, value))
        if value is None:
            self._drawer_run.clear()
            return
        run = self._drawer_run
        if run and abs(value - float(np.median([v for _, v in run]))) > 2.0:
            run.clear()
        run.append((frame, value))
        if len(run) < self.params.confirm_frames + 1:
            return
        level = float(np.median([v for _, v in run]))
        if self._drawer_rest is None:
            self._drawer_rest = (run[0][0], frame, level)
            return
        start, last, prev_level = self._drawer_rest
        travel = max(4.0, 0.22 * self._drawer_height())
        if abs(level - prev_level) <= travel:
            self._drawer_rest = (start, frame, prev_level)
            return
        op: Literal["open", "close"] = "open" if level > prev_level else "close"
        event = DrawerEvent(op, last, run[0][0], prev_level, level)
        self.drawer_events.append(event)
        if self.drawer_open_at_start is None or (
            len(self.drawer_events) == 1 and self.drawer_open_at_start != (op == "close")
        ):
            self.drawer_open_at_start = op == "close"
        self._drawer_state = op == "open"
        self._drawer_rest = (run[0][0], frame, level)
        self._after_drawer(event)

    def _drawer_height(self) -> float:
        box = self.drawer_boxes.get("closed") or self.drawer_boxes.get("open")
        assert box is not None
        return float(box[3] - box[1])

    def _after_drawer(self, event: DrawerEvent) -> None:
        """Objects in the tray ride along: those that vanished while it closed are hidden in it;
        the open tray's box is remembered (objects arriving there are in the drawer)."""
        d = self.tracks[self.drawer] if self.drawer else None
        if d is None or d.rest is None:
            return
        b = d.rest.blob
        if event.op == "open":
            self.drawer_boxes["open"] = (b.x0, b.y0, b.x1, round(event.after) + 1)
        else:
            if "open" not in self.drawer_boxes:
                self.drawer_boxes["open"] = (b.x0, b.y0, b.x1, round(event.before) + 1)
            for t in self.tracks.values():
                dep = t.departed
                if t.state != "missing" or dep is None:
                    continue
                if (
                    dep.frame < event.start - 2 * self.stride
                    or dep.frame > event.end + 2 * self.stride
                ):
                    continue
                rb = dep.rest.blob
                if self._in_drawer_box(rb.cx, rb.cy):
                    t.state = "hidden"
                    if dep in self.departures:
                        self.departures.remove(dep)
                    t.departed = None
                    dep.rest.end = event.end

    # -- the result -------------------------------------------------------------------------

    def finish(self) -> Tracking:
        if not self.started or self.plane is None:
            raise ValueError("no frames were analysed")
        n = len(self.frames)
        touching = {
            name: np.array([row.get(name, False) for row in self.touch_rows], dtype=bool)
            for name in self.objects
        }
        if self.drawer is not None and "closed" not in self.drawer_boxes:
            box = self.drawer_boxes.get("open")
            if box is not None and self.drawer_events:
                first = self.drawer_events[0]
                closed_bottom = first.before if first.op == "open" else first.after
                self.drawer_boxes["closed"] = (
                    box[0],
                    box[1],
                    box[2],
                    round(closed_bottom) + 1,
                )
        h, w = self.shape
        tr = Tracking(
            self.objects,
            self.fps,
            self.frame_count,
            (w, h),
            self.scale,
            self.plane,
            self.apps,
            self.tracks,
            sorted(self.departures, key=lambda d: d.frame),
            self.drawer,
            self.drawer_readings,
            self.drawer_events,
            self.drawer_open_at_start,
            dict(self.drawer_boxes),
            list(self.frames),
            np.array(self.tips, dtype=np.float64).reshape(n, 2),
            np.array(self.hand_areas, dtype=np.float64),
            touching,
            self.init_frame,
            list(self.notes),
            self.colour,
            self.occluder.describe() if self.started else {},
        )
        tr.drawer_events = timed_by_hand(tr)
        return tr


def _grow(b: Blob, gmask: Mask, taken: Mask) -> Blob | None:
    """``b`` with the pixels of its colour connected to it that no other footprint holds."""
    import cv2

    h, w = gmask.shape
    pad = max(3, b.width // 3, b.height // 3)
    x0, y0 = max(0, b.x0 - pad), max(0, b.y0 - pad)
    x1, y1 = min(w, b.x1 + pad), min(h, b.y1 + pad)
    own = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    own[b.y0 - y0 : b.y1 - y0, b.x0 - x0 : b.x1 - x0] = b.mask
    sub = (gmask[y0:y1, x0:x1] & ~(taken[y0:y1, x0:x1] & ~own)) | own
    _n, lab = cv2.connectedComponents(sub.astype(np.uint8), connectivity=8)
    hit = np.unique(lab[own])
    union = np.isin(lab, hit[hit > 0])
    out = blob_of(union, x0, y0)
    if out is None or out.area > 2.0 * b.area:
        return None
    return out


def _adjoins(c: Blob, b: Blob) -> bool:
    """Does ``c``'s box reach within half a silhouette's size of ``b``'s box?"""
    pad = 0.5 * math.sqrt(max(1, b.area))
    return c.x0 <= b.x1 + pad and b.x0 - pad <= c.x1 and c.y0 <= b.y1 + pad and b.y0 - pad <= c.y1


def _taken_at(d: Departure) -> int:
    """The earliest the hand can have taken the object that left: when its last contact with
    it began (the hand may hide the place until after the put-down, so the contact's end is
    no bound), else when its place was first seen empty."""
    if d.rest.touched_since is not None:
        return min(d.rest.touched_since, d.frame)
    return d.frame if d.touched is None else min(d.touched, d.frame)


def _box_iou(a: Blob, b: Blob) -> float:
    """Intersection over union of two silhouettes' boxes."""
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    if w <= 0 or h <= 0:
        return 0.0
    inter = float(w * h)
    return inter / (a.width * a.height + b.width * b.height - inter)


def _match_candidate(c: Blob, cands: Sequence[Candidate]) -> Candidate | None:
    best, best_d = None, math.inf
    for k in cands:
        d = math.hypot(c.cx - k.blob.cx, c.cy - k.blob.cy)
        if d < best_d and d <= max(3.0, 0.6 * math.sqrt(max(c.area, k.blob.area))):
            best, best_d = k, d
    return best


def _tip(core: Mask) -> tuple[float, float]:
    """The hand's lowest point (the arm enters from the top of the picture)."""
    if not core.any():
        return (math.nan, math.nan)
    rows = np.nonzero(core.any(axis=1))[0]
    y1 = int(rows.max())
    band = core[max(0, y1 - 6) : y1 + 1]
    ys, xs = np.nonzero(band)
    return float(xs.mean()), float(ys.mean() + max(0, y1 - 6))


def track(
    frames: Iterable[tuple[int, Image]],
    object_list: Sequence[str],
    fps: float,
    frame_count: int,
    stride: int,
    scale: float,
    scene: SceneConfig = SCENE_DEFAULTS,
    hand_config: HandConfig | None = None,
) -> Tracking:
    """Track ``object_list`` through ``(video frame, analysed RGB frame)`` pairs, in order
    (``scene``: the thresholds of detection, appearance and the table plane; ``hand_config``:
    the hand model's, the defaults where ``None``)."""
    tracker = Tracker(object_list, fps, frame_count, stride, scale, scene, hand_config)
    for idx, rgb in frames:
        tracker.feed(idx, rgb)
    return tracker.finish()
