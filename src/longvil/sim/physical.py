"""The physical reading of the robot language: where every body really is after each action.

:class:`PhysicalWorld` runs atomic actions in step with :class:`~longvil.world.strict.StrictWorld`
(it raises the strict world's :class:`~longvil.errors.PreconditionError` first) and adds what a
table, a hand and real objects demand — :class:`Implausible`, also a ``PreconditionError``:

* **fixtures stay put**: the bowl, the box and the drawer unit are never picked;
* **targets are free**: a relational place puts the object 0.10 m from the reference's table
  position (as the strict world does) only if its footprint lies inside the workspace and clears
  every other footprint on the table by :data:`~longvil.sim.catalog.CLEARANCE` (a stack counts with
  its widest member; the drawer with its open tray's path);
* **containers are big enough**: ``into`` finds a spot on the container's floor where the object's
  footprint fits beside what is already inside, and the object is not taller than the container
  allows (the drawer must still close);
* **stacks are stable**: ``top`` needs a flat-topped block under it, a block on it, the stack
  standing on the table and at most :data:`~longvil.sim.catalog.MAX_STACK` high;
* **the arm reaches it**: every relational target lies inside the Panda's reachable ring
  (:data:`~longvil.sim.catalog.REACH_MIN` … :data:`~longvil.sim.catalog.REACH_MAX` from its
  base on the far edge);
* **a parallel gripper can hold it there**: wherever an object is picked up or put down on the
  table (or on a stack), there must be a finger axis — across a side of it the gripper spans —
  along which the fingers have room beside it (the tapered finger hulls of
  :func:`~longvil.sim.grasp.finger_sides` with a 3 mm approach gap) and under which the
  21 cm long hand (:data:`~longvil.sim.grasp.HAND_HALF_ALONG`) passes over everything nearby
  (a chili put 0.10 m behind the 7 cm high box cannot be gripped: the hand would have to go
  through the box's wall);
* **a parallel gripper can take it out again**: picking an object out of a container needs
  (1) its grasp point high enough that the 21 cm long hand (its underside
  :data:`~longvil.sim.grasp.HAND_BOTTOM_ABOVE_TCP` above the grasp point) passes over the
  container's rim — over the drawer's carcass when the fingers close along y — with the fingers
  at most :data:`GRASP_TOP_DEPTH` below the object's top, (2) room for the fingers: the object
  and :data:`FINGER_ROOM` on both sides of it along the finger axis must fit in the container,
  and (3) nothing else in the container: things put into a container drop in over its rim and
  settle where they will (a tomato rolls, a cuboid slides to the wall), so whether the fingers
  find room between several of them is left to chance, and the benchmark does not ask for it.

Poses are exact and deterministic, so the demonstrator renders them and a robot can be checked
against them; the table positions agree with the strict world's.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from longvil.domain import Action, ObjectKind, Op, Relation
from longvil.errors import PreconditionError
from longvil.sim.catalog import (
    CLEARANCE,
    MAX_STACK,
    WORKSPACE,
    Interior,
    ObjectSpec,
    spec_of,
    within_reach,
)
from longvil.sim.grasp import (
    HAND_BOTTOM_ABOVE_TCP,
    HAND_HALF_ACROSS,
    HAND_HALF_ALONG,
    HAND_MARGIN,
    ROOT_THICKNESS,
    finger_sides,
    fingers_clear,
)
from longvil.world.strict import RELATION_DISTANCE, StrictWorld

Vec3 = tuple[float, float, float]
Rect = tuple[float, float, float, float]  # x0, y0, x1, y1

#: Spacing of the candidate spots tried inside a container.
_SPOT_STEP = 0.004
#: ... and of the spots tried for an object to be taken out again (with its finger room).
_SLOT_STEP = 0.008
#: Gap kept between the footprints of a container's contents (m): things put into a container
#: drop in from over its rim and settle, a few millimetres from where they were aimed.
CONTENT_GAP = 0.010

#: How far below an object's top the gripper closes on it at the highest (m): the executor's
#: shallowest grasp (8 mm) and 2 mm to spare.
GRASP_TOP_DEPTH = 0.010
#: Room a finger of the Panda gripper needs beside an object along the finger axis (m): the
#: finger's thickness where it meets the hand (:data:`~longvil.sim.grasp.ROOT_THICKNESS`), a
#: 2 mm approach gap and 1 mm to spare.
FINGER_ROOM = ROOT_THICKNESS + 0.003
#: The widest object the gripper closes on (8 cm opening less a 2 mm approach gap per finger).
GRIPPER_SPAN = 0.076
#: The fingertips below the grasp point, and the approach gap the fingers keep from the object.
_TIP_BELOW_GRASP = 0.007
_APPROACH_GAP = 0.003


class Implausible(PreconditionError):
    """An action the strict world allows but a real table would not (occupied target, full
    container, unstable stack, ...)."""


@dataclass(frozen=True)
class Effect:
    """What one action did physically (the demonstrator animates it).

    ``obj``: the picked or placed object; ``before``/``after``: its origin before and after
    (equal for a pick); for ``open``/``close``: the drawer, its tray extension before/after and
    the objects riding in the tray.
    """

    action: Action
    obj: str | None
    before: Vec3 | None
    after: Vec3 | None
    drawer: str | None = None
    extension_before: float = 0.0
    extension_after: float = 0.0
    riders: tuple[str, ...] = ()


def rect_at(x: float, y: float, half: tuple[float, float], pad: float = 0.0) -> Rect:
    return (x - half[0] - pad, y - half[1] - pad, x + half[0] + pad, y + half[1] + pad)


def rects_overlap(a: Rect, b: Rect) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def rect_inside(a: Rect, outer: Rect) -> bool:
    return a[0] >= outer[0] and a[1] >= outer[1] and a[2] <= outer[2] and a[3] <= outer[3]


def fits_interior(dx: float, dy: float, half: tuple[float, float], interior: Interior) -> bool:
    """Does a footprint centred (dx, dy) from the interior's centre lie inside it?"""
    if interior.round:
        r = interior.hx
        return all(
            math.hypot(dx + sx * half[0], dy + sy * half[1]) <= r
            for sx in (-1, 1)
            for sy in (-1, 1)
        )
    return abs(dx) + half[0] <= interior.hx and abs(dy) + half[1] <= interior.hy


def floor_spots(interior: Interior) -> list[tuple[float, float]]:
    """Candidate offsets on a container's floor, in packing order."""
    n_x = int(interior.hx / _SPOT_STEP)
    n_y = int(interior.hy / _SPOT_STEP)
    pts = [
        (i * _SPOT_STEP, j * _SPOT_STEP) for i in range(-n_x, n_x + 1) for j in range(-n_y, n_y + 1)
    ]
    # Against the wall first, the far side (−y, best seen over the near wall) first: packing
    # outwards leaves room for more, as a person filling a box does.
    pts.sort(key=lambda p: (-round(math.hypot(p[0], p[1]), 3), p[1], p[0]))
    return pts


def _first_free(
    half: tuple[float, float],
    spots: Sequence[tuple[float, float]],
    taken: Sequence[Rect],
    interior: Interior,
    origin: tuple[float, float],
    gap: float,
) -> Rect | None:
    """The first spot where a footprint ``half`` lies on the floor clear of ``taken``."""
    for dx, dy in spots:
        if fits_interior(dx, dy, half, interior):
            r = rect_at(origin[0] + dx, origin[1] + dy, half, gap)
            if not any(rects_overlap(r, t) for t in taken):
                return r
    return None


def packs(
    halves: Sequence[tuple[float, float]],
    taken: Sequence[Rect],
    interior: Interior,
    gap: float,
    origin: tuple[float, float] = (0.0, 0.0),
) -> bool:
    """Do footprints ``halves`` (half extents, in this order, either way round), each padded by
    ``gap``, still fit on the interior's floor beside ``taken``, packed outwards one by one?
    Rectangles are offsets from ``origin``, the interior's centre."""
    placed = list(taken)
    spots = floor_spots(interior)
    for hx, hy in halves:
        r = _first_free((hx, hy), spots, placed, interior, origin, gap)
        if r is None:
            r = _first_free((hy, hx), spots, placed, interior, origin, gap)
        if r is None:
            return False
        placed.append(r)
    return True


def _pack(objs: Sequence[str], taken: list[Rect], interior: Interior) -> bool:
    """Do the footprints of ``objs`` (either way round, the biggest first) still fit on the
    interior's floor beside ``taken`` (offsets from its centre), packed outwards?"""
    order = sorted(objs, key=lambda o: -spec_of(o).footprint[0] * spec_of(o).footprint[1])
    return packs([spec_of(o).footprint for o in order], taken, interior, CONTENT_GAP)


#: Half the width of the band a finger sweeps across the finger axis (m): the Panda finger is
#: 21 mm wide, and 1 mm to spare.
FINGER_BAND = 0.0115


def _rect_fits(r: Rect, interior: Interior, radius: float) -> bool:
    """Does the rectangle ``r`` (offsets from the interior's centre) lie inside the interior (a
    round one: inside ``radius``)?"""
    if interior.round:
        return all(math.hypot(x, y) <= radius for x in (r[0], r[2]) for y in (r[1], r[3]))
    return (
        -interior.hx <= r[0]
        and r[2] <= interior.hx
        and -interior.hy <= r[1]
        and (r[3] <= interior.hy)
    )


@functools.lru_cache(maxsize=8192)
def finger_slot(container: str, obj: str, others: tuple[str, ...], along_y: bool) -> bool:
    """Can ``obj`` lie in ``container`` with ``others`` beside it and room for both fingers on
    its sides along the finger axis (world y when ``along_y``): :data:`FINGER_ROOM` deep and
    :data:`FINGER_BAND` either side of its centre line, inside the walls (a bowl's fingers
    reach out over its sloping wall, up to its rim)?"""
    cspec = spec_of(container)
    interior = cspec.interior
    assert interior is not None
    radius = cspec.half[0] - 0.006  # a bowl's rim, inside its wall
    hx, hy = spec_of(obj).footprint
    n_x, n_y = int(interior.hx / _SLOT_STEP), int(interior.hy / _SLOT_STEP)
    for i in range(-n_x, n_x + 1):
        for j in range(-n_y, n_y + 1):
            dx, dy = i * _SLOT_STEP, j * _SLOT_STEP
            if not fits_interior(dx, dy, (hx, hy), interior):
                continue
            body = rect_at(dx, dy, (hx, hy))
            if along_y:
                fingers = [
                    (dx - FINGER_BAND, dy - hy - FINGER_ROOM, dx + FINGER_BAND, dy - hy),
                    (dx - FINGER_BAND, dy + hy, dx + FINGER_BAND, dy + hy + FINGER_ROOM),
                ]
            else:
                fingers = [
                    (dx - hx - FINGER_ROOM, dy - FINGER_BAND, dx - hx, dy + FINGER_BAND),
                    (dx + hx, dy - FINGER_BAND, dx + hx + FINGER_ROOM, dy + FINGER_BAND),
                ]
            if all(_rect_fits(f, interior, radius) for f in fingers) and _pack(
                others, [body, *fingers], interior
            ):
                return True
    return False


@dataclass
class _Updates:
    pos: dict[str, Vec3] = field(default_factory=dict)
    spots: dict[str, tuple[float, float] | None] = field(default_factory=dict)
    extension: dict[str, float] = field(default_factory=dict)


def _clone_strict(world: StrictWorld) -> StrictWorld:
    """A cheap copy of a strict world (its values are immutable)."""
    new = StrictWorld.__new__(StrictWorld)
    new.kinds = world.kinds
    new.supports = dict(world.supports)
    new.held = world.held
    new.drawers = dict(world.drawers)
    return new


class PhysicalWorld:
    """Bodies on a table, in step with a strict world.  :meth:`apply` one action at a time."""

    def __init__(
        self,
        object_list: Iterable[str],
        positions: Mapping[str, tuple[float, float]],
        drawer_open: bool = False,
    ) -> None:
        names = list(dict.fromkeys(object_list))
        self.specs: dict[str, ObjectSpec] = {n: spec_of(n) for n in names}
        self.strict = StrictWorld(
            names, positions, drawer_open, kinds={n: s.kind for n, s in self.specs.items()}
        )
        self.pos: dict[str, Vec3] = {}
        for n in names:
            x, y = positions[n]
            self.pos[n] = (float(x), float(y), self.specs[n].rest_z)
        self.extension: dict[str, float] = {}
        for n, s in self.specs.items():
            if s.drawer is not None:
                self.extension[n] = s.drawer.travel if drawer_open else 0.0
        #: offset of a contained object from its container's interior centre
        self.spot: dict[str, tuple[float, float]] = {}

    def copy(self) -> PhysicalWorld:
        new = PhysicalWorld.__new__(PhysicalWorld)
        new.specs = self.specs
        new.strict = _clone_strict(self.strict)
        new.pos = dict(self.pos)
        new.extension = dict(self.extension)
        new.spot = dict(self.spot)
        return new

    # -- queries ------------------------------------------------------------------------------

    @property
    def held(self) -> str | None:
        return self.strict.held

    def poses(self) -> dict[str, Vec3]:
        return dict(self.pos)

    def support_chain(self, name: str) -> list[str]:
        """``name`` and what it stands on or in, down to the table."""
        chain, cur = [name], name
        while True:
            s = self.strict.supports[cur]
            if s.kind == "table" or s.ref is None or s.ref in chain:
                return chain
            cur = s.ref
            chain.append(cur)

    def contents(self, container: str) -> list[str]:
        return [
            n
            for n, s in self.strict.supports.items()
            if s.kind == "in" and s.ref == container and n != self.held
        ]

    def footprint(self, name: str) -> Rect:
        """What an object standing on the table covers, with whatever stands on it."""
        x, y, _ = self.pos[name]
        spec = self.specs[name]
        if spec.drawer is not None:
            x0, y0, x1, y1 = spec.drawer.open_footprint()
            return (x + x0, y + y0, x + x1, y + y1)
        hx, hy = spec.footprint
        for other in self.strict.carried_by(name):
            if other == self.held or self.strict.supports[other].kind != "on":
                continue
            ohx, ohy = self.specs[other].footprint
            hx, hy = max(hx, ohx), max(hy, ohy)
        return rect_at(x, y, (hx, hy))

    def _overhang(self, held: str, base: str) -> str | None:
        """``None`` when ``held``, set on the stack standing on ``base``, overhangs nothing: a wider
        object on a narrow one widens the stack's footprint (:meth:`footprint`), and that footprint
        may not reach over a neighbour."""
        hx, hy = self.specs[held].footprint
        x0, y0, x1, y1 = self.footprint(base)
        x, y, _ = self.pos[base]
        wide = rect_at(x, y, (max(hx, (x1 - x0) / 2), max(hy, (y1 - y0) / 2)))
        for other, r in self.obstacles([base, held]).items():
            if rects_overlap(wide, r):
                return f"the {held} would overhang the {other}"
        return None

    def obstacles(self, exclude: Iterable[str] = ()) -> dict[str, Rect]:
        """Footprints of everything standing on the table (``exclude`` and the held object aside)."""
        skip = set(exclude)
        if self.held is not None:
            skip.add(self.held)
            skip |= self.strict.carried_by(self.held)
        return {
            n: self.footprint(n)
            for n, s in self.strict.supports.items()
            if s.kind == "table" and n not in skip
        }

    def is_free(self, name: str, x: float, y: float, exclude: Iterable[str] = ()) -> str | None:
        """``None`` when ``name`` can stand at (x, y); else why not."""
        spec = self.specs[name]
        rect = rect_at(x, y, spec.footprint)
        if not rect_inside(rect, WORKSPACE):
            return f"({x:+.3f}, {y:+.3f}) is off the workspace"
        if not within_reach(x, y):
            return f"({x:+.3f}, {y:+.3f}) is out of the arm's reach"
        padded = rect_at(x, y, spec.footprint, CLEARANCE)
        for other, r in self.obstacles([name, *exclude]).items():
            if rects_overlap(padded, r):
                return f"({x:+.3f}, {y:+.3f}) is taken by the {other}"
        return None

    def top_z(self, name: str) -> float:
        """The highest point of ``name`` and of whatever rests on or in it."""
        held = self.held
        parts = [name, *(o for o in self.strict.carried_by(name) if o != held)]
        return max(self.pos[o][2] + self.specs[o].half[2] for o in parts)

    def grip_room(
        self, obj: str, x: float, y: float, top: float, exclude: Iterable[str] = ()
    ) -> str | None:
        """``None`` when a parallel gripper can hold ``obj`` standing at (x, y) with its top at
        ``top`` (pick it up or let go of it there): some finger axis across which the gripper
        spans it has room for the fingers beside it and the hand over everything nearby;
        else why not.  ``exclude``: table objects not to count (the stack it stands on)."""
        spec = self.specs[obj]
        hx, hy = spec.footprint
        grasp = top - GRASP_TOP_DEPTH
        tip = grasp - _TIP_BELOW_GRASP
        hand = grasp + HAND_BOTTOM_ABOVE_TCP - HAND_MARGIN
        around = [(n, r, self.top_z(n)) for n, r in self.obstacles([obj, *exclude]).items()]
        obstacles = [(r, t) for _, r, t in around]
        why = f"the {obj} is too wide for the gripper"
        for along_y in (True, False):
            across = hy if along_y else hx
            if 2 * across > GRIPPER_SPAN:
                continue
            a, c = (
                (HAND_HALF_ACROSS, HAND_HALF_ALONG)
                if along_y
                else (HAND_HALF_ALONG, HAND_HALF_ACROSS)
            )
            shadow = (x - a, y - c, x + a, y + c)
            over = [n for n, r, t in around if t > hand and rects_overlap(r, shadow)]
            if over:
                why = f"the hand would hit the {over[0]} beside the {obj}"
                continue
            sides = finger_sides((x, y), (hx, hy), along_y, obstacles)
            if not fingers_clear(sides, _APPROACH_GAP, tip):
                why = f"no room for the fingers beside the {obj}"
                continue
            return None
        return why

    def interior_centre(self, container: str) -> Vec3:
        """World position of a container's usable floor centre (the drawer's moves with the tray)."""
        spec = self.specs[container]
        assert spec.interior is not None
        x, y, z = self.pos[container]
        ext = self.extension.get(container, 0.0)
        i = spec.interior
        return (x + i.cx, y + i.cy + ext, z + i.floor_z)

    def find_spot(self, container: str, obj: str) -> tuple[float, float] | None:
        """A free spot for ``obj`` on ``container``'s floor (offset from its centre), or ``None``."""
        interior = self.specs[container].interior
        assert interior is not None
        half = self.specs[obj].footprint
        taken = [
            rect_at(*self.spot[o], self.specs[o].footprint, CONTENT_GAP)
            for o in self.contents(container)
            if o != obj and o in self.spot
        ]
        for dx, dy in floor_spots(interior):
            if not fits_interior(dx, dy, half, interior):
                continue
            r = rect_at(dx, dy, half)
            if not any(rects_overlap(r, t) for t in taken):
                return (dx, dy)
        return None

    def rims(self, container: str) -> tuple[float, float]:
        """Heights (table frame) the hand passes over reaching into ``container`` with the
        fingers closing along x and along y: the rim; for the drawer, the open tray's walls
        along x, the carcass (the hand's length lies along y) along y."""
        spec = self.specs[container]
        z = self.pos[container][2]
        top = z + spec.half[2]
        if spec.drawer is None:
            return top, top
        d = spec.drawer
        return z + d.tray_centre[2] + d.tray_half[2], top

    def reach_in(self, container: str, obj: str) -> str | None:
        """``None`` when a parallel gripper can take ``obj`` out of ``container`` as things
        are in it; else why not (see the module docstring)."""
        spec = self.specs[obj]
        interior = self.specs[container].interior
        assert interior is not None
        floor = self.pos[container][2] + interior.floor_z
        grasp = floor + spec.height - GRASP_TOP_DEPTH
        others = tuple(sorted(o for o in self.contents(container) if o != obj))
        if others:
            return f"the {obj} shares the {container} with the {others[0]}"
        why = f"the {obj} is too wide for the gripper"
        for along_y, rim in zip((True, False), reversed(self.rims(container)), strict=True):
            across = spec.half[1] if along_y else spec.half[0]
            if 2 * across > GRIPPER_SPAN:
                continue
            if grasp + HAND_BOTTOM_ABOVE_TCP < rim + HAND_MARGIN:
                why = f"the hand cannot reach that low into the {container} for the {obj}"
                continue
            if finger_slot(container, obj, others, along_y):
                return None
            why = f"no room for the fingers beside the {obj} in the {container}"
        return why

    # -- actions ------------------------------------------------------------------------------

    def preview(self, action: Action, index: int = 0) -> Effect:
        """What :meth:`apply` would do, without doing it (raises the same errors)."""
        return self._evaluate(action, index)[0]

    def check(self, action: Action) -> str | None:
        """``None`` when ``action`` can be carried out now, else the reason it cannot."""
        try:
            self._evaluate(action, 0)
        except PreconditionError as exc:
            return exc.reason
        return None

    def apply(self, action: Action, index: int = 0) -> Effect:
        """Carry out one action; raise (and change nothing) when it is invalid or implausible."""
        effect, strict, updates = self._evaluate(action, index)
        self.strict = strict
        self.pos.update(updates.pos)
        for name, spot in updates.spots.items():
            if spot is None:
                self.spot.pop(name, None)
            else:
                self.spot[name] = spot
        self.extension.update(updates.extension)
        return effect

    def run(self, actions: Iterable[Action]) -> list[Effect]:
        return [self.apply(a, i) for i, a in enumerate(actions)]

    def _evaluate(self, action: Action, index: int) -> tuple[Effect, StrictWorld, _Updates]:
        trial = _clone_strict(self.strict)
        trial.apply(action, index)  # the strict world's own preconditions first
        if action.op is Op.PICK:
            effect, updates = self._pick(action, index)
        elif action.op is Op.PLACE:
            effect, updates = self._place(action, index)
        else:
            effect, updates = self._drawer(action, index)
        return effect, trial, updates

    def _pick(self, action: Action, index: int) -> tuple[Effect, _Updates]:
        obj = action.obj
        assert obj is not None
        spec = self.specs[obj]
        if not spec.movable:
            raise Implausible(f"pick({obj!r}): the {obj} is a fixture and stays where it is", index)
        sup = self.strict.supports[obj]
        if sup.kind == "in" and sup.ref is not None:
            why = self.reach_in(sup.ref, obj)
        else:
            x, y, z = self.pos[obj]
            base = self.support_chain(obj)[-1]
            why = self.grip_room(obj, x, y, z + spec.half[2], [base])
        if why is not None:
            raise Implausible(f"pick({obj!r}): {why}", index)
        return Effect(action, obj, self.pos[obj], self.pos[obj]), _Updates()

    def _place(self, action: Action, index: int) -> tuple[Effect, _Updates]:
        ref, rel = action.obj, action.rel
        assert ref is not None and rel is not None
        held = self.held
        assert held is not None
        hspec = self.specs[held]
        what = f"place({ref!r},{rel.value!r})"
        before = self.pos[held]
        spot: tuple[float, float] | None = None
        if rel is Relation.TOP:
            top = self.strict.stack_top(ref)
            tspec = self.specs[top]
            if not tspec.flat_top:
                raise Implausible(f"{what}: nothing stays on top of the {top}", index)
            if not hspec.stackable:
                raise Implausible(f"{what}: the {held} does not stack", index)
            chain = self.support_chain(top)
            if any(self.strict.supports[c].kind == "in" for c in chain):
                raise Implausible(f"{what}: stacks stand on the table only", index)
            if len(chain) + 1 > MAX_STACK:
                raise Implausible(f"{what}: a stack of {len(chain) + 1} would topple", index)
            tx, ty, tz = self.pos[top]
            after = (tx, ty, tz + tspec.half[2] + hspec.half[2])
            why = self.grip_room(held, tx, ty, after[2] + hspec.half[2], [chain[-1]])
            if why is None:
                why = self._overhang(held, chain[-1])
            if why is not None:
                raise Implausible(f"{what}: {why}", index)
        elif rel is Relation.INTO:
            cspec = self.specs[ref]
            interior = cspec.interior
            if interior is None or cspec.kind not in (ObjectKind.CONTAINER, ObjectKind.DRAWER):
                raise Implausible(f"{what}: the {ref} is not a container", index)
            if hspec.height > interior.max_height + 1e-9:
                raise Implausible(f"{what}: the {held} is too tall for the {ref}", index)
            spot = self.find_spot(ref, held)
            if spot is None:
                raise Implausible(f"{what}: no room left for the {held} in the {ref}", index)
            cx, cy, cz = self.interior_centre(ref)
            after = (cx + spot[0], cy + spot[1], cz + hspec.half[2])
        else:
            x, y = self.strict.table_position(ref)
            dx, dy = rel.axis
            x, y = x + RELATION_DISTANCE * dx, y + RELATION_DISTANCE * dy
            why = self.is_free(held, x, y) or self.grip_room(held, x, y, hspec.height)
            if why is not None:
                raise Implausible(f"{what}: {why}", index)
            after = (x, y, hspec.rest_z)
        return Effect(action, held, before, after), _Updates({held: after}, {held: spot})

    def _drawer(self, action: Action, index: int) -> tuple[Effect, _Updates]:
        to_open = action.op is Op.OPEN
        names = [n for n, s in self.specs.items() if s.drawer is not None]
        name = names[0]
        spec = self.specs[name]
        assert spec.drawer is not None
        verb = "open" if to_open else "close"
        blocked = {
            o: r
            for o, r in self.obstacles([name]).items()
            if rects_overlap(r, self.footprint(name))
        }
        if blocked:
            raise Implausible(f"{verb}(): the {sorted(blocked)[0]} is in the drawer's way", index)
        before = self.extension[name]
        after = spec.drawer.travel if to_open else 0.0
        riders = tuple(sorted(self.contents(name)))
        moved: dict[str, Vec3] = {}
        for r in riders:
            x, y, z = self.pos[r]
            moved[r] = (x, y + after - before, z)
        effect = Effect(
            action,
            None,
            None,
            None,
            drawer=name,
            extension_before=before,
            extension_after=after,
            riders=riders,
        )
        return effect, _Updates(moved, {}, {n: after for n in names})
