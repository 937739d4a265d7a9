"""The demonstrator: a task's actions as hand motion, frame by frame.

:func:`plan_demonstration` turns the physical effects of a task's atomic actions
(:class:`~longvil.sim.physical.PhysicalWorld`) into a :class:`Demonstration` — per frame the hand
pose, every object's position and the drawer's extension — and the list of planned **dwells**:

* the hand waits off the far side of the table (the top of the picture), enters, and leaves at
  the end; the first and last frames show the scene without it;
* ``pick``: reach the object, **dwell** (grasp: the fingers close), then carry it;
* ``place``: carry along an arc over everything in between, **dwell** (release: the fingers
  open), then go on;
* ``open`` / ``close``: reach the handle, **dwell**, pull (push) the tray by it — the objects in
  the tray ride along — **dwell**, let go.

Every move is one minimum-jerk segment (10τ³ − 15τ⁴ + 6τ⁵ along a lifted arc), so the hand's
speed falls to zero at the dwells and nowhere else along a move: the speed minima a keyframe
detector looks for.  Move speeds and dwell times are drawn per video (and jittered per action),
so two renderings of one task differ in timing.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from longvil.domain import Action, Op
from longvil.sim.catalog import ObjectSpec
from longvil.sim.hand import HOME_Y, HOME_Z, HandPose
from longvil.sim.physical import Effect, PhysicalWorld
from longvil.video_formats import DEMONSTRATION

Vec3 = tuple[float, float, float]
DwellKind = Literal["grasp", "release"]

#: Fingers' curl when open / closed around an object / hooked on a handle.
CURL_OPEN = 0.12
CURL_GRASP = 0.72
CURL_HANDLE = 0.85
PITCH_GRASP = 0.95
PITCH_CARRY = 0.75
PITCH_HANDLE = 1.1


@dataclass(frozen=True)
class Timing:
    """Per-video motion parameters (drawn by :func:`draw_timing`)."""

    speed: float  # mean hand speed along a move, m/s
    min_move: float  # shortest move, s
    dwell: float  # base dwell, s
    dwell_jitter: float  # relative jitter per dwell
    lead_in: float  # hand out of the picture at the start, s
    lead_out: float  # ... and at the end, s
    lift: float  # arc height above the higher end point, m
    shoulder: Vec3
    right_handed: bool


def draw_timing(rng: np.random.Generator) -> Timing:
    """Speeds, dwell times and the demonstrator's stance for one video."""
    right = bool(rng.random() < 0.8)
    side = -1.0 if right else 1.0
    shoulder = (side * float(rng.uniform(0.08, 0.26)), -1.04 - float(rng.uniform(0, 0.06)), 0.46)
    return Timing(
        speed=float(rng.uniform(0.32, 0.55)),
        min_move=float(rng.uniform(0.55, 0.75)),
        dwell=float(rng.uniform(0.32, 0.6)),
        dwell_jitter=float(rng.uniform(0.1, 0.25)),
        lead_in=float(rng.uniform(0.4, 0.9)),
        lead_out=float(rng.uniform(0.5, 1.0)),
        lift=float(rng.uniform(0.035, 0.07)),
        shoulder=shoulder,
        right_handed=right,
    )


@dataclass(frozen=True)
class Dwell:
    """A planned pause of the hand: frames ``start``…``end`` (inclusive) of atomic action
    ``action_index``."""

    action_index: int
    action: str
    kind: DwellKind
    start: int
    end: int

    @property
    def frame(self) -> int:
        return (self.start + self.end) // 2

    def to_json(self) -> dict[str, object]:
        return {
            "action_index": self.action_index,
            "action": self.action,
            "kind": self.kind,
            "start": self.start,
            "end": self.end,
            "frame": self.frame,
        }


@dataclass
class FrameState:
    """One frame: the hand (``None`` while it is out of the picture), every object's origin, each
    drawer's extension, and the object moving with the hand (if any)."""

    hand: HandPose | None
    objects: dict[str, Vec3]
    drawers: dict[str, float]
    carried: str | None = None


@dataclass
class Demonstration:
    fps: float
    frames: list[FrameState]
    dwells: list[Dwell]
    timing: Timing
    #: first and last frame of each atomic action (reach/carry start … its final dwell end)
    action_spans: list[tuple[int, int]] = field(default_factory=list)

    @property
    def n_frames(self) -> int:
        return len(self.frames)

    def palm_track(self) -> NDArray[np.float64]:
        """(n_frames, 3) palm centre per frame (NaN while the hand is off the table)."""
        out = np.full((self.n_frames, 3), np.nan)
        for i, f in enumerate(self.frames):
            if f.hand is not None:
                out[i] = f.hand.palm
        return out


# --------------------------------------------------------------------------------------------
# Motion primitives


def min_jerk(tau: float) -> float:
    t = min(max(tau, 0.0), 1.0)
    return t * t * t * (10 + t * (-15 + 6 * t))


@dataclass(frozen=True)
class _Segment:
    """One piece of the timeline, [t0, t1) seconds."""

    t0: float
    t1: float
    start: HandPose
    end: HandPose
    lift: float = 0.0
    carry: str | None = None  # object moved rigidly with the hand
    carry_offset: Vec3 = (0.0, 0.0, 0.0)
    riders: tuple[str, ...] = ()
    drawer: str | None = None
    extension: tuple[float, float] = (0.0, 0.0)
    rider_start: dict[str, Vec3] = field(default_factory=dict)

    def pose(self, t: float) -> tuple[HandPose, float]:
        d = self.t1 - self.t0
        s = min_jerk((t - self.t0) / d) if d > 0 else 1.0
        a, b = np.asarray(self.start.palm), np.asarray(self.end.palm)
        p = a + (b - a) * s
        p[2] += self.lift * 4 * s * (1 - s)
        sh = (
            np.asarray(self.start.shoulder)
            + (np.asarray(self.end.shoulder) - np.asarray(self.start.shoulder)) * s
        )
        pose = HandPose(
            (float(p[0]), float(p[1]), float(p[2])),
            self.start.pitch + (self.end.pitch - self.start.pitch) * s,
            self.start.curl + (self.end.curl - self.start.curl) * s,
            (float(sh[0]), float(sh[1]), float(sh[2])),
        )
        return pose, s


def grasp_palm(spec: ObjectSpec, pos: Vec3) -> Vec3:
    """Palm centre when the hand holds ``spec`` whose origin is at ``pos`` (from above, the
    fingers wrapping its near side)."""
    x, y, z = pos
    top = z + spec.half[2]
    return (x, y - 0.035 - 0.3 * spec.half[1], top + 0.028)


def handle_palm(handle: Vec3) -> Vec3:
    x, y, z = handle
    return (x, y - 0.045, z + 0.06)


class _Builder:
    def __init__(self, world: PhysicalWorld, timing: Timing, rng: np.random.Generator) -> None:
        self.world = world
        self.timing = timing
        self.rng = rng
        self.t = timing.lead_in
        self.home = HandPose(
            (timing.shoulder[0] * 0.6, HOME_Y, HOME_Z), PITCH_CARRY, CURL_OPEN, timing.shoulder
        )
        self.pose = self.home
        self.segments: list[_Segment] = []
        self.dwells: list[tuple[int, str, DwellKind, float, float]] = []
        self.spans: list[tuple[float, float]] = []

    def _duration(self, a: Vec3, b: Vec3, lift: float) -> float:
        dist = math.dist(a, b) + 1.2 * lift
        jitter = float(self.rng.uniform(0.88, 1.12))
        return max(self.timing.min_move, 0.25 + dist / self.timing.speed) * jitter

    def _lift(self, a: Vec3, b: Vec3, clearance: float) -> float:
        top = max(a[2], b[2], clearance)
        return max(0.0, top + self.timing.lift - (a[2] + b[2]) / 2)

    def move(
        self,
        target: HandPose,
        hanging: float = 0.0,
        carry: str | None = None,
        carry_offset: Vec3 = (0.0, 0.0, 0.0),
    ) -> None:
        clearance = _clearance(self.world, self.pose.palm, target.palm, hanging)
        lift = self._lift(self.pose.palm, target.palm, clearance)
        d = self._duration(self.pose.palm, target.palm, lift)
        self.segments.append(
            _Segment(self.t, self.t + d, self.pose, target, lift, carry, carry_offset)
        )
        self.t += d
        self.pose = target

    def dwell(
        self,
        curl: float,
        index: int,
        action: str,
        kind: DwellKind,
        carry: str | None = None,
        offset: Vec3 = (0.0, 0.0, 0.0),
    ) -> None:
        j = self.timing.dwell_jitter
        d = self.timing.dwell * float(self.rng.uniform(1 - j, 1 + j))
        end = HandPose(self.pose.palm, self.pose.pitch, curl, self.pose.shoulder)
        self.segments.append(_Segment(self.t, self.t + d, self.pose, end, 0.0, carry, offset))
        self.dwells.append((index, action, kind, self.t, self.t + d))
        self.t += d
        self.pose = end

    def slide(
        self,
        target: HandPose,
        drawer: str,
        ext: tuple[float, float],
        riders: tuple[str, ...],
        starts: dict[str, Vec3],
    ) -> None:
        d = max(self.timing.min_move, 0.3 + abs(ext[1] - ext[0]) / (0.6 * self.timing.speed))
        self.segments.append(
            _Segment(
                self.t,
                self.t + d,
                self.pose,
                target,
                0.0,
                None,
                (0.0, 0.0, 0.0),
                riders,
                drawer,
                ext,
                starts,
            )
        )
        self.t += d
        self.pose = target


def _clearance(world: PhysicalWorld, a: Vec3, b: Vec3, hanging: float = 0.0) -> float:
    """Palm height that clears everything standing near the straight path a → b on the table
    (``hanging``: the height of what the hand carries below it)."""
    ax, ay, bx, by = a[0], a[1], b[0], b[1]
    dx, dy = bx - ax, by - ay
    seg2 = dx * dx + dy * dy
    top = 0.0
    for name, (x, y, z) in world.pos.items():
        if name == world.held:
            continue
        spec = world.specs[name]
        t = 0.0 if seg2 < 1e-12 else min(max(((x - ax) * dx + (y - ay) * dy) / seg2, 0.0), 1.0)
        px, py = ax + t * dx, ay + t * dy
        reach = math.hypot(spec.half[0], spec.half[1]) + 0.06
        if 0.04 < t < 0.96 and math.hypot(x - px, y - py) < reach:
            top = max(top, z + spec.half[2])
    return top + hanging + 0.05 if top > 0 else 0.0


def plan_demonstration(
    object_list: Sequence[str],
    positions: dict[str, tuple[float, float]],
    drawer_open: bool,
    actions: Sequence[Action],
    rng: np.random.Generator,
    fps: float = DEMONSTRATION.fps,
    timing: Timing | None = None,
) -> Demonstration:
    """The frame-by-frame demonstration of ``actions`` from the given initial scene."""
    world = PhysicalWorld(object_list, positions, drawer_open)
    timing = timing or draw_timing(rng)
    b = _Builder(world, timing, rng)
    held_offset: Vec3 = (0.0, 0.0, 0.0)
    held: str | None = None
    for i, action in enumerate(actions):
        t_start = b.t
        effect: Effect = world.apply(action, i)
        label = str(action)
        if action.op is Op.PICK:
            assert effect.obj is not None and effect.before is not None
            spec = world.specs[effect.obj]
            palm = grasp_palm(spec, effect.before)
            b.move(HandPose(palm, PITCH_GRASP, CURL_OPEN, timing.shoulder))
            b.dwell(CURL_GRASP, i, label, "grasp")
            held = effect.obj
            held_offset = _sub(effect.before, palm)
        elif action.op is Op.PLACE:
            assert effect.obj is not None and effect.after is not None and held is not None
            target = HandPose(
                _sub(effect.after, held_offset), PITCH_GRASP, CURL_GRASP, timing.shoulder
            )
            b.move(target, world.specs[held].height, carry=held, carry_offset=held_offset)
            b.dwell(CURL_OPEN, i, label, "release")
            held = None
        else:
            assert effect.drawer is not None
            d = effect.drawer
            geom = world.specs[d].drawer
            assert geom is not None
            ux, uy, uz = world.pos[d]
            hx, hy, hz = geom.handle_position(effect.extension_before)
            h0 = (ux + hx, uy + hy, uz + hz)
            h1 = (h0[0], h0[1] + effect.extension_after - effect.extension_before, h0[2])
            start = HandPose(handle_palm(h0), PITCH_HANDLE, CURL_OPEN, timing.shoulder)
            b.move(start)
            b.dwell(CURL_HANDLE, i, label, "grasp")
            riders_start = {r: _before(world, r, effect) for r in effect.riders}
            b.slide(
                HandPose(handle_palm(h1), PITCH_HANDLE, CURL_HANDLE, timing.shoulder),
                d,
                (effect.extension_before, effect.extension_after),
                effect.riders,
                riders_start,
            )
            b.dwell(CURL_OPEN, i, label, "release")
        b.spans.append((t_start, b.t))
    b.move(b.home)
    total = b.t + timing.lead_out
    return _sample(b, world, positions, drawer_open, object_list, fps, total)


def _sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _before(world: PhysicalWorld, rider: str, effect: Effect) -> Vec3:
    x, y, z = world.pos[rider]
    return (x, y - (effect.extension_after - effect.extension_before), z)


def _sample(
    b: _Builder,
    world_after: PhysicalWorld,
    positions: dict[str, tuple[float, float]],
    drawer_open: bool,
    object_list: Sequence[str],
    fps: float,
    total: float,
) -> Demonstration:
    """Frames at ``fps``: replay the segments over a fresh world."""
    replay = PhysicalWorld(object_list, positions, drawer_open)
    objects = replay.poses()
    drawers = dict(replay.extension)
    n = math.ceil(total * fps) + 1
    frames: list[FrameState] = []
    seg_i = 0
    segs = b.segments
    for k in range(n):
        t = k / fps
        hand: HandPose | None = None
        carried: str | None = None
        while seg_i < len(segs) and t >= segs[seg_i].t1:
            _finish(segs[seg_i], objects, drawers)
            seg_i += 1
        if seg_i < len(segs) and t >= segs[seg_i].t0:
            seg = segs[seg_i]
            hand, s = seg.pose(t)
            if seg.carry is not None:
                ox, oy, oz = seg.carry_offset
                objects[seg.carry] = (hand.palm[0] + ox, hand.palm[1] + oy, hand.palm[2] + oz)
                carried = seg.carry
            if seg.drawer is not None:
                e0, e1 = seg.extension
                ext = e0 + (e1 - e0) * s
                drawers[seg.drawer] = ext
                for r in seg.riders:
                    x, y, z = seg.rider_start[r]
                    objects[r] = (x, y + ext - e0, z)
        if hand is not None and hand.palm[1] < HOME_Y + 0.05:
            hand = None  # waiting out of the picture
        frames.append(FrameState(hand, dict(objects), dict(drawers), carried))
    to_frame = _to_frame(fps, n)
    dwells = [
        Dwell(i, label, kind, to_frame(t0), max(to_frame(t0), to_frame(t1) - 1))
        for i, label, kind, t0, t1 in b.dwells
    ]
    spans = [(to_frame(t0), to_frame(t1)) for t0, t1 in b.spans]
    del world_after
    return Demonstration(fps, frames, dwells, b.timing, spans)


def _finish(seg: _Segment, objects: dict[str, Vec3], drawers: dict[str, float]) -> None:
    """Leave objects where a finished segment put them."""
    pose, _ = seg.pose(seg.t1)
    if seg.carry is not None:
        ox, oy, oz = seg.carry_offset
        objects[seg.carry] = (pose.palm[0] + ox, pose.palm[1] + oy, pose.palm[2] + oz)
    if seg.drawer is not None:
        e0, e1 = seg.extension
        drawers[seg.drawer] = e1
        for r in seg.riders:
            x, y, z = seg.rider_start[r]
            objects[r] = (x, y + e1 - e0, z)


def _to_frame(fps: float, n: int) -> Callable[[float], int]:
    def f(t: float) -> int:
        return min(n - 1, max(0, math.ceil(t * fps - 1e-9)))

    return f
