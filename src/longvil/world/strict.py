"""The strict symbolic world: the paper's final-state semantics, made precise.

State: every object rests on the table at (x, y), on top of another object, or inside a container
(or drawer); at most one object is held; each drawer is open or closed.

* ``pick(o)`` — the hand is empty, ``o`` is in the scene, is not a drawer, has nothing on top of it
  and is not shut inside a closed drawer.  A container is picked with its contents.
* ``place(ref, rel)`` — something is held; ``ref`` is in the scene and is neither the held object
  nor carried by it.  ``left/right/front/behind`` put the held object on the table
  :data:`RELATION_DISTANCE` (0.10 m) from ``ref``'s table position along the relation's axis
  (front = +y, behind = −y, left = −x, right = +x); ``top`` puts it on the top of ``ref``'s stack;
  ``into`` needs a container or drawer, and a drawer must be open.
* ``open()`` / ``close()`` — act on the scene's drawer(s); there must be one, and it must not already
  be in the requested state.

Two final states match (FSA) when every object has the same support (the same table position within
:data:`POSITION_TOLERANCE`, or the same object under/around it), nothing is held and the drawers
agree.  Every violation raises :class:`~longvil.errors.PreconditionError`, a ``ProgramError``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

from longvil.domain import Action, ObjectKind, Op, Relation, object_kind
from longvil.errors import PreconditionError

RELATION_DISTANCE = 0.10
POSITION_TOLERANCE = 0.05

SupportKind = Literal["table", "on", "in"]


@dataclass(frozen=True, slots=True)
class Support:
    """Where an object rests: on the table at (x, y), ``on`` another object, or ``in`` one."""

    kind: SupportKind
    ref: str | None = None
    x: float = math.nan
    y: float = math.nan

    def describe(self) -> str:
        if self.kind == "table":
            return f"table ({self.x:+.3f}, {self.y:+.3f})"
        return f"{'on top of' if self.kind == 'on' else 'into'} {self.ref}"


@dataclass(frozen=True)
class WorldState:
    supports: Mapping[str, Support]
    held: str | None
    drawers: Mapping[str, bool]  # name → open

    def to_json(self) -> dict[str, object]:
        return {
            "objects": {
                name: (
                    {"support": "table", "x": round(s.x, 4), "y": round(s.y, 4)}
                    if s.kind == "table"
                    else {"support": s.kind, "ref": s.ref}
                )
                for name, s in self.supports.items()
            },
            "held": self.held,
            "drawers": {
                name: ("open" if is_open else "closed") for name, is_open in self.drawers.items()
            },
        }


def _same_place(a: Support, b: Support, tol: float) -> bool:
    if math.isnan(a.x) and math.isnan(b.x):  # positions unknown on both sides
        return True
    return math.hypot(a.x - b.x, a.y - b.y) <= tol + 1e-9


def state_differences(
    pred: WorldState, ref: WorldState, tol: float = POSITION_TOLERANCE
) -> list[str]:
    """Why two final states differ (empty when they match, the FSA criterion)."""
    diffs: list[str] = []
    if pred.held is not None:
        diffs.append(f"{pred.held} is still held")
    if ref.held is not None and ref.held != pred.held:
        diffs.append(f"reference holds {ref.held}")
    for name in sorted(set(pred.supports) | set(ref.supports)):
        a, b = pred.supports.get(name), ref.supports.get(name)
        if a is None or b is None:
            diffs.append(f"{name}: only in {'reference' if a is None else 'prediction'}")
        elif (a.kind, a.ref) != (b.kind, b.ref) or (
            a.kind == "table" and not _same_place(a, b, tol)
        ):
            diffs.append(f"{name}: {a.describe()} instead of {b.describe()}")
    for name in sorted(set(pred.drawers) | set(ref.drawers)):
        if pred.drawers.get(name) != ref.drawers.get(name):
            state = "open" if pred.drawers.get(name) else "closed"
            diffs.append(f"{name} is {state}")
    return diffs


class StrictWorld:
    """A mutable world; :meth:`apply` one atomic action at a time, :meth:`state` to read it."""

    def __init__(
        self,
        object_list: Iterable[str],
        positions: Mapping[str, tuple[float, float]] | None = None,
        drawer_open: bool = False,
        kinds: Mapping[str, ObjectKind] | None = None,
    ) -> None:
        names = list(dict.fromkeys(object_list))
        positions = positions or {}
        self.kinds: dict[str, ObjectKind] = {
            n: (kinds[n] if kinds and n in kinds else object_kind(n)) for n in names
        }
        self.supports: dict[str, Support] = {}
        for n in names:
            x, y = positions.get(n, (math.nan, math.nan))
            self.supports[n] = Support("table", None, float(x), float(y))
        self.held: str | None = None
        self.drawers: dict[str, bool] = {
            n: drawer_open for n, k in self.kinds.items() if k is ObjectKind.DRAWER
        }

    # -- queries ------------------------------------------------------------------------------

    def state(self) -> WorldState:
        return WorldState(dict(self.supports), self.held, dict(self.drawers))

    def _known(self, name: str | None, index: int, line: int | None) -> str:
        if name is None or name not in self.supports:
            known = ", ".join(sorted(self.supports))
            raise PreconditionError(
                f"unknown object {name!r} (the scene has: {known})", index, line
            )
        return name

    def on_top_of(self, name: str) -> str | None:
        for other, s in self.supports.items():
            if s.kind == "on" and s.ref == name and other != self.held:
                return other
        return None

    def stack_top(self, name: str) -> str:
        cur, seen = name, {name}
        while (above := self.on_top_of(cur)) is not None and above not in seen:
            seen.add(above)
            cur = above
        return cur

    def carried_by(self, name: str) -> set[str]:
        """Objects resting (transitively) on or in ``name``."""
        out: set[str] = set()
        frontier = [name]
        while frontier:
            cur = frontier.pop()
            for other, s in self.supports.items():
                if s.ref == cur and other not in out and other != name:
                    out.add(other)
                    frontier.append(other)
        return out

    def shut_in(self, name: str) -> str | None:
        """The closed drawer ``name`` is (transitively) inside, if any."""
        cur, seen = name, set()
        while cur not in seen:
            seen.add(cur)
            s = self.supports[cur]
            if s.kind == "table" or s.ref is None:
                return None
            if s.kind == "in" and self.drawers.get(s.ref) is False:
                return s.ref
            cur = s.ref
        return None

    def table_position(self, name: str) -> tuple[float, float]:
        cur, seen = name, set()
        while cur not in seen:
            seen.add(cur)
            s = self.supports[cur]
            if s.kind == "table" or s.ref is None:
                return s.x, s.y
            cur = s.ref
        return math.nan, math.nan

    # -- actions ------------------------------------------------------------------------------

    def apply(self, action: Action, index: int = 0, line: int | None = None) -> None:
        if action.op is Op.PICK:
            self._pick(action, index, line)
        elif action.op is Op.PLACE:
            self._place(action, index, line)
        else:
            self._drawer(action.op is Op.OPEN, index, line)

    def run(self, actions: Sequence[Action]) -> None:
        for i, a in enumerate(actions):
            self.apply(a, i)

    def _pick(self, action: Action, index: int, line: int | None) -> None:
        obj = self._known(action.obj, index, line)
        if self.held is not None:
            raise PreconditionError(
                f"pick({obj!r}): the hand already holds {self.held!r}", index, line
            )
        if self.kinds[obj] is ObjectKind.DRAWER:
            raise PreconditionError(f"pick({obj!r}): a drawer cannot be picked up", index, line)
        above = self.on_top_of(obj)
        if above is not None:
            raise PreconditionError(f"pick({obj!r}): {above!r} is on top of it", index, line)
        drawer = self.shut_in(obj)
        if drawer is not None:
            raise PreconditionError(f"pick({obj!r}): it is inside the closed {drawer}", index, line)
        self.held = obj

    def _place(self, action: Action, index: int, line: int | None) -> None:
        ref = self._known(action.obj, index, line)
        rel = action.rel
        assert rel is not None
        held = self.held
        what = f"place({ref!r},{rel.value!r})"
        if held is None:
            raise PreconditionError(f"{what}: the hand holds nothing", index, line)
        if ref == held:
            raise PreconditionError(
                f"{what}: cannot place {held!r} relative to itself", index, line
            )
        if ref in self.carried_by(held):
            raise PreconditionError(f"{what}: {ref!r} is carried by the held {held!r}", index, line)
        if rel is Relation.INTO:
            if self.kinds[ref] not in (ObjectKind.CONTAINER, ObjectKind.DRAWER):
                raise PreconditionError(f"{what}: {ref!r} is not a container", index, line)
            if self.kinds[ref] is ObjectKind.DRAWER and not self.drawers.get(ref, False):
                raise PreconditionError(f"{what}: the {ref} is closed", index, line)
        if rel in (Relation.INTO, Relation.TOP):
            drawer = self.shut_in(ref)
            if drawer is not None:
                raise PreconditionError(
                    f"{what}: {ref!r} is inside the closed {drawer}", index, line
                )
        if rel is Relation.INTO:
            self.supports[held] = Support("in", ref)
        elif rel is Relation.TOP:
            self.supports[held] = Support("on", self.stack_top(ref))
        else:
            x, y = self.table_position(ref)
            dx, dy = rel.axis
            self.supports[held] = Support(
                "table", None, x + RELATION_DISTANCE * dx, y + RELATION_DISTANCE * dy
            )
        self.held = None

    def _drawer(self, to_open: bool, index: int, line: int | None) -> None:
        verb = "open" if to_open else "close"
        if not self.drawers:
            raise PreconditionError(f"{verb}(): there is no drawer in the scene", index, line)
        if all(is_open == to_open for is_open in self.drawers.values()):
            state = "open" if to_open else "closed"
            raise PreconditionError(f"{verb}(): the drawer is already {state}", index, line)
        for name in self.drawers:
            self.drawers[name] = to_open
