"""What the tracker remembers between frames: one mutable record the rule modules (presence,
departures, arrivals, the drawer) read and update, frame by frame."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from longvil.perception.colour import ColourCast
from longvil.perception.config.hand import HandConfig
from longvil.perception.config.scene import SceneConfig
from longvil.perception.config.tracking import TrackingConfig
from longvil.perception.hand_model import Occluder
from longvil.perception.objects import Appearance
from longvil.perception.segment import Mask, OccluderParams
from longvil.perception.table import TablePlane
from longvil.perception.tracking.records import (
    Departure,
    DrawerEvent,
    DrawerReading,
    Group,
    ObjectTrack,
)


@dataclass
class TrayState:
    """The drawer's tray as the tracker reads it: where it is measured, its last rest and the
    readings since that agree."""

    cols: tuple[int, int] | None = None  # the drawer's columns the tray is read in
    top: int = 0  # first row of the drawer's first silhouette
    carcass_rows: int = 1  # rows at its top that are the carcass, open or closed
    rest: tuple[int, int, float] | None = None  # (start, last, bottom) of its level's rest
    run: list[tuple[int, float]] = field(default_factory=list)  # readings since, one level


@dataclass
class TrackState:
    """Everything the tracker knows so far about one video."""

    objects: list[str]
    fps: float
    frame_count: int
    stride: int
    scale: float
    config: TrackingConfig
    scene: SceneConfig  # detection, appearance and table-plane thresholds
    apps: dict[str, Appearance]
    drawer: str | None  # the drawer's name, if the object list has one
    notes: list[str] = field(default_factory=list)
    frames: list[int] = field(default_factory=list)  # analysed video frames so far
    tips: list[tuple[float, float]] = field(default_factory=list)
    hand_areas: list[float] = field(default_factory=list)
    touch_rows: list[dict[str, bool]] = field(default_factory=list)
    departures: list[Departure] = field(default_factory=list)
    tracks: dict[str, ObjectTrack] = field(default_factory=dict)
    groups: dict[str, Group] = field(default_factory=dict)
    group_list: list[Group] = field(default_factory=list)
    drawer_readings: list[DrawerReading] = field(default_factory=list)
    drawer_events: list[DrawerEvent] = field(default_factory=list)
    drawer_boxes: dict[str, tuple[int, int, int, int]] = field(default_factory=dict)
    drawer_open_at_start: bool | None = None
    tray: TrayState = field(default_factory=TrayState)
    started: bool = False
    init_frame: int = -1
    plane: TablePlane | None = None
    obj_scale: float = 1.0
    colour: ColourCast = field(default_factory=ColourCast.none)
    # set from the first frame
    shape: tuple[int, int] = (0, 0)  # analysed frame (height, width)
    occluder: OccluderParams | None = None
    table_val: float = 0.0  # the table's median brightness (8-bit HSV value)
    #: the table's far edge: its first row in each column of the first frame (0 where a column
    #: shows no table)
    table_top_px: npt.NDArray[np.int32] | None = None
    bg_skin: Mask | None = None  # skin-coloured background of the first frame
    bg_dark: Mask | None = None  # sleeve-coloured background of the first frame
    hand_config: HandConfig = field(default_factory=HandConfig)  # the hand model's thresholds
    hand_model: Occluder | None = None  # the occluder and its learned hand model

    def frames_for(self, seconds: float) -> int:
        """Analysed frames spanning ``seconds`` of video, rounded up."""
        return math.ceil(seconds * self.fps / self.stride)

    @property
    def confirm_frames(self) -> int:
        """Analysed frames an arrival (or the tray's level) must hold to be confirmed."""
        return max(self.config.confirm_min_frames, self.frames_for(self.config.confirm_s))

    def drawer_box(self) -> tuple[int, int, int, int] | None:
        """The drawer's closed box, else its open one (x0, y0, x1, y1), once known."""
        return self.drawer_boxes.get("closed") or self.drawer_boxes.get("open")
