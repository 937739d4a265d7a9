"""The frame loop: each analysed frame is colour-corrected, the occluder (hand, forearm, sleeve)
and the colour groups are found, every resting footprint is judged (:mod:`.presence`), every
colour's candidates followed (:mod:`.arrivals`) and the tray read (:mod:`.drawer`);
:meth:`Tracker.finish` returns the :class:`~.records.Tracking`."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from longvil.perception.colour import estimate_cast
from longvil.perception.config.hand import HandConfig
from longvil.perception.config.scene import SceneConfig
from longvil.perception.config.tracking import TrackingConfig
from longvil.perception.objects import appearances_for
from longvil.perception.segment import Image, to_hsv
from longvil.perception.table import table_region
from longvil.perception.tracking.arrivals import arrivals
from longvil.perception.tracking.colour_groups import label_map
from longvil.perception.tracking.drawer import close_box, timed_by_hand, update_drawer
from longvil.perception.tracking.footprints import hand_tip
from longvil.perception.tracking.presence import (
    Present,
    bare_mask,
    empty_and_cover,
    hand_region,
    update_present,
)
from longvil.perception.tracking.records import Tracking
from longvil.perception.tracking.start import start
from longvil.perception.tracking.state import TrackState


class Tracker:
    """Feeds on analysed frames in order; :meth:`finish` returns the :class:`Tracking`."""

    def __init__(
        self,
        object_list: Sequence[str],
        fps: float,
        frame_count: int,
        stride: int,
        scale: float,
        config: TrackingConfig,
        scene: SceneConfig,
        hand: HandConfig | None = None,
    ) -> None:
        objects = list(object_list)
        apps = appearances_for(objects, scene.appearance)
        drawer = next((n for n in objects if apps[n].kind.value == "drawer"), None)
        self.state = TrackState(
            objects, fps, frame_count, stride, scale, config, scene, apps, drawer
        )
        self.state.hand_config = hand or HandConfig()

    def feed(self, frame: int, rgb: Image) -> None:
        """Track one analysed frame (``frame``: its index in the video)."""
        st = self.state
        if not st.started:
            # the video's colour cast, from the table of the first (hand-free) frame: every
            # colour from here on is judged with it removed
            st.colour = estimate_cast(rgb, table_region(rgb, st.scene.table), st.hand_config)
        rgb = st.colour.apply(rgb)
        hsv = to_hsv(rgb)
        if not st.started:
            start(st, frame, rgb, hsv)
        assert st.hand_model is not None
        parts = st.hand_model.observe(frame, rgb, hsv)
        occ, core = parts.region, parts.core
        lab = label_map(hsv, st.group_list, st.config)
        lab[core] = -1
        st.frames.append(frame)
        st.hand_areas.append(float(core.sum()))
        tip = hand_tip(core, st.config.tip_band_px)
        st.tips.append(tip)
        hand = hand_region(st, occ, tip)
        masks = {g.key: lab == i for i, g in enumerate(st.group_list)}
        coloured = lab >= 0
        bare = bare_mask(st, hsv, occ)
        present: list[Present] = [
            (t, t.rest.blob, masks[t.group])
            for t in st.tracks.values()
            if t.rest is not None and t.state == "present" and t.group in masks
        ]
        touch_row: dict[str, bool] = {}
        for tr in st.tracks.values():
            empty, cover = empty_and_cover(st, tr, masks, coloured, bare, occ, present)
            own = masks.get(tr.group)
            touch_row[tr.name] = update_present(st, tr, frame, hand, cover, own, empty)
        st.touch_rows.append(touch_row)
        for g in st.group_list:
            arrivals(st, g, frame, occ, hand, masks[g.key])
        if st.drawer is not None and st.tray.cols is not None:
            update_drawer(st, frame, occ, masks.get(st.apps[st.drawer].color))

    def finish(self) -> Tracking:
        """Everything learned; ``ValueError`` if no frame was fed."""
        st = self.state
        if not st.started or st.plane is None:
            raise ValueError("no frames were analysed")
        n = len(st.frames)
        touching = {
            name: np.array([row.get(name, False) for row in st.touch_rows], dtype=bool)
            for name in st.objects
        }
        close_box(st)
        h, w = st.shape
        tr = Tracking(
            st.objects,
            st.fps,
            st.frame_count,
            (w, h),
            st.scale,
            st.plane,
            st.apps,
            st.tracks,
            sorted(st.departures, key=lambda d: d.frame),
            st.drawer,
            st.drawer_readings,
            st.drawer_events,
            st.drawer_open_at_start,
            dict(st.drawer_boxes),
            list(st.frames),
            np.array(st.tips, dtype=np.float64).reshape(n, 2),
            np.array(st.hand_areas, dtype=np.float64),
            touching,
            st.init_frame,
            list(st.notes),
            st.colour,
            st.config,
            st.hand_model.describe() if st.hand_model is not None else {},
            st.hand_config,
        )
        tr.drawer_events = timed_by_hand(tr)
        return tr


def track(
    frames: Iterable[tuple[int, Image]],
    object_list: Sequence[str],
    fps: float,
    frame_count: int,
    stride: int,
    scale: float,
    config: TrackingConfig,
    scene: SceneConfig,
    hand: HandConfig | None = None,
) -> Tracking:
    """Track ``object_list`` through ``(video frame, analysed RGB frame)`` pairs, in order,
    with the tracker's thresholds ``config`` and ``scene``'s for detection, appearance and the
    table plane, ``hand``'s for the hand model and the colour cast (the defaults where
    ``None``)."""
    tracker = Tracker(object_list, fps, frame_count, stride, scale, config, scene, hand)
    for idx, rgb in frames:
        tracker.feed(idx, rgb)
    return tracker.finish()
