"""Sampling synthetic LongVILBench tasks that are valid and physically plausible.

A task is drawn in three moves, all from one seeded generator:

1. **the scene** — a class-specific object set from the 14-object catalog (blocks for block
   manipulation; blocks, vegetables, containers and often the drawer for tabletop cleanup;
   vegetables with containers for vegetable sorting), fixtures (bowl, box, drawer unit) near the
   table's sides, movable objects in the published table frame (x −0.35…0.35 m, y −0.75…−0.2 m)
   with footprints kept :data:`INITIAL_GAP` apart;
2. **the length** — uniform over the level's atomic-action range (1–4, 5–8, 9–18; the top level
   reaches ``max_actions``), odd lengths only where a drawer makes single actions possible;
3. **the actions** — a random walk over every pick-and-place (and drawer action) that the strict
   world *and* :class:`~longvil.sim.physical.PhysicalWorld` accept, weighted by the class's
   flavour (stacking and arranging blocks, putting things away, sorting vegetables into
   containers), never a no-op.  A walk that paints itself into a corner restarts.

Tasks are physically sound for the Panda that executes them (:mod:`longvil.sim.execute`, its
base at :data:`~longvil.sim.catalog.ARM_BASE_XY`): every initial position, every relational
target and what the arm must reach of each fixture lie inside its reachable ring
(:func:`~longvil.sim.catalog.within_reach`, measured by ``benchmarks/execute_reach.py
--radial``); and :class:`~longvil.sim.physical.PhysicalWorld` accepts a pick or a place only
where a parallel gripper has room for its fingers and its hand passes over what is nearby, an
object is taken out of a container only over a rim the hand clears and with finger room beside
it, and contents are packed with a gap.  These are computed from the catalog's geometry and the
gripper's dimensions, never by running the simulator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from longvil.domain import Action, ObjectKind, Op, Relation
from longvil.errors import ConfigError, PreconditionError
from longvil.sim.catalog import (
    INITIAL_REGION,
    SPECS,
    WORKSPACE,
    rect_within_reach,
    within_reach,
)
from longvil.sim.physical import PhysicalWorld, rect_at, rect_inside, rects_overlap

CLASSES: tuple[str, ...] = ("blockmanipulation", "tabletopcleanup", "vegetablesorting")
#: Atomic-action count per level (the paper's levels).
LEVEL_RANGES: dict[int, tuple[int, int]] = {1: (1, 4), 2: (5, 8), 3: (9, 18)}
DEFAULT_MAX_ACTIONS = 18
#: Gap between initial footprints (m).
INITIAL_GAP = 0.03
#: Published positions are given to this many decimals (well inside the 0.05 m FSA tolerance).
POSITION_DECIMALS = 4

BLOCKS = tuple(n for n, s in SPECS.items() if s.kind is ObjectKind.BLOCK)
VEGETABLES = tuple(n for n, s in SPECS.items() if s.kind is ObjectKind.VEGETABLE)
CONTAINERS = ("white bowl", "blue box")
DRAWER = "drawer"

_MAX_WALKS = 60
_MAX_LAYOUTS = 40


@dataclass(frozen=True)
class SynthTask:
    """One generated task (before it is written in the published format)."""

    level: int
    task_class: str
    object_list: tuple[str, ...]
    positions: dict[str, tuple[float, float, float]]
    drawer_open: bool
    actions: tuple[Action, ...]
    id: str = ""

    @property
    def horizon(self) -> int:
        return len(self.actions)

    def xy(self) -> dict[str, tuple[float, float]]:
        return {n: (p[0], p[1]) for n, p in self.positions.items()}

    def world(self) -> PhysicalWorld:
        """A fresh physical world at this task's initial state."""
        return PhysicalWorld(self.object_list, self.xy(), self.drawer_open)


def level_range(level: int, max_actions: int = DEFAULT_MAX_ACTIONS) -> tuple[int, int]:
    """The atomic-action range of ``level``; ``max_actions`` caps every level and stretches the
    top level (level 3 is 9…``max_actions`` when ``max_actions`` > 18)."""
    if level not in LEVEL_RANGES:
        raise ConfigError(f"unknown level {level} (levels are 1, 2, 3)")
    lo, hi = LEVEL_RANGES[level]
    if level == max(LEVEL_RANGES):
        hi = max(hi, max_actions)
    hi = min(hi, max_actions)
    if hi < lo:
        raise ConfigError(
            f"--max-actions {max_actions} leaves level {level} empty (it needs at least {lo})"
        )
    return lo, hi


# --------------------------------------------------------------------------------------------
# Class flavours


@dataclass(frozen=True)
class Flavour:
    """How a task class picks objects and actions."""

    relations: dict[Relation, float]
    open_weight: float
    close_weight: float
    #: weight of picking something that already sits in a container or the drawer
    repick_contained: float
    uses_drawer: float  # probability of a drawer when the length does not require one


FLAVOURS: dict[str, Flavour] = {
    "blockmanipulation": Flavour(
        relations={
            Relation.TOP: 3.0,
            Relation.LEFT: 1.4,
            Relation.RIGHT: 1.4,
            Relation.FRONT: 1.4,
            Relation.BEHIND: 1.4,
            Relation.INTO: 1.2,
        },
        open_weight=0.0,
        close_weight=0.0,
        repick_contained=0.6,
        uses_drawer=0.0,
    ),
    "tabletopcleanup": Flavour(
        relations={
            Relation.INTO: 5.0,
            Relation.TOP: 0.8,
            Relation.LEFT: 0.6,
            Relation.RIGHT: 0.6,
            Relation.FRONT: 0.6,
            Relation.BEHIND: 0.6,
        },
        open_weight=1.4,
        close_weight=1.0,
        repick_contained=0.25,
        uses_drawer=0.6,
    ),
    "vegetablesorting": Flavour(
        relations={
            Relation.INTO: 3.0,
            Relation.LEFT: 1.2,
            Relation.RIGHT: 1.2,
            Relation.FRONT: 1.2,
            Relation.BEHIND: 1.2,
            Relation.TOP: 0.6,
        },
        open_weight=1.0,
        close_weight=0.8,
        repick_contained=0.35,
        uses_drawer=0.3,
    ),
}


def _choose(rng: np.random.Generator, items: Sequence[str], k: int) -> list[str]:
    idx = rng.choice(len(items), size=k, replace=False)
    return [items[int(i)] for i in sorted(idx)]


def _object_set(
    rng: np.random.Generator, task_class: str, level: int, with_drawer: bool
) -> tuple[list[str], list[str]]:
    """(movable objects, fixtures) of a new scene."""
    n_move = {1: (2, 3), 2: (3, 4), 3: (4, 5)}[min(level, 3)]
    k = int(rng.integers(n_move[0], n_move[1] + 1))
    fixtures: list[str] = []
    if task_class == "blockmanipulation":
        n_veg = int(rng.random() < 0.15) * int(rng.integers(1, 3))
        movable = _choose(rng, BLOCKS, min(k, len(BLOCKS)))
        if n_veg:
            movable += _choose(rng, VEGETABLES, n_veg)
        if rng.random() < 0.4:
            fixtures.append(CONTAINERS[int(rng.integers(0, 2))])
    elif task_class == "tabletopcleanup":
        n_veg = int(rng.integers(0, k + 1))
        movable = _choose(rng, BLOCKS, k - n_veg) + _choose(rng, VEGETABLES, n_veg)
        n_cont = 1 if with_drawer else int(rng.integers(1, 3))
        fixtures += _choose(rng, CONTAINERS, n_cont)
    else:
        n_blk = int(rng.random() < 0.2)
        movable = _choose(rng, VEGETABLES, k - n_blk) + _choose(rng, BLOCKS, n_blk)
        fixtures += _choose(rng, CONTAINERS, int(rng.integers(1, 3)))
    if with_drawer:
        fixtures.append(DRAWER)
    return movable, fixtures


# --------------------------------------------------------------------------------------------
# Layout


def _round(v: float) -> float:
    return float(round(v, POSITION_DECIMALS))


def _fixture_position(rng: np.random.Generator, name: str, side: float) -> tuple[float, float]:
    spec = SPECS[name]
    if spec.drawer is not None:
        x = side * float(rng.uniform(0.22, 0.33))
        y = float(rng.uniform(-0.71, -0.62))
    else:
        x = side * float(rng.uniform(0.16, 0.36))
        y = float(rng.uniform(-0.70, -0.28))
    return _round(x), _round(y)


def _fixture_rect(name: str, x: float, y: float) -> tuple[float, float, float, float]:
    spec = SPECS[name]
    if spec.drawer is not None:
        x0, y0, x1, y1 = spec.drawer.open_footprint()
        return (x + x0, y + y0 - _BEHIND_DRAWER, x + x1, y + y1)
    return rect_at(x, y, spec.footprint)


#: How far inside a container's usable floor the centre of anything put into it stays (m):
#: the narrowest object's half width, less a little.
_INTERIOR_INSET = 0.012


def _reach_areas(name: str, x: float, y: float) -> list[tuple[float, float, float, float]]:
    """What of a fixture at (x, y) the arm must reach: where the centres of its contents can be
    (a container's usable floor, inset by :data:`_INTERIOR_INSET`; the drawer's, with the tray
    shut and pulled out) and the drawer's handle, shut and pulled out."""
    spec = SPECS[name]
    interior = spec.interior
    if interior is None:
        return []
    ix, iy = interior.hx - _INTERIOR_INSET, interior.hy - _INTERIOR_INSET
    cx, cy = x + interior.cx, y + interior.cy
    if spec.drawer is None:
        return [(cx - ix, cy - iy, cx + ix, cy + iy)]
    travel = spec.drawer.travel
    hx, hy, _ = spec.drawer.handle_position(0.0)
    return [
        (cx - ix, cy - iy, cx + ix, cy + iy + travel),
        (x + hx, y + hy, x + hx, y + hy + travel),
    ]


#: The strip behind the drawer unit that its carcass hides from the camera; kept clear.
_BEHIND_DRAWER = 0.09


def sample_layout(
    rng: np.random.Generator, movable: Sequence[str], fixtures: Sequence[str]
) -> dict[str, tuple[float, float]] | None:
    """Initial (x, y) of every object, or ``None`` when the draw did not fit."""
    placed: dict[str, tuple[float, float, float, float]] = {}
    xy: dict[str, tuple[float, float]] = {}
    sides = [-1.0, 1.0]
    rng.shuffle(sides)
    for i, name in enumerate(fixtures):
        for _ in range(60):
            side = sides[i % 2] if len(fixtures) > 1 else float(rng.choice([-1.0, 1.0]))
            x, y = _fixture_position(rng, name, side)
            r = _fixture_rect(name, x, y)
            if not rect_inside(rect_at(x, y, SPECS[name].footprint), WORKSPACE):
                continue
            if not all(rect_within_reach(a) for a in _reach_areas(name, x, y)):
                continue
            if any(rects_overlap(r, _pad(o, INITIAL_GAP)) for o in placed.values()):
                continue
            placed[name], xy[name] = r, (x, y)
            break
        else:
            return None
    x0, y0, x1, y1 = INITIAL_REGION
    for name in movable:
        spec = SPECS[name]
        hx, hy = spec.footprint
        for _ in range(200):
            x = _round(float(rng.uniform(x0 + hx, x1 - hx)))
            y = _round(float(rng.uniform(y0 + hy, y1 - hy)))
            r = rect_at(x, y, (hx, hy))
            if not within_reach(x, y):
                continue
            if any(rects_overlap(_pad(r, INITIAL_GAP), o) for o in placed.values()):
                continue
            placed[name], xy[name] = r, (x, y)
            break
        else:
            return None
    return xy


def _pad(r: tuple[float, float, float, float], pad: float) -> tuple[float, float, float, float]:
    return (r[0] - pad, r[1] - pad, r[2] + pad, r[3] + pad)


# --------------------------------------------------------------------------------------------
# Actions


def _hidden_by_drawer(world: PhysicalWorld, name: str, x: float, y: float) -> bool:
    """Would ``name`` standing on the table at (x, y) be in the strip the drawer unit hides?"""
    for d, spec in world.specs.items():
        if spec.drawer is None:
            continue
        dx, dy, _ = world.pos[d]
        hx, hy, _ = spec.drawer.carcass_half
        hidden = (dx - hx, dy - hy - _BEHIND_DRAWER, dx + hx, dy - hy)
        if rects_overlap(rect_at(x, y, world.specs[name].footprint), hidden):
            return True
    return False


Move = tuple[str, float, list[Action]]

#: A horizontal placement must be this much nearer its reference than any other object, so that
#: the paper's reference criterion (the object nearest to the placement) names it unambiguously.
REFERENCE_MARGIN = 1.4
#: ... and no other object may be within this distance (m) of where it lands.
REFERENCE_CLEAR = 0.13


def _unambiguous(
    world: PhysicalWorld, obj: str, ref: str, rel: Relation, at: Sequence[float]
) -> bool:
    """Would an observer name ``ref`` (and ``rel``) for this placement, and nothing else?

    ``top`` needs a reference with nothing on it, resting on the table or on a stack (else "on
    the top of ref's stack" names another object than the one it lands on); a horizontal relation
    needs a reference standing alone on the table (not stacked, not inside a container, nothing on
    it) that is clearly the nearest object to where the placed object lands.
    """
    strict = world.strict
    sup = strict.supports[ref]
    if rel is Relation.TOP:
        return strict.on_top_of(ref) is None and sup.kind != "in"
    if not rel.is_horizontal:
        return True
    if sup.kind != "table" or strict.on_top_of(ref) is not None:
        return False
    x, y = float(at[0]), float(at[1])
    rx, ry = strict.table_position(ref)
    d_ref = math.hypot(x - rx, y - ry)
    for other in world.specs:
        if other in (obj, ref) or strict.supports[other].kind == "in":
            continue
        ox, oy = strict.table_position(other)
        d = math.hypot(x - ox, y - oy)
        if d < REFERENCE_CLEAR or d < REFERENCE_MARGIN * d_ref:
            return False
    return True


def _moves(
    world: PhysicalWorld,
    flavour: Flavour,
    last_moved: dict[str, int],
    step: int,
    last: Action | None = None,
) -> list[Move]:
    """Every plausible next move — a pick-and-place or a drawer action — as (kind, weight within
    its kind, actions); the kind is the relation or the drawer action."""
    out: list[Move] = []
    names = list(world.specs)
    for obj in names:
        if not world.specs[obj].movable:
            continue
        pick = Action.pick(obj)
        if world.check(pick) is not None:
            continue
        held = world.copy()
        held.apply(pick)
        contained = world.strict.supports[obj].kind == "in"
        recency = step - last_moved.get(obj, -10)
        w_obj = (flavour.repick_contained if contained else 1.0) * (0.25 if recency <= 1 else 1.0)
        for ref in names:
            if ref == obj:
                continue
            for rel in flavour.relations:
                if rel is Relation.INTO and world.specs[ref].interior is None:
                    continue
                place = Action.place(ref, rel)
                try:
                    effect = held.preview(place)
                except PreconditionError:
                    continue
                assert effect.before is not None and effect.after is not None
                if math.dist(effect.before, effect.after) < 0.02:
                    continue  # a no-op: it would end where it already is
                if rel.is_horizontal and _hidden_by_drawer(world, obj, *effect.after[:2]):
                    continue
                if not _unambiguous(held, obj, ref, rel, effect.after[:2]):
                    continue
                out.append((rel.value, w_obj, [pick, place]))
    drawers = [n for n, s in world.specs.items() if s.drawer is not None]
    if drawers and world.held is None:
        is_open = world.extension[drawers[0]] > 0
        op = Action.close() if is_open else Action.open()
        undo = last is not None and last.op in (Op.OPEN, Op.CLOSE)
        if not undo and world.check(op) is None:
            out.append((op.op.value, 1.0, [op]))
    return out


def _kind_weight(flavour: Flavour, kind: str) -> float:
    if kind == "open":
        return flavour.open_weight
    if kind == "close":
        return flavour.close_weight
    return flavour.relations.get(Relation(kind), 0.0)


def _walk(
    rng: np.random.Generator, world: PhysicalWorld, flavour: Flavour, length: int
) -> list[Action] | None:
    actions: list[Action] = []
    last_moved: dict[str, int] = {}
    step = 0
    while len(actions) < length:
        remaining = length - len(actions)
        last = actions[-1] if actions else None
        moves = [
            m for m in _moves(world, flavour, last_moved, step, last) if len(m[2]) <= remaining
        ]
        kinds = sorted({m[0] for m in moves})
        kind_w = []
        for kind in kinds:
            w = _kind_weight(flavour, kind)
            if kind in ("open", "close"):
                # Single actions fix the parity: favour one when the remainder is odd.
                w *= 3.0 if remaining % 2 == 1 else (0.35 if remaining < 4 else 0.8)
            kind_w.append(w)
        weights = np.array(kind_w, dtype=np.float64)
        if not kinds or weights.sum() <= 0:
            return None
        kind = kinds[int(rng.choice(len(kinds), p=weights / weights.sum()))]
        weighted = [(w, mv) for k, w, mv in moves if k == kind]
        ws = np.array([w for w, _ in weighted], dtype=np.float64)
        pick = int(rng.choice(len(weighted), p=ws / ws.sum()))
        for a in weighted[pick][1]:
            world.apply(a, len(actions))
            actions.append(a)
            if a.op is Op.PLACE and actions[-2].obj is not None:
                last_moved[actions[-2].obj] = step
        step += 1
    return actions


def _choose_length(rng: np.random.Generator, level: int, task_class: str, max_actions: int) -> int:
    lo, hi = level_range(level, max_actions)
    values = list(range(lo, hi + 1))
    if FLAVOURS[task_class].open_weight <= 0:
        values = [v for v in values if v % 2 == 0] or [hi + (hi % 2)]
    weights = np.array([0.35 if v == 1 else 1.0 for v in values], dtype=np.float64)
    return int(values[int(rng.choice(len(values), p=weights / weights.sum()))])


def sample_task(
    rng: np.random.Generator,
    level: int,
    task_class: str,
    length: int | None = None,
    max_actions: int = DEFAULT_MAX_ACTIONS,
) -> SynthTask:
    """One valid, plausible task of ``task_class`` at ``level`` (``length`` atomic actions, or a
    length drawn from the level's range)."""
    if task_class not in FLAVOURS:
        raise ConfigError(f"unknown task class {task_class!r} ({', '.join(CLASSES)})")
    flavour = FLAVOURS[task_class]
    n = length if length is not None else _choose_length(rng, level, task_class, max_actions)
    if n < 1:
        raise ConfigError("a task needs at least one action")
    for _ in range(_MAX_LAYOUTS):
        with_drawer = n % 2 == 1 or (flavour.uses_drawer > 0 and rng.random() < flavour.uses_drawer)
        if with_drawer and flavour.open_weight <= 0:
            raise ConfigError(f"{task_class} tasks have no drawer, so their length must be even")
        movable, fixtures = _object_set(rng, task_class, level, with_drawer)
        xy = sample_layout(rng, movable, fixtures)
        if xy is None:
            continue
        drawer_open = with_drawer and bool(rng.random() < 0.3)
        if n == 1 and with_drawer:
            drawer_open = bool(rng.random() < 0.5)
        names = list(movable) + list(fixtures)
        for _ in range(_MAX_WALKS):
            world = PhysicalWorld(names, xy, drawer_open)
            actions = _walk(rng, world, flavour, n)
            if actions is not None:
                positions = {
                    name: (xy[name][0], xy[name][1], _round(SPECS[name].rest_z)) for name in names
                }
                order = _object_order(rng, names)
                return SynthTask(
                    level,
                    task_class,
                    tuple(order),
                    {name: positions[name] for name in order},
                    drawer_open,
                    tuple(actions),
                )
    raise ConfigError(
        f"could not sample a {task_class} task of {n} actions at level {level}; try another seed"
    )


def _object_order(rng: np.random.Generator, names: Sequence[str]) -> list[str]:
    order = list(names)
    rng.shuffle(order)
    return order


# --------------------------------------------------------------------------------------------
# Whole benchmarks


def task_plan(n_tasks: int, levels: Sequence[int]) -> list[tuple[int, str]]:
    """(level, class) of each task: levels as even as ``n_tasks`` allows, classes round-robin
    (starting one class further at each level, so three tasks cover all three classes)."""
    if n_tasks < 0:
        raise ConfigError("--tasks must be at least 0")
    levels = list(dict.fromkeys(levels))
    if not levels:
        raise ConfigError("no levels to generate")
    out: list[tuple[int, str]] = []
    for i, level in enumerate(levels):
        count = n_tasks // len(levels) + (1 if i < n_tasks % len(levels) else 0)
        out.extend((level, CLASSES[(i + j) % len(CLASSES)]) for j in range(count))
    return out


def task_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of task ``index`` under ``seed`` (independent of every other task)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, 0x5E7, index]))


def sample_benchmark(
    n_tasks: int,
    seed: int,
    levels: Sequence[int] = (1, 2, 3),
    max_actions: int = DEFAULT_MAX_ACTIONS,
    progress: bool = False,
) -> list[SynthTask]:
    """``n_tasks`` tasks with published-style ids ``level{L}_{n}_{class}_{k}``.

    ``n`` is the task's number of atomic actions and ``k`` counts tasks of the same level, length
    and class from 1 (the published ids follow this pattern).  Same arguments, same tasks.
    """
    for level in levels:
        level_range(level, max_actions)
    tasks: list[SynthTask] = []
    counters: dict[tuple[int, int, str], int] = {}
    plan = task_plan(n_tasks, levels)
    from longvil.progress import progress_bar

    for index, (level, task_class) in enumerate(
        progress_bar(plan, desc="sampling tasks", unit="task", enabled=progress)
    ):
        task = sample_task(task_rng(seed, index), level, task_class, max_actions=max_actions)
        key = (level, task.horizon, task_class)
        counters[key] = counters.get(key, 0) + 1
        tid = f"level{level}_{task.horizon}_{task_class}_{counters[key]}"
        tasks.append(
            SynthTask(
                task.level,
                task.task_class,
                task.object_list,
                task.positions,
                task.drawer_open,
                task.actions,
                tid,
            )
        )
    return tasks
