"""The tracker's result records: where each object rested, when it left, the drawer's readings
and events, the candidates and colour groups the tracker keeps while it runs, and
:class:`Tracking`, everything it learned about a video."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from longvil.perception.colour import ColourCast
from longvil.perception.config.hand import HandConfig
from longvil.perception.config.tracking import TrackingConfig
from longvil.perception.objects import Appearance
from longvil.perception.segment import Blob, Mask
from longvil.perception.table import TablePlane

State = Literal["present", "missing", "hidden", "unseen"]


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
    """An object leaving its place (its footprint seen empty)."""

    obj: str
    frame: int  # first frame its footprint was seen empty
    touched: int | None  # last frame the hand touched it before that
    rest: Rest


@dataclass
class DrawerReading:
    """The tray's level in one analysed frame."""

    frame: int
    bottom: float | None  # lowest drawer-coloured row under the carcass (pixels)


@dataclass
class DrawerEvent:
    """The tray seen to open or close: its level moved from one rest to another."""

    op: Literal["open", "close"]
    start: int  # last frame of the rest before (or the hand's first stop of its pull)
    end: int  # first frame of the rest after (or the hand's stop at the end of its pull)
    before: float
    after: float
    timed_by: Literal["tray", "hand"] = "tray"


@dataclass
class ObjectTrack:
    """One named object: its state now and every place it rested."""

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
        """Its current rest (not ended), if it is resting somewhere."""
        if self.rests and self.rests[-1].end is None:
            return self.rests[-1]
        return None


@dataclass
class Candidate:
    """A blob of a colour no resting footprint explains, followed until it is an arrival."""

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

    def arrived(self, radius_ratio: float) -> int:
        """The first frame from which it stayed within ``radius_ratio`` √area of where it is now
        (partial occlusion by the hand moves a silhouette's centre a little, so this is earlier
        than ``static_since``)."""
        radius = radius_ratio * math.sqrt(max(1, self.blob.area))
        first = self.history[-1][0] if self.history else self.static_since
        for f, x, y in reversed(self.history):
            if math.hypot(x - self.blob.cx, y - self.blob.cy) > radius:
                break
            first = f
        return min(first, self.static_since)


@dataclass
class Group:
    """The objects of one colour, the colour's learned ranges, its candidates and clutter."""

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
    config: TrackingConfig = field(default_factory=TrackingConfig)  # the thresholds it ran with
    #: what the hand model learned (:meth:`longvil.perception.hand_model.Occluder.describe`)
    hand_model: dict[str, Any] = field(default_factory=dict)
    #: the hand's thresholds it ran with (dwells, stops, the tray pull read this track with them)
    hand_config: HandConfig = field(default_factory=HandConfig)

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
        """The last rest of ``name`` confirmed by ``frame`` (ended or not)."""
        out = None
        for r in self.tracks[name].rests:
            if r.confirmed <= frame:
                out = r
        return out

    def drawer_open_at(self, frame: int) -> bool | None:
        """Is the drawer open at ``frame`` (after the events ended by then)?"""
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
