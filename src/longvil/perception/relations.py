"""Where a placed object came to rest, in the benchmark's terms: the reference object and the
relation, each with a margin.

Tests, in order:

* **into** — the object's silhouette lies inside a container's (the bowl's or the box's outline,
  or the open drawer's tray); its walls may hide part of it.
* **top** — it stands on a block: centred over it, its bottom edge inside the block's
  silhouette (on the block's top face), close to it on the table plane.
* **left / right / front / behind** — on the table plane (:mod:`longvil.perception.table`), the
  reference is the nearest object that stands alone (the paper's criterion: nearest to the
  placement, containers allowed), the relation the dominant axis of the offset: *front* is
  nearer the camera.

The symbolic state (:class:`World`) remembers what stands on or in what, from the judgements
made so far, so that a stacked or contained object is not taken as a horizontal reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from longvil.domain import ObjectKind, Relation
from longvil.perception.config.scene import SCENE_DEFAULTS, RelationsConfig
from longvil.perception.segment import Blob
from longvil.perception.tracking import Tracking

#: guards against division by zero, not thresholds
_EPS = 1e-6
_TINY = 1e-9

SupportOf = tuple[str, str | None]


class Supports(dict[str, SupportOf]):
    """``object → support`` that also counts, for each object, how many stand on it, kept up to
    date by every way a dict can change — so :meth:`World.has_on_top` is one lookup instead of a
    scan of every object (the scan made judging a placement quadratic in the objects)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__()
        self._on: dict[str, int] = {}
        self.update(*args, **kwargs)

    def _count(self, support: SupportOf | None, delta: int) -> None:
        if support is not None and support[0] == "on" and support[1] is not None:
            ref = support[1]
            n = self._on.get(ref, 0) + delta
            if n:
                self._on[ref] = n
            else:
                self._on.pop(ref, None)

    def __setitem__(self, key: str, value: SupportOf) -> None:
        self._count(self.get(key), -1)
        super().__setitem__(key, value)
        self._count(value, +1)

    def __delitem__(self, key: str) -> None:
        self._count(self.get(key), -1)
        super().__delitem__(key)

    def update(self, *args: Any, **kwargs: Any) -> None:
        for k, v in dict(*args, **kwargs).items():
            self[k] = v

    def setdefault(self, key: str, default: SupportOf = ("table", None)) -> SupportOf:
        if key not in self:
            self[key] = default
        return self[key]

    def pop(self, key: str, *default: Any) -> Any:
        if key in self:
            value = self[key]
            del self[key]
            return value
        if default:
            return default[0]
        raise KeyError(key)

    def popitem(self) -> tuple[str, SupportOf]:
        key, value = super().popitem()
        self._count(value, -1)
        return key, value

    def clear(self) -> None:
        super().clear()
        self._on.clear()

    def __ior__(self, other: Any) -> Supports:  # type: ignore[override,misc]
        self.update(other)
        return self

    def __reduce__(self) -> tuple[type[Supports], tuple[dict[str, SupportOf]]]:
        return (Supports, (dict(self),))  # pickled and copied as a plain dict, counted again

    def on_count(self, name: str) -> int:
        """How many objects stand on ``name``."""
        return self._on.get(name, 0)


@dataclass
class World:
    """What the judgements so far say: supports (``table`` / ``on`` X / ``in`` X)."""

    supports: dict[str, SupportOf]

    def __post_init__(self) -> None:
        if not isinstance(self.supports, Supports):
            self.supports = Supports(self.supports)

    @staticmethod
    def start(objects: list[str]) -> World:
        return World({n: ("table", None) for n in objects})

    def place(self, obj: str, relation: Relation, ref: str) -> None:
        if relation is Relation.TOP:
            self.supports[obj] = ("on", ref)
        elif relation is Relation.INTO:
            self.supports[obj] = ("in", ref)
        else:
            self.supports[obj] = ("table", None)

    def has_on_top(self, name: str) -> bool:
        supports = self.supports
        if not isinstance(supports, Supports):  # replaced by a plain dict after construction
            supports = self.supports = Supports(supports)
        return supports.on_count(name) > 0

    def alone_on_table(self, name: str) -> bool:
        return self.supports.get(name, ("table", None))[0] == "table" and not self.has_on_top(name)


@dataclass
class Candidate:
    name: str
    relation: Relation
    distance_m: float
    dx_m: float
    dy_m: float
    axis_margin: float  # (|major| − |minor|) / |offset|: 1 = exactly on an axis

    @staticmethod
    def between(name: str, po: tuple[float, float], pr: tuple[float, float]) -> Candidate:
        """The relation of a point ``po`` to reference ``name`` at ``pr`` (table metres): the
        dominant axis of the offset, and how dominant it is."""
        dx, dy = po[0] - pr[0], po[1] - pr[1]
        d = math.hypot(dx, dy)
        if abs(dx) >= abs(dy):
            rel = Relation.RIGHT if dx > 0 else Relation.LEFT
        else:
            rel = Relation.FRONT if dy > 0 else Relation.BEHIND
        axis = (max(abs(dx), abs(dy)) - min(abs(dx), abs(dy))) / max(d, _TINY)
        return Candidate(name, rel, d, dx, dy, axis)

    def describe(self) -> dict[str, Any]:
        return {
            "reference": self.name,
            "relation": self.relation.value,
            "distance_m": round(self.distance_m, 3),
            "offset_m": [round(self.dx_m, 3), round(self.dy_m, 3)],
            "axis_margin": round(self.axis_margin, 2),
        }


@dataclass
class Judgement:
    obj: str
    frame: int
    relation: Relation | None
    reference: str | None
    margin: float  # how clearly this answer beats the next (0 = a tie)
    test: str  # into | top | horizontal | none
    candidates: list[Candidate] = field(default_factory=list)
    details: dict[str, Any] = field(default_factory=dict)

    def describe(self) -> dict[str, Any]:
        return {
            "object": self.obj,
            "frame": self.frame,
            "relation": None if self.relation is None else self.relation.value,
            "reference": self.reference,
            "margin": round(self.margin, 3),
            "test": self.test,
            "candidates": [c.describe() for c in self.candidates[:4]],
            **self.details,
        }


def table_position(tr: Tracking, name: str, b: Blob) -> tuple[float, float]:
    """Centre of an object standing on the table: its silhouette's bottom (the front edge of
    its base) moved back by half its depth."""
    app = tr.appearances[name]
    if app.kind is ObjectKind.DRAWER:
        closed = tr.drawer_boxes.get("closed")
        bottom = float(closed[3]) if closed is not None else float(b.y1)
    else:
        bottom = float(b.y1) - 0.5
    x, y = tr.plane.to_table(b.cx, bottom)
    return x, y - 0.5 * app.shape.depth


def _blob_at(tr: Tracking, name: str, frame: int) -> Blob | None:
    """Where ``name`` stood at ``frame`` (a rest that had begun by then and not yet ended)."""
    for r in tr.tracks[name].rests:
        if r.start <= frame and (r.end is None or frame <= r.end):
            return r.blob
    return None


def container_centre(
    tr: Tracking, name: str, cfg: RelationsConfig = SCENE_DEFAULTS.relations
) -> tuple[float, float] | None:
    """A container's centre on the table plane (from its first footprint)."""
    t = tr.tracks[name]
    if not t.rests:
        return None
    a = tr.appearances[name]
    b = t.rests[0].blob
    if a.shape.round:  # what a bowl shows best is its lit inside, near its floor
        return tr.plane.to_table(b.cx, b.cy, cfg.bowl_centre_height_frac * a.shape.height)
    return table_position(tr, name, b)


def seen_position(
    tr: Tracking, name: str, b: Blob, cfg: RelationsConfig = SCENE_DEFAULTS.relations
) -> tuple[float, float]:
    """Where an object stands, from its silhouette's centre at half its height — what is left to
    see of it when a container's wall hides its base."""
    a = tr.appearances[name]
    return tr.plane.to_table(b.cx, b.cy, 0.5 * a.shape.height + cfg.seen_centre_lift_m)


def _plane_scale(tr: Tracking, name: str, cfg: RelationsConfig = SCENE_DEFAULTS.relations) -> float:
    """How much the table plane stretches distances at a container: its silhouette's width at
    its base, measured on the plane, over its known width (1 where the plane is right; a
    perturbed camera makes the estimated plane 0.7-1.5x off).  Distances to the container's
    centre are divided by it, so *inside* is judged at the container's own scale."""
    a = tr.appearances[name]
    b = tr.tracks[name].rests[0].blob
    left = tr.plane.to_table(float(b.x0), float(b.y1))
    right = tr.plane.to_table(float(b.x1), float(b.y1))
    measured = math.hypot(right[0] - left[0], right[1] - left[1])
    return min(
        cfg.plane_scale_max,
        max(cfg.plane_scale_min, measured / max(_EPS, a.shape.apparent_width)),
    )


def _into(
    tr: Tracking,
    obj: str,
    b: Blob,
    frame: int,
    only: str | None = None,
    cfg: RelationsConfig = SCENE_DEFAULTS.relations,
) -> tuple[str, float] | None:
    """The container holding ``b``, with a margin (0–1: how far inside the limit it is);
    ``only`` restricts the test to one container."""
    best: tuple[str, float] | None = None
    po = seen_position(tr, obj, b, cfg)
    for name, t in tr.tracks.items():
        a = tr.appearances[name]
        if name == obj or not a.shape.container or not t.rests:
            continue
        if only is not None and name != only:
            continue
        if a.kind is ObjectKind.DRAWER:
            if not tr.drawer_open_at(frame):
                continue
            box = tr.drawer_boxes.get("open")
            if box is None:
                continue
            x0, y0, x1, y1 = (float(v) for v in box)
            wx, wy = (x1 - x0) / 2.0, (y1 - y0) / 2.0
            depth = 1.0 - max(abs(b.cx - (x0 + wx)) / wx, abs(b.cy - (y0 + wy)) / wy)
            if depth > cfg.into_drawer_depth_min and (best is None or depth > best[1]):
                best = (name, depth)
            continue
        pc = container_centre(tr, name, cfg)
        if pc is None:
            continue
        d = math.hypot(po[0] - pc[0], po[1] - pc[1])
        if not a.shape.round:  # a bowl's rim gives no clean base width to measure
            d /= _plane_scale(tr, name, cfg)
        limit = cfg.into_radius_round_m if a.shape.round else cfg.into_radius_square_m
        if d >= limit:
            continue
        if not a.shape.round:
            # seen over a wall, an object behind the box shows only its top, high on the box
            cb = t.rests[0].blob
            if b.y1 < cb.y0 + cfg.box_wall_top_frac * cb.height:
                continue
            # what is inside has its base hidden by the near wall: a silhouette reaching below
            # the box's stands in front of it
            if b.y1 > cb.y1 + cfg.box_front_frac * cb.height:
                continue
        margin = (limit - d) / limit
        if best is None or margin > best[1]:
            best = (name, margin)
    return best


def _top(
    tr: Tracking,
    world: World,
    obj: str,
    b: Blob,
    frame: int,
    only: str | None = None,
    cfg: RelationsConfig = SCENE_DEFAULTS.relations,
) -> tuple[str, float] | None:
    """The block ``b`` stands on, with a margin (0–1); ``only`` restricts the test to one block."""
    po = table_position(tr, obj, b)
    best: tuple[str, float] | None = None
    for name in tr.objects:
        if only is not None and name != only:
            continue
        a = tr.appearances[name]
        if name == obj or a.kind is not ObjectKind.BLOCK or world.has_on_top(name):
            continue
        if world.supports.get(name, ("table", None))[0] == "in":
            continue
        rb = _blob_at(tr, name, frame)
        if rb is None:
            continue
        overlap_x = min(b.x1, rb.x1) - max(b.x0, rb.x0)
        if overlap_x < cfg.top_overlap_min * min(b.width, rb.width):
            continue
        # its bottom edge rests on the block's top face: inside the block's silhouette
        inside = (b.y1 - rb.y0) / max(1.0, float(rb.height))
        if not cfg.top_inside_min <= inside <= cfg.top_inside_max:
            continue
        pr = table_position(tr, name, rb)
        d = math.hypot(po[0] - pr[0], po[1] - pr[1])
        limit = cfg.top_max_distance_m
        if d > limit:
            continue
        margin = min(1.0, (limit - d) / limit + 0.5 * min(inside, cfg.top_inside_bonus_cap))
        if best is None or margin > best[1]:
            best = (name, margin)
    return best


def horizontal_candidates(
    tr: Tracking, world: World, obj: str, b: Blob, frame: int
) -> list[Candidate]:
    po = table_position(tr, obj, b)
    out: list[Candidate] = []
    for name in tr.objects:
        if name == obj or not world.alone_on_table(name):
            continue
        a = tr.appearances[name]
        if a.kind is ObjectKind.DRAWER:
            continue  # nothing is put beside the drawer unit's centre: it is too big
        rb = _blob_at(tr, name, frame)
        if rb is None:
            continue
        out.append(Candidate.between(name, po, table_position(tr, name, rb)))
    out.sort(key=lambda c: c.distance_m)
    return out


def _stands_on(
    tr: Tracking, c: Candidate, b: Blob, frame: int, cfg: RelationsConfig = SCENE_DEFAULTS.relations
) -> bool:
    """Too close to a block to stand beside it, neither in front of it nor clearly above its
    silhouette in the image: it stands on it."""
    if not (
        tr.appearances[c.name].kind is ObjectKind.BLOCK
        and c.distance_m < cfg.top_near_m
        and c.dy_m <= cfg.top_front_max_m
    ):
        return False
    rb = _blob_at(tr, c.name, frame)
    return rb is None or rb.y0 - b.y1 <= cfg.top_gap_max * b.height


def _better_aligned(
    cands: list[Candidate], cfg: RelationsConfig = SCENE_DEFAULTS.relations
) -> Candidate | None:
    """A candidate nearly as near as the nearest and much better aligned with an axis."""
    first = cands[0]
    ties = [c for c in cands[1:] if c.distance_m <= cfg.tie_ratio * first.distance_m]
    if not ties:
        return None
    best = max(ties, key=lambda c: c.axis_margin)
    return best if best.axis_margin >= first.axis_margin + cfg.tie_axis_gain else None


def judge(
    tr: Tracking,
    world: World,
    obj: str,
    b: Blob,
    frame: int,
    cfg: RelationsConfig = SCENE_DEFAULTS.relations,
) -> Judgement:
    """Reference and relation of ``obj`` standing as ``b`` at ``frame``."""
    details: dict[str, Any] = {"position_m": [round(v, 3) for v in table_position(tr, obj, b)]}
    into = _into(tr, obj, b, frame, cfg=cfg)
    if into is not None:
        name, depth = into
        return Judgement(obj, frame, Relation.INTO, name, depth, "into", [], details)
    top = _top(tr, world, obj, b, frame, cfg=cfg)
    if top is not None:
        name, margin = top
        return Judgement(obj, frame, Relation.TOP, name, margin, "top", [], details)
    cands = horizontal_candidates(tr, world, obj, b, frame)
    if not cands:
        return Judgement(obj, frame, None, None, 0.0, "none", [], details)
    first = cands[0]
    if _stands_on(tr, first, b, frame, cfg):
        margin = (cfg.top_near_m - first.distance_m) / cfg.top_near_m
        return Judgement(obj, frame, Relation.TOP, first.name, margin, "top-near", cands, details)
    rival = _better_aligned(cands, cfg)
    if rival is not None:
        # a near tie on distance: a placement is made along one axis of its reference, so the
        # reference the offset runs along wins over the one it runs diagonally from
        details["tie_broken_by_axis"] = {"nearest": first.name, "chosen": rival.name}
        cands = [rival, *[c for c in cands if c is not rival]]
        first = rival
    ratio = (
        cands[1].distance_m / max(first.distance_m, _TINY)
        if len(cands) > 1
        else cfg.lone_reference_ratio
    )
    margin = min(1.0, max(0.0, (ratio - 1.0) / cfg.ratio_margin_span)) * min(
        1.0, first.axis_margin / cfg.axis_margin_span
    )
    details["reference_ratio"] = round(ratio, 2)
    return Judgement(obj, frame, first.relation, first.name, margin, "horizontal", cands, details)


def relation_to(
    tr: Tracking,
    world: World,
    obj: str,
    b: Blob,
    frame: int,
    ref: str,
    cfg: RelationsConfig = SCENE_DEFAULTS.relations,
) -> Judgement:
    """The relation of ``obj`` (standing as ``b`` at ``frame``) to one given reference: inside
    it, on top of it, or the dominant table axis of the offset from it (with the axis margin)."""
    details: dict[str, Any] = {"position_m": [round(v, 3) for v in table_position(tr, obj, b)]}
    if ref not in tr.tracks or ref == obj:
        return Judgement(obj, frame, None, ref, 0.0, "none", [], details)
    into = _into(tr, obj, b, frame, only=ref, cfg=cfg)
    if into is not None:
        return Judgement(obj, frame, Relation.INTO, ref, into[1], "into", [], details)
    top = _top(
        tr, World({**world.supports, ref: ("table", None)}), obj, b, frame, only=ref, cfg=cfg
    )
    if top is not None:
        return Judgement(obj, frame, Relation.TOP, ref, top[1], "top", [], details)
    rb = _blob_at(tr, ref, frame)
    if rb is None:
        last = tr.last_rest_before(ref, frame)
        rb = last.blob if last is not None else None
    if rb is None:
        details["problem"] = f"the {ref} is not seen at rest"
        return Judgement(obj, frame, None, ref, 0.0, "none", [], details)
    cand = Candidate.between(ref, table_position(tr, obj, b), table_position(tr, ref, rb))
    if _stands_on(tr, cand, b, frame, cfg) and not world.has_on_top(ref):
        margin = (cfg.top_near_m - cand.distance_m) / cfg.top_near_m
        return Judgement(obj, frame, Relation.TOP, ref, margin, "top-near", [cand], details)
    margin = min(1.0, cand.axis_margin / cfg.axis_margin_span)
    return Judgement(obj, frame, cand.relation, ref, margin, "horizontal", [cand], details)
