"""From object tracks to manipulation events: which object moved, when, from where to where.

An object *rests* while it is seen away from the hand at a steady position.  Two consecutive rests
at different places, with the hand over the object in between, make a move: the object was picked
at the end of the first rest and released at the start of the second.  A brief occlusion that ends
where it started is not a move.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from longvil.perception.tracking import Observation, Tracks

#: A rest must last this long (seconds) to count.
MIN_REST_S = 0.12
#: Positions within this many object units belong to the same rest.
REST_TOL_UNITS = 0.45
#: A displacement of more than this many units between rests is a move.
MOVE_MIN_UNITS = 0.8


@dataclass
class Rest:
    start: int  # tracked-frame index
    end: int  # inclusive
    x: float
    y: float
    area: float

    def dist(self, other: Rest) -> float:
        return math.hypot(self.x - other.x, self.y - other.y)


@dataclass
class Move:
    obj: str
    pick_frame: int  # video frame: last steady frame before the hand took it
    place_frame: int  # video frame: first steady frame after the hand let go
    src: Rest
    dst: Rest
    disappeared: bool = False  # never seen again (e.g. shut in a drawer)

    @property
    def displacement(self) -> tuple[float, float]:
        return self.dst.x - self.src.x, self.dst.y - self.src.y


def rests(tracks: Tracks, name: str, fps: float) -> list[Rest]:
    unit = tracks.unit()
    tol = REST_TOL_UNITS * unit
    stride = max(1, (tracks.frames[1] - tracks.frames[0]) if len(tracks.frames) > 1 else 1)
    min_len = max(2, round(MIN_REST_S * fps / stride))
    obs = tracks.obs[name]
    out: list[Rest] = []
    run: list[tuple[int, Observation]] = []

    def close() -> None:
        if len(run) >= min_len:
            xs = np.array([o.cx for _, o in run])
            ys = np.array([o.cy for _, o in run])
            ar = np.array([o.area for _, o in run])
            r = Rest(run[0][0], run[-1][0], float(np.median(xs)), float(np.median(ys)), float(np.median(ar)))
            if out and out[-1].dist(r) <= tol:  # same place as before an occlusion: extend
                prev = out[-1]
                out[-1] = Rest(prev.start, r.end, prev.x, prev.y, prev.area)
            else:
                out.append(r)
        run.clear()

    for i, o in enumerate(obs):
        if o is None or o.near_hand:
            close()
            continue
        if run:
            mx = float(np.median([p.cx for _, p in run]))
            my = float(np.median([p.cy for _, p in run]))
            if math.hypot(o.cx - mx, o.cy - my) > tol:
                close()
        run.append((i, o))
    close()
    return out


def find_moves(tracks: Tracks, fps: float) -> list[Move]:
    """Every move of every object, in the order they were picked."""
    unit = tracks.unit()
    moves: list[Move] = []
    for name in tracks.objects:
        rs = rests(tracks, name, fps)
        for a, b in zip(rs, rs[1:], strict=False):
            if a.dist(b) > MOVE_MIN_UNITS * unit:
                moves.append(Move(name, tracks.frames[a.end], tracks.frames[b.start], a, b))
    moves.sort(key=lambda m: (m.pick_frame, m.place_frame))
    return moves
