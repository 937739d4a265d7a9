"""From tracks to manipulation events: which object moved, when, and from where to where.

A *move* is two consecutive rests of one object at different places: picked when the hand last
touched it before its footprint emptied, put down when it was first seen still at the new place,
settled when the hand had left it.  An object that left and never reappeared in view went where
the hand let go of it — usually into a container whose walls or colour hide it (a blue block in
the blue box); the hand's dwell after the pick says where.  Drawer events come from the tray's
measured travel.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from longvil.perception import hand
from longvil.perception.config.scene import SCENE_DEFAULTS, EventsConfig
from longvil.perception.segment import Blob
from longvil.perception.tracking import Departure, Rest, Tracking

#: how an object the hand let go of is hidden by a container: inside it, or behind its wall
Hidden = Literal["into", "behind"]


@dataclass
class Move:
    obj: str
    grasp: int  # video frame the hand took it
    lift: int  # first frame its old place was seen empty
    place: int  # first frame it stood still at the new place
    settle: int  # frame the hand had left it there
    src: Rest | None
    dst: Rest | None  # None: never seen again at rest (see ``hidden_in``)
    hidden_in: str | None = None  # container it vanished into (or behind), judged from the hand
    hidden_relation: Hidden = "into"
    release_xy: tuple[float, float] | None = None  # where the hand let go (analysed pixels)
    notes: list[str] = field(default_factory=list)

    kind: Literal["move"] = "move"

    @property
    def start(self) -> int:
        return self.grasp

    @property
    def end(self) -> int:
        return self.place

    @property
    def displacement_px(self) -> float:
        if self.src is None or self.dst is None:
            return math.nan
        return math.hypot(self.dst.blob.cx - self.src.blob.cx, self.dst.blob.cy - self.src.blob.cy)

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "object": self.obj,
            "grasp": self.grasp,
            "lift": self.lift,
            "place": self.place,
            "settle": self.settle,
        }
        if self.src is not None:
            out["from_px"] = [round(self.src.blob.cx, 1), round(self.src.blob.cy, 1)]
        if self.dst is not None:
            out["to_px"] = [round(self.dst.blob.cx, 1), round(self.dst.blob.cy, 1)]
            out["displacement_px"] = round(self.displacement_px, 1)
        if self.hidden_in is not None:
            key = "vanished_into" if self.hidden_relation == "into" else "vanished_behind"
            out[key] = self.hidden_in
        if self.notes:
            out["notes"] = list(self.notes)
        return out


@dataclass
class DrawerAction:
    op: Literal["open", "close"]
    start: int
    end: int
    travel_px: float

    kind: Literal["drawer"] = "drawer"

    def describe(self) -> dict[str, Any]:
        return {
            "action": self.op,
            "start": self.start,
            "end": self.end,
            "tray_travel_px": round(self.travel_px, 1),
        }


Event = Move | DrawerAction


def hand_dwells(
    tr: Tracking, min_gap_s: float = SCENE_DEFAULTS.events.dwell_min_gap_s
) -> list[int]:
    """Analysed-frame indices where the hand stood still (see :func:`hand.dwells`)."""
    return hand.dwells(tr.hand_tip, tr.frames, tr.fps, min_gap_s, config=tr.hand_config)


def _container_at(
    tr: Tracking, x: float, y: float, frame: int, cfg: EventsConfig = SCENE_DEFAULTS.events
) -> str | None:
    """The container (or open drawer) whose footprint contains the analysed pixel (x, y)."""
    best, best_d = None, math.inf
    for name, t in tr.tracks.items():
        a = tr.appearances[name]
        if not a.shape.container or not t.rests:
            continue
        if a.kind.value == "drawer":
            if not tr.drawer_open_at(frame):
                continue
            box = tr.drawer_boxes.get("open")
            if box is None:
                continue
            x0, y0, x1, y1 = box
        else:
            b = t.rests[0].blob
            x0, y0, x1, y1 = b.x0, b.y0, b.x1, b.y1
        pad = cfg.container_pad_frac * (x1 - x0)
        if x0 - pad <= x <= x1 + pad and y0 - pad <= y <= y1 + pad:
            d = math.hypot(x - 0.5 * (x0 + x1), y - 0.5 * (y0 + y1))
            if d < best_d:
                best, best_d = name, d
    return best


def _hiding_place(
    tr: Tracking,
    obj: str,
    x: float,
    y: float,
    frame: int,
    cfg: EventsConfig = SCENE_DEFAULTS.events,
) -> tuple[str, Hidden] | None:
    """Where ``obj``, let go of by the hand at pixel (x, y), hid: in a container, or behind a
    box's far wall — unless it has the box's colour, which hides it inside the box too."""
    name = _container_at(tr, x, y, frame, cfg)
    if name is None:
        return None
    a = tr.appearances[name]
    same_colour = a.hue is not None and tr.appearances[obj].color == a.color
    if a.kind.value != "drawer" and not a.shape.round and not same_colour:
        b = tr.tracks[name].rests[0].blob
        if (y - b.y0) / max(1.0, float(b.height)) < cfg.behind_box_tip_frac:
            return name, "behind"
    return name, "into"


def _release_at(
    tr: Tracking, dwells: list[int], lift: int, dst: Rest, cfg: EventsConfig = SCENE_DEFAULTS.events
) -> int:
    """When the hand let go of an object that came to rest as ``dst``: the last hand dwell at
    that place before it was confirmed there (the object may be hidden between the release and
    the confirmation, while the hand works next to it)."""
    place = dst.start
    b = dst.blob
    reach = cfg.reach_area_gain * math.sqrt(max(1, b.area)) + cfg.reach_margin_px
    for i in dwells:
        f = tr.frames[i]
        if f <= lift or f > dst.confirmed:
            continue
        x, y = tr.hand_tip[i]
        if math.hypot(x - b.cx, y - b.y0) <= reach or math.hypot(x - b.cx, y - b.cy) <= reach:
            place = min(place, f) if f >= lift else place
            break
    return place


def _near(x: float, y: float, b: Blob, cfg: EventsConfig = SCENE_DEFAULTS.events) -> bool:
    """Is the hand's lowest point (x, y) at the object standing as ``b``?"""
    reach = cfg.reach_area_gain * math.sqrt(max(1, b.area)) + cfg.reach_margin_px
    return math.hypot(x - b.cx, y - b.cy) <= reach or math.hypot(x - b.cx, y - b.y1) <= reach


def _at_pick(x: float, y: float, b: Blob, cfg: EventsConfig = SCENE_DEFAULTS.events) -> bool:
    """Is the hand's lowest point (x, y) still where the object stood as ``b`` when picked?"""
    return math.hypot(x - b.cx, y - b.cy) < cfg.reach_area_gain * math.sqrt(b.area)


def _container_stop(
    tr: Tracking,
    dwells: list[int],
    lift: int,
    place: int,
    obj: str,
    cfg: EventsConfig = SCENE_DEFAULTS.events,
) -> tuple[int, tuple[str, Hidden]] | None:
    """A hand dwell over a container well inside a move, where the object was never seen: the
    object went into the container (or behind the box, where the hand stopped at its top edge)
    and was taken out again (seen as one move otherwise)."""
    gap = cfg.container_stop_gap_s * tr.fps
    for i in dwells:
        f = tr.frames[i]
        if not (lift + gap < f < place - gap):
            continue
        x, y = tr.hand_tip[i]
        hide = _hiding_place(tr, obj, float(x), float(y), f, cfg)
        if hide is not None and hide[0] != obj:
            return f, hide
    return None


def _release_point(
    tr: Tracking,
    dwells: list[int],
    after: int,
    before: int,
    src: Rest | None,
    cfg: EventsConfig = SCENE_DEFAULTS.events,
) -> tuple[int, tuple[float, float]] | None:
    """The first hand dwell after ``after`` (video frame) and before ``before``, away from where
    the object was picked."""
    for i in dwells:
        f = tr.frames[i]
        if f <= after or f >= before:
            continue
        x, y = tr.hand_tip[i]
        if src is not None and _at_pick(float(x), float(y), src.blob, cfg):
            continue
        return f, (float(x), float(y))
    return None


def manipulation_events(tr: Tracking, cfg: EventsConfig = SCENE_DEFAULTS.events) -> list[Event]:
    """Every move and drawer action, in the order they began."""
    events: list[Event] = []
    dwells = hand_dwells(tr, cfg.dwell_min_gap_s)
    for name, t in tr.tracks.items():
        if t.static:
            continue
        rests = t.rests
        for a, b in itertools.pairwise(rests):
            if b.origin not in ("placed", "moved-nearby", "placed-retaken"):
                continue
            dep = next((d for d in tr.departures if d.rest is a), None)
            if dep is not None and _flicker(tr, dep, b, cfg):
                continue
            lift = dep.frame if dep is not None else (a.end if a.end is not None else b.start)
            grasp = dep.touched if dep is not None and dep.touched is not None else lift
            place = _release_at(tr, dwells, lift, b, cfg)
            stop = _container_stop(tr, dwells, lift, place, name, cfg)
            if stop is not None:
                # it was put into a container (whose walls or colour hid it) and taken out again
                f, (box, how) = stop
                first = Move(name, min(grasp, lift), lift, f, f, a, None, box, how)
                first.notes.append(
                    f"on its way the hand stopped over the {box} at frame {f}, and it was not "
                    f"seen until it came out again: put {how} the {box} and taken out"
                )
                events.append(first)
                events.append(Move(name, f + 1, f + 1, place, b.confirmed, None, b))
                continue
            events.append(Move(name, min(grasp, lift), lift, place, b.confirmed, a, b))
        if t.state == "missing" and t.departed is not None:
            dep = t.departed
            later = [d.frame for d in tr.departures if d.frame > dep.frame and d.obj != name] + [
                e.start for e in tr.drawer_events if e.start > dep.frame
            ]
            before = min(later) if later else tr.frames[-1] + 1
            rel = _release_point(tr, dwells, dep.frame, before, dep.rest, cfg)
            grasp = dep.touched if dep.touched is not None else dep.frame
            mv = Move(name, min(grasp, dep.frame), dep.frame, dep.frame, dep.frame, dep.rest, None)
            if rel is not None:
                f, xy = rel
                mv.place = mv.settle = f
                mv.release_xy = xy
                hide = _hiding_place(tr, name, xy[0], xy[1], f, cfg)
                if hide is not None:
                    mv.hidden_in, mv.hidden_relation = hide
                mv.notes.append(
                    "never seen again at rest; the hand let go of it at "
                    f"({xy[0]:.0f}, {xy[1]:.0f}) in frame {f}"
                )
            else:
                mv.notes.append("never seen again at rest, and no hand dwell says where it went")
            events.append(mv)
    events = _split_carries(tr, dwells, events, cfg)
    events = _split_stops(tr, dwells, events, cfg)
    for e in tr.drawer_events:
        events.append(DrawerAction(e.op, e.start, e.end, abs(e.after - e.before)))
    # put-downs are confirmed reliably, pick-ups less so (a brief occlusion can look like one):
    # order by the put-down, and no move starts before the previous one ended
    events.sort(key=lambda e: (e.end, e.start))
    prev_end = -1
    for ev in events:
        if isinstance(ev, Move) and ev.grasp < prev_end:
            ev.notes.append(f"pick-up moved from frame {ev.grasp} to after the previous action")
            ev.grasp = min(ev.place, prev_end)
            ev.lift = max(ev.lift, ev.grasp)
        prev_end = max(prev_end, ev.end)
    return events


def _flicker(
    tr: Tracking, dep: Departure, b: Rest, cfg: EventsConfig = SCENE_DEFAULTS.events
) -> bool:
    """Was ``dep`` (followed by the rest ``b``) no move: the hand nowhere near, the object back
    at once where it stood?"""
    a = dep.rest
    untouched = dep.touched is None or dep.frame - dep.touched > cfg.flicker_untouched_s * tr.fps
    back = b.start - dep.frame <= cfg.flicker_back_s * tr.fps
    near = math.hypot(
        a.blob.cx - b.blob.cx, a.blob.cy - b.blob.cy
    ) < cfg.flicker_near_gain * math.sqrt(max(1, a.blob.area))
    return untouched and back and near


def _split_carries(
    tr: Tracking, dwells: list[int], moves: list[Event], cfg: EventsConfig = SCENE_DEFAULTS.events
) -> list[Event]:
    """One hand carries one object: a move of X during which another object was picked up and
    put down is two moves of X — X was put down where it could not be seen, at the hand's first
    stop at a hiding place (away from where X was picked) before the other pick-up, and taken
    from there after the other put-down.  Only a
    hiding place the hand's stop shows is accepted: behind the box, or into a container other
    than the drawer (whose contents the tray's travel accounts for).  Otherwise the move stays."""
    out: list[Event] = []
    for ev in moves:
        if not isinstance(ev, Move) or ev.src is None or ev.dst is None:
            out.append(ev)
            continue
        end = max(ev.place, ev.settle)
        inner = [
            m
            for m in moves
            if isinstance(m, Move) and m.obj != ev.obj and ev.lift < m.grasp and m.place < end
        ]
        if not inner:
            out.append(ev)
            continue
        first = min(inner, key=lambda m: m.grasp)
        last = max(inner, key=lambda m: m.place)
        stop: tuple[int, tuple[str, Hidden]] | None = None
        for i in dwells:
            f = tr.frames[i]
            if ev.lift < f < first.grasp:
                x, y = tr.hand_tip[i]
                if _at_pick(float(x), float(y), ev.src.blob, cfg):
                    continue  # still where it was picked up
                hide = _hiding_place(tr, ev.obj, float(x), float(y), f, cfg)
                if (
                    hide is not None
                    and hide[1] == "into"
                    and first.src is not None
                    and _near(float(x), float(y), first.src.blob, cfg)
                ):
                    continue  # reaching into the container for the other object
                if hide is not None and tr.appearances[hide[0]].kind.value != "drawer":
                    stop = (f, hide)
                    break
        if stop is None:
            out.append(ev)
            continue
        f, (box, rel) = stop
        put = Move(ev.obj, ev.grasp, ev.lift, f, f, ev.src, None, box, rel)
        put.notes.append(
            f"the hand carried the {first.obj} while the {ev.obj} was out of sight: it was put "
            f"{rel} the {box} at frame {f} (the hand's first stop there) and taken from there"
        )
        start = max(last.settle, last.place) + 1
        place = max(start, _release_at(tr, dwells, start, ev.dst, cfg))
        out.extend([put, Move(ev.obj, start, start, place, max(place, ev.settle), None, ev.dst)])
    return out


def _tip_near(tr: Tracking, frame: int) -> tuple[float, float] | None:
    """The hand's lowest point at the analysed frame nearest ``frame`` (None: hand not seen)."""
    i = int(np.argmin(np.abs(np.asarray(tr.frames) - frame)))
    x, y = tr.hand_tip[i]
    return None if math.isnan(x) else (float(x), float(y))


def _held_offset(tr: Tracking, ev: Move) -> tuple[float, float]:
    """Where the object stands relative to the hand's lowest point when the hand is at it: the
    mean over this move's pick-up and put-down (what is seen of the hand differs with the side
    it comes from, so one of them alone is biased)."""
    pairs: list[tuple[float, float]] = []
    for frame, rest in ((ev.grasp, ev.src), (ev.place, ev.dst)):
        tip = _tip_near(tr, frame)
        if rest is not None and tip is not None:
            pairs.append((rest.blob.cx - tip[0], rest.blob.cy - tip[1]))
    if not pairs:
        return 0.0, 0.0
    return float(np.mean([p[0] for p in pairs])), float(np.mean([p[1] for p in pairs]))


def _moved_blob(b: Blob, cx: float, cy: float) -> Blob:
    """``b``'s silhouette moved so that its centre is at (cx, cy)."""
    dx, dy = round(cx - b.cx), round(cy - b.cy)
    return replace(b, x0=b.x0 + dx, y0=b.y0 + dy, cx=b.cx + dx, cy=b.cy + dy)


def _took_at(
    tr: Tracking,
    dwells: list[int],
    moves: list[Event],
    ev: Move,
    cfg: EventsConfig = SCENE_DEFAULTS.events,
) -> int | None:
    """When the hand took ``ev``'s object: its last dwell where the object stood, after the
    previous put-down and before the object's place was seen empty (an arm reaching past can
    hide the emptied place for long), or the move's own pick-up if the hand was at the object
    then; None when the hand was never seen at it."""
    assert ev.src is not None
    prev = max(
        (m.place for m in moves if isinstance(m, Move) and m is not ev and m.place < ev.lift),
        default=-1,
    )
    at = [
        tr.frames[i]
        for i in dwells
        if prev < tr.frames[i] <= ev.lift
        and _at_pick(float(tr.hand_tip[i, 0]), float(tr.hand_tip[i, 1]), ev.src.blob, cfg)
    ]
    if at:
        return at[-1]
    took = _tip_near(tr, ev.grasp)
    return ev.grasp if took is not None and _near(*took, ev.src.blob, cfg) else None


def _split_stops(
    tr: Tracking, dwells: list[int], moves: list[Event], cfg: EventsConfig = SCENE_DEFAULTS.events
) -> list[Event]:
    """A move during which the hand, away from where the object was picked and where it came to
    rest, stood still for :attr:`EventsConfig.put_down_stop_s` or longer is two moves: the object was put
    down there (hidden under the hand) and picked up again.  Where it stood is the hand's place
    during the stop plus the object's offset from the hand at this move's pick-up and put-down;
    over a container it went into the container."""
    stops = hand.stops(
        tr.hand_tip, tr.frames, tr.fps, max(tr.size), cfg.put_down_stop_s, config=tr.hand_config
    )
    if not stops:
        return moves
    out: list[Event] = []
    for ev in moves:
        if not isinstance(ev, Move) or ev.src is None or ev.dst is None:
            out.append(ev)
            continue
        begin = _took_at(tr, dwells, moves, ev, cfg)
        if begin is None:
            out.append(ev)  # the hand was not seen taking it: no carry to split
            continue
        found: tuple[int, int, float, float, tuple[str, Hidden] | None] | None = None
        end = max(ev.place, ev.dst.start)
        for i, j in stops:
            f0, f1 = tr.frames[i], tr.frames[j]
            if not (begin < f0 and f1 < end):
                continue
            tips = tr.hand_tip[i : j + 1]
            x, y = (float(v) for v in np.nanmedian(tips, axis=0))
            if _at_pick(x, y, ev.src.blob, cfg):
                continue
            # (no drawer action overlaps an accepted stop, so the drawer's state is the same
            # over the whole stop)
            hide = _hiding_place(tr, ev.obj, x, y, f0, cfg)
            behind = hide is not None and hide[1] == "behind"
            if _near(x, y, ev.dst.blob, cfg) and not (
                behind and _put_down_later(tr, dwells, f1, x, y, ev.dst, cfg)
            ):
                continue  # the put-down itself (unless behind the box, then into it)
            if any(
                isinstance(m, Move) and m.obj != ev.obj and m.grasp <= f1 and m.place >= begin
                for m in moves
            ) or any(d.start <= f1 and d.end >= begin for d in tr.drawer_events):
                continue  # the hand handled something else meanwhile: not one carry
            found = (f0, f1, x, y, hide)
            break
        if found is None:
            out.append(ev)
            continue
        f0, f1, x, y, hide = found
        mid = (f0 + f1) // 2
        grasp, lift = min(ev.grasp, begin), min(ev.lift, f0)
        if hide is not None:
            first = Move(ev.obj, grasp, lift, f0, mid, ev.src, None, *hide)
            where = f"{hide[1]} the {hide[0]}"
            back: Rest | None = None
        else:
            ox, oy = _held_offset(tr, ev)
            blob = _moved_blob(ev.dst.blob, x + ox, y + oy)
            back = Rest(ev.obj, f0, mid, blob, blob, "under-hand", end=f1)
            first = Move(ev.obj, grasp, lift, f0, mid, ev.src, back)
            where = f"at ({blob.cx:.0f}, {blob.cy:.0f})"
        first.notes.append(
            f"the hand stood still {(f1 - f0) / tr.fps:.1f} s (frames {f0}-{f1}) on the way, away "
            f"from where the {ev.obj} was picked and where it came to rest: put down {where} "
            "under the hand and picked up again"
        )
        place = max(f1, _release_at(tr, dwells, f1, ev.dst, cfg))
        out.extend([first, Move(ev.obj, f1, f1, place, max(place, ev.settle), back, ev.dst)])
    return out


def _put_down_later(
    tr: Tracking,
    dwells: list[int],
    after: int,
    x: float,
    y: float,
    dst: Rest,
    cfg: EventsConfig = SCENE_DEFAULTS.events,
) -> bool:
    """Did the hand, after standing at (x, y) near where the object came to rest, dwell again
    closer to that place (before the object was confirmed there) — so that (x, y) was another
    place (behind the box, next to where it ended)?"""
    apart = 2 * tr.hand_config.stop_radius_share * max(tr.size)
    here = math.hypot(x - dst.blob.cx, y - dst.blob.cy)
    for i in dwells:
        f = tr.frames[i]
        if not after < f <= dst.confirmed:
            continue
        tx, ty = (float(v) for v in tr.hand_tip[i])
        if (
            math.hypot(tx - x, ty - y) > apart
            and math.hypot(tx - dst.blob.cx, ty - dst.blob.cy) < here
        ):
            return True
    return False


def moved_between(tr: Tracking, start: int, end: int) -> dict[str, float]:
    """Objects whose rest changed between video frames ``start`` and ``end``, with the
    displacement in analysed pixels (NaN when the new place is unknown)."""
    out: dict[str, float] = {}
    for name, t in tr.tracks.items():
        if t.static:
            continue
        before = tr.last_rest_before(name, start)
        after = tr.last_rest_before(name, end)
        if before is None:
            continue
        if after is None or after is before:
            if before.end is not None and start <= before.end < end and after is before:
                out[name] = math.nan
            continue
        out[name] = math.hypot(after.blob.cx - before.blob.cx, after.blob.cy - before.blob.cy)
    return out


def track_arrays(tr: Tracking, name: str) -> npt.NDArray[np.float64]:
    """(N, 2) footprint centres of ``name`` at every analysed frame (NaN while not at rest)."""
    out = np.full((len(tr.frames), 2), np.nan)
    for r in tr.tracks[name].rests:
        for i, f in enumerate(tr.frames):
            if r.confirmed <= f and (r.end is None or f <= r.end):
                out[i] = (r.blob.cx, r.blob.cy)
    return out
