"""Room for the Panda's fingers beside an object: where to grasp it and how high to let go.

The fingers of ``panda.urdf`` (their collision hulls) are 21 mm wide and taper from 26 mm thick
where they meet the hand to 15.5 mm at the tip (:func:`finger_thickness`).  Closing on an object
in a crowded spot — a neighbour 8 mm away on the table, the walls of a box, the drawer's tray —
they touch whatever is within ``gap + thickness`` of the object's side and higher than the
fingertips.  :func:`finger_sides` lists, on each side of an object along the finger axis, what is
there (distance from the object's side face, height of its top); :func:`fingers_clear` says
whether fingers opened by ``gap`` with their tips at a height pass.  The robot uses it to pick the
widest approach gap and lowest grasp that clear everything, and to let go of an object high
enough (up to a few centimetres over a container's floor) that the opening fingers touch nothing.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from longvil.sim.kinematics import Floats

Rect = tuple[float, float, float, float]  # x0, y0, x1, y1

FINGER_HALF_WIDTH = 0.0105
#: hull thickness at the tip and where the finger meets the hand, and the height between them
TIP_THICKNESS = 0.0155
ROOT_THICKNESS = 0.026
TAPER_HEIGHT = 0.035
#: what a finger keeps from anything it passes
FINGER_MARGIN = 0.001
#: how far above something the fingertips must pass to pass over it
TIP_CLEARANCE = 0.006


def finger_thickness(height_above_tip: float) -> float:
    """A finger's thickness (along its closing axis) this far above its tip."""
    h = min(max(height_above_tip, 0.0), TAPER_HEIGHT)
    return TIP_THICKNESS + (ROOT_THICKNESS - TIP_THICKNESS) * h / TAPER_HEIGHT


@dataclass(frozen=True)
class Side:
    """Something beside the object on one side of the finger axis."""

    distance: float  # from the object's side face, metres (≥ 0 unless overlapping)
    top: float  # z of its highest point


def finger_sides(
    centre: Floats,
    half: tuple[float, float],
    along_y: bool,
    obstacles: Iterable[tuple[Rect, float]],
) -> tuple[list[Side], list[Side]]:
    """What lies on the − and + side of an object (footprint ``half`` at ``centre``) along the
    finger axis (world y when ``along_y``, else x), within the band the fingers sweep.

    ``obstacles``: footprints (x0, y0, x1, y1) and top heights — one per collision part, so a
    container's walls are obstacles of their own and its floor, lower than any fingertip, none.
    """
    ax = 1 if along_y else 0
    cr = 0 if along_y else 1
    c_al, c_cr = float(centre[ax]), float(centre[cr])
    h_al = half[ax]
    band = (c_cr - FINGER_HALF_WIDTH - FINGER_MARGIN, c_cr + FINGER_HALF_WIDTH + FINGER_MARGIN)
    minus: list[Side] = []
    plus: list[Side] = []
    for rect, top in obstacles:
        lo_cr, hi_cr = (rect[0], rect[2]) if along_y else (rect[1], rect[3])
        if hi_cr < band[0] or lo_cr > band[1]:
            continue
        lo_al, hi_al = (rect[1], rect[3]) if along_y else (rect[0], rect[2])
        if lo_al >= c_al:
            plus.append(Side(lo_al - (c_al + h_al), top))
        elif hi_al <= c_al:
            minus.append(Side((c_al - h_al) - hi_al, top))
        else:  # straddles the centre line: in the way on both sides
            plus.append(Side(lo_al - (c_al + h_al), top))
            minus.append(Side((c_al - h_al) - hi_al, top))
    return minus, plus


def fingers_clear(sides: Sequence[Sequence[Side]], gap: float, tip_z: float) -> bool:
    """Do fingers opened ``gap`` beyond the object's sides, tips at ``tip_z``, touch nothing?"""
    for side in sides:
        for s in side:
            if s.top <= tip_z - TIP_CLEARANCE:
                continue
            if s.distance < gap + finger_thickness(s.top - tip_z) + FINGER_MARGIN:
                return False
    return True


def finger_margin(sides: Sequence[Sequence[Side]], tip_z: float) -> float:
    """The room closed fingers (tips at ``tip_z``) have to spare on their tighter side: what is
    left for the approach gap (negative: they touch something)."""
    worst = 0.05
    for side in sides:
        for s in side:
            if s.top > tip_z:
                worst = min(worst, s.distance - finger_thickness(s.top - tip_z) - FINGER_MARGIN)
    return worst


#: The hand body around the tool point (tool frame: z towards the fingertips, y the finger
#: axis): half width across, half length along the finger axis, and its lowest face above the
#: tool point.  The Panda hand is 0.21 m long along the finger axis.
HAND_HALF_ACROSS = 0.0316
HAND_HALF_ALONG = 0.104
HAND_BOTTOM_ABOVE_TCP = 0.039
#: what the hand keeps from anything below it
HAND_MARGIN = 0.003


def gripper_points(opening: float) -> NDArray[np.float64]:
    """Points on the underside of the hand (every 4 mm along, so a 5 mm wall cannot slip
    between them) and on the fingers (opened ``opening`` from the centre line each), in the
    tool frame."""
    pts: list[tuple[float, float, float]] = []
    for x in np.linspace(-HAND_HALF_ACROSS, HAND_HALF_ACROSS, 7):
        for y in np.arange(-HAND_HALF_ALONG, HAND_HALF_ALONG + 1e-9, 0.004):
            pts.append((float(x), float(y), -HAND_BOTTOM_ABOVE_TCP))
    for sign in (-1.0, 1.0):
        for x in (-FINGER_HALF_WIDTH, 0.0, FINGER_HALF_WIDTH):
            for f in (0.0, 0.5, 1.0):
                pts.append((x, sign * (opening + f * TIP_THICKNESS), 0.007))
                pts.append((x, sign * (opening + f * ROOT_THICKNESS), -0.027))
            pts.append((x, sign * (opening + 0.5 * (TIP_THICKNESS + ROOT_THICKNESS)), -0.012))
    return np.asarray(pts, dtype=np.float64)


def gripper_clear(
    tool: NDArray[np.float64], opening: float, obstacles: Sequence[tuple[Rect, float]]
) -> bool:
    """Is the hand (and its fingers, opened ``opening``) at tool pose ``tool`` (4x4) above
    everything in ``obstacles`` it is over?"""
    if not obstacles:
        return True
    pts = gripper_points(opening) @ tool[:3, :3].T + tool[:3, 3]
    boxes = np.asarray([(*r, t) for r, t in obstacles], dtype=np.float64)
    m = FINGER_MARGIN
    inside = (
        (pts[:, None, 0] > boxes[None, :, 0] - m)
        & (pts[:, None, 0] < boxes[None, :, 2] + m)
        & (pts[:, None, 1] > boxes[None, :, 1] - m)
        & (pts[:, None, 1] < boxes[None, :, 3] + m)
    )
    low = pts[:, None, 2] < boxes[None, :, 4] + HAND_MARGIN
    return not bool(np.any(inside & low))
