"""The first analysed frame: the table plane, the background's skin- and sleeve-coloured parts
(not the hand), the named objects detected and their colours learned, the colour groups, and
every object's first rest (or ``unseen``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt

from longvil.perception.detect import Detection, detect_objects, fill_hull
from longvil.perception.hand_model import Occluder
from longvil.perception.objects import learn
from longvil.perception.segment import Image, Mask, OccluderParams, blob_of
from longvil.perception.table import estimate_table_plane
from longvil.perception.tracking.colour_groups import colour_groups, label_map
from longvil.perception.tracking.drawer import init_drawer
from longvil.perception.tracking.footprints import grow
from longvil.perception.tracking.records import ObjectTrack, Rest
from longvil.perception.tracking.state import TrackState


def occluder_params(st: TrackState, h: int, w: int) -> OccluderParams:
    """The occluder's smallest skin blob (max(``min_hand_area_px``, the frame's area /
    ``min_hand_area_share``)) and its growth (max(``occluder_dilate_min_px``, the width /
    ``occluder_dilate_width_share``)) for an ``h`` × ``w`` analysed frame."""
    cfg = st.config
    return OccluderParams(
        max(cfg.min_hand_area_px, (h * w) // cfg.min_hand_area_share),
        max(cfg.occluder_dilate_min_px, round(w / cfg.occluder_dilate_width_share)),
        st.hand_config,
    )


def grow_footprints(st: TrackState, hsv: Image, occ: Mask, dets: dict[str, Detection]) -> None:
    """The learned colours see more of each object (its shaded side): each movable object's
    detected footprint grows into connected pixels of its colour group that no other detection
    holds (:func:`~.footprints.grow`), and its learned area with it."""
    lab = label_map(hsv, st.group_list, st.config)
    lab[occ] = -1
    gindex = {g.key: i for i, g in enumerate(st.group_list)}
    taken = np.zeros(st.shape, dtype=bool)
    for d in dets.values():
        taken |= d.blob.full_mask(st.shape)
    for name, d in list(dets.items()):
        g = st.groups.get(st.apps[name].color)
        if g is None or st.apps[name].static:
            continue
        grown = grow(d.blob, lab == gindex[g.key], taken, st.config)
        if grown is not None:
            dets[name] = Detection(name, grown, d.cost)
            st.apps[name] = replace(st.apps[name], area=float(grown.area))


def far_edge_rows(table: Mask) -> npt.NDArray[np.int32]:
    """The table's far edge: the first row of its outline's convex hull in each column (so an
    object standing at the far edge does not lower it), 0 where no column of the hull."""
    out = np.zeros(table.shape[1], dtype=np.int32)
    b = blob_of(table)
    if b is None:
        return out
    shape = (int(table.shape[0]), int(table.shape[1]))
    filled = fill_hull(b, shape).full_mask(shape)
    has = filled.any(axis=0)
    out[has] = filled.argmax(axis=0)[has]
    return out


def start(st: TrackState, frame: int, rgb: Image, hsv: Image) -> None:
    """Initialise ``st`` from the first analysed frame (``rgb`` already colour-corrected)."""
    h, w = hsv.shape[:2]
    st.shape = (h, w)
    st.occluder = occluder_params(st, h, w)
    plane, table = estimate_table_plane(rgb, st.scene.table)
    st.table_val = (
        float(np.median(hsv[..., 2][table])) if table.any() else st.config.table_value_default
    )
    st.table_top_px = far_edge_rows(table)
    st.hand_model = Occluder.start(rgb, hsv, st.fps, st.occluder, st.config.background_margin_px)
    st.bg_skin, st.bg_dark = st.hand_model.background_skin, st.hand_model.background_dark
    occ = st.hand_model.parts(hsv).region
    dets, obj_scale, notes = detect_objects(hsv, st.apps, plane, table, occ, st.scene)
    st.notes += notes
    st.obj_scale = obj_scale
    st.plane = plane.with_scale(obj_scale)
    st.init_frame = frame
    for name in st.objects:
        d = dets.get(name)
        if d is not None:
            pix = hsv[d.blob.y0 : d.blob.y1, d.blob.x0 : d.blob.x1][d.blob.mask]
            st.apps[name] = learn(st.apps[name], pix, float(d.blob.area), st.scene.appearance)
    st.hand_model.add_objects(
        hsv, [d.blob.full_mask(st.shape) for n, d in dets.items() if st.apps[n].hue is not None]
    )
    st.groups = colour_groups(st.apps)
    st.group_list = list(st.groups.values())
    grow_footprints(st, hsv, occ, dets)
    for name in st.objects:
        a = st.apps[name]
        d = dets.get(name)
        tr = ObjectTrack(name, a.color, a.static, "unseen")
        if d is not None:
            tr.state = "present"
            tr.rests.append(Rest(name, frame, frame, d.blob, d.blob, "initial"))
        elif a.hue is None:
            st.notes.append(f"{name}: achromatic and not found; it is not tracked")
        st.tracks[name] = tr
    if st.drawer is not None and st.drawer in dets:
        init_drawer(st, dets[st.drawer])
    st.started = True
