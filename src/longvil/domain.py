"""The vocabulary every part of longvil shares.

* **Objects** are free strings taken from a sample's ``object_list``; :data:`CATALOG` knows the
  LongVILBench objects (their kind, colour word and shape) and :func:`object_kind` guesses the kind
  of names it does not know.
* **Relations**: the six predicates of the robot language and their prose aliases.
* **Atomic actions**: ``pick(o)``, ``place(ref, rel)``, ``open()``, ``close()`` — the dataset's
  ``action_sequences`` and the unit the strict metrics count.
* **Plan steps** ⟨action, frame span, explanation⟩ as pydantic models, because they are written to
  ``plan.json``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import StrEnum

from pydantic import BaseModel, ConfigDict, Field

from longvil.catalog import OBJECTS, CatalogObject
from longvil.catalog import ObjectKind as ObjectKind

# --------------------------------------------------------------------------------------------
# Relations


class Relation(StrEnum):
    """The six spatial predicates.  Scene frame: front = +y, behind = −y, left = −x, right = +x."""

    LEFT = "left"
    RIGHT = "right"
    FRONT = "front"
    BEHIND = "behind"
    TOP = "top"
    INTO = "into"

    @property
    def prose(self) -> str:
        """The phrase the paper's sentences use: ``to the left of``, ``on top of``, ..."""
        return _RELATION_PROSE[self]

    @property
    def axis(self) -> tuple[float, float]:
        """Unit direction (dx, dy) on the table for the four horizontal relations, else (0, 0)."""
        return _RELATION_AXIS[self]

    @property
    def is_horizontal(self) -> bool:
        return self in (Relation.LEFT, Relation.RIGHT, Relation.FRONT, Relation.BEHIND)


_RELATION_PROSE: dict[Relation, str] = {
    Relation.LEFT: "to the left of",
    Relation.RIGHT: "to the right of",
    Relation.FRONT: "in front of",
    Relation.BEHIND: "behind",
    Relation.TOP: "on top of",
    Relation.INTO: "into",
}

_RELATION_AXIS: dict[Relation, tuple[float, float]] = {
    Relation.LEFT: (-1.0, 0.0),
    Relation.RIGHT: (1.0, 0.0),
    Relation.FRONT: (0.0, 1.0),
    Relation.BEHIND: (0.0, -1.0),
    Relation.TOP: (0.0, 0.0),
    Relation.INTO: (0.0, 0.0),
}

#: Prose aliases, longest first so that "to the left of" wins over "left".
RELATION_ALIASES: dict[str, Relation] = {
    "to the left of": Relation.LEFT,
    "on the left of": Relation.LEFT,
    "on the left side of": Relation.LEFT,
    "left of": Relation.LEFT,
    "left": Relation.LEFT,
    "to the right of": Relation.RIGHT,
    "on the right of": Relation.RIGHT,
    "on the right side of": Relation.RIGHT,
    "right of": Relation.RIGHT,
    "right": Relation.RIGHT,
    "in front of": Relation.FRONT,
    "to the front of": Relation.FRONT,
    "in the front of": Relation.FRONT,
    "front of": Relation.FRONT,
    "front": Relation.FRONT,
    "behind": Relation.BEHIND,
    "in back of": Relation.BEHIND,
    "at the back of": Relation.BEHIND,
    "to the back of": Relation.BEHIND,
    "back of": Relation.BEHIND,
    "back": Relation.BEHIND,
    "on top of": Relation.TOP,
    "on the top of": Relation.TOP,
    "onto": Relation.TOP,
    "on to": Relation.TOP,
    "atop": Relation.TOP,
    "on": Relation.TOP,
    "top": Relation.TOP,
    "into": Relation.INTO,
    "inside of": Relation.INTO,
    "inside": Relation.INTO,
    "in": Relation.INTO,
}

_ALIASES_BY_LENGTH = sorted(RELATION_ALIASES, key=len, reverse=True)


def parse_relation(text: str) -> Relation:
    """Map a relation token or prose phrase to a :class:`Relation`.

    >>> parse_relation("on top of")
    <Relation.TOP: 'top'>

    Raises :class:`ValueError` naming the valid choices when nothing matches.
    """
    key = " ".join(text.strip().lower().replace("_", " ").split())
    if key in RELATION_ALIASES:
        return RELATION_ALIASES[key]
    raise ValueError(
        f"unknown relation {text!r} (expected one of {', '.join(r.value for r in Relation)})"
    )


def find_relation_phrase(text: str) -> tuple[Relation, int, int] | None:
    """Find the first relation phrase in a sentence: (relation, start, end) or ``None``.

    Prefers the earliest match, and the longest alias at that position.
    """
    low = text.lower()
    best: tuple[Relation, int, int] | None = None
    for alias in _ALIASES_BY_LENGTH:
        for m in re.finditer(rf"(?<![a-z]){re.escape(alias)}(?![a-z])", low):
            start, end = m.start(), m.end()
            if best is None or start < best[1] or (start == best[1] and end > best[2]):
                best = (RELATION_ALIASES[alias], start, end)
            break
    return best


# --------------------------------------------------------------------------------------------
# Objects


#: A known object's record (kind, colour word, shape, size, ...): the one catalog's.
CatalogEntry = CatalogObject

#: The 14 objects of LongVILBench (plus ``glass``, which appears in published task files):
#: :data:`longvil.catalog.OBJECTS`, the one catalog perception and the simulator read too.
CATALOG: dict[str, CatalogEntry] = OBJECTS

_CONTAINER_WORDS = (
    "bowl", "box", "basket", "glass", "cup", "mug", "plate", "tray", "bin", "container",
    "pot", "jar", "bucket", "crate", "pan",
)  # fmt: skip
_VEGETABLE_WORDS = (
    "banana", "carrot", "chili", "pepper", "corn", "eggplant", "tomato", "potato", "onion",
    "cucumber", "apple", "lemon", "orange fruit", "broccoli", "garlic", "lettuce", "cabbage",
)  # fmt: skip


def object_kind(name: str) -> ObjectKind:
    """Kind of an object name: from :data:`CATALOG`, else guessed from its words."""
    entry = CATALOG.get(canonical_name(name))
    if entry is not None:
        return entry.kind
    words = set(canonical_name(name).split())
    if "drawer" in words or "drawers" in words:
        return ObjectKind.DRAWER
    if words & set(_CONTAINER_WORDS):
        return ObjectKind.CONTAINER
    if words & {w for w in _VEGETABLE_WORDS if " " not in w}:
        return ObjectKind.VEGETABLE
    return ObjectKind.BLOCK


def is_container(name: str) -> bool:
    """Can something be placed ``into`` this object (a container or a drawer)?"""
    return object_kind(name) in (ObjectKind.CONTAINER, ObjectKind.DRAWER)


def canonical_name(name: str) -> str:
    """Lower-case, single-spaced form of a name (``"Green  Cuboid"`` → ``"green cuboid"``)."""
    return " ".join(name.strip().lower().split())


def variable_stem(name: str) -> str:
    """The published variable-name stem of an object: ``blue hexagonalprism`` → ``blue_hexagonalprism``."""
    stem = re.sub(r"[^0-9a-zA-Z]+", "_", canonical_name(name)).strip("_")
    if not stem:
        stem = "obj"
    if stem[0].isdigit():
        stem = "obj_" + stem
    return stem


#: The longest object name accepted, and the most objects in one scene. LongVILBench scenes hold
#: under a dozen objects; the bounds keep every per-object cost of a run small.
MAX_NAME_LENGTH = 100
MAX_OBJECTS = 200


def object_name_problem(name: str) -> str | None:
    """Why ``name`` cannot name an object, or ``None``: empty, too long, or holding a character
    that is not printable (a newline, a tab, an escape, a line or paragraph separator, ...) —
    such a name could start a new line in a file that quotes it."""
    if not name.strip():
        return "an object name is empty"
    if len(name) > MAX_NAME_LENGTH:
        return f"object name {name[:20]!r}... is longer than {MAX_NAME_LENGTH} characters"
    bad = next((c for c in name if not c.isprintable()), None)
    if bad is not None:
        return f"object name {name!r} holds the control character {bad!r}"
    return None


def check_object_names(names: Sequence[str]) -> list[str]:
    """``names`` as a list if every one can name an object and there are at most
    :data:`MAX_OBJECTS`; else :class:`ValueError` with the first problem."""
    if len(names) > MAX_OBJECTS:
        raise ValueError(f"{len(names)} objects; a scene holds at most {MAX_OBJECTS}")
    for name in names:
        problem = object_name_problem(name)
        if problem is not None:
            raise ValueError(problem)
    return list(names)


_ARTICLES = {"the", "a", "an", "this", "that"}


def _match_key(text: str) -> str:
    words = [w for w in re.split(r"[^0-9a-z]+", text.lower()) if w and w not in _ARTICLES]
    return "".join(words)


def resolve_object(text: str, object_list: Iterable[str]) -> str | None:
    """Normalise a mention to a name of ``object_list``, or ``None`` when nothing matches.

    Articles, case, spaces and punctuation do not matter (``"the green cuboid"``,
    ``"purple triangular prism"`` → ``purple triangularprism``).  A plural ``s`` is tolerated.
    A mention that matches nothing is never guessed.
    """
    key = _match_key(text)
    if not key:
        return None
    names = list(object_list)
    by_key = {_match_key(n): n for n in names}
    if key in by_key:
        return by_key[key]
    if key.endswith("s") and key[:-1] in by_key:
        return by_key[key[:-1]]
    if key.endswith("es") and key[:-2] in by_key:
        return by_key[key[:-2]]
    return None


# --------------------------------------------------------------------------------------------
# Atomic actions


class Op(StrEnum):
    PICK = "pick"
    PLACE = "place"
    OPEN = "open"
    CLOSE = "close"


@dataclass(frozen=True, slots=True)
class Action:
    """One atomic action.  ``obj`` is the picked object for ``pick`` and the reference for
    ``place``; ``rel`` is set only for ``place``.  Use the constructors :meth:`pick`, ...
    """

    op: Op
    obj: str | None = None
    rel: Relation | None = None

    @staticmethod
    def pick(obj: str) -> Action:
        return Action(Op.PICK, obj)

    @staticmethod
    def place(ref: str, rel: Relation | str) -> Action:
        return Action(Op.PLACE, ref, Relation(rel))

    @staticmethod
    def open() -> Action:
        return Action(Op.OPEN)

    @staticmethod
    def close() -> Action:
        return Action(Op.CLOSE)

    def __str__(self) -> str:
        """The dataset's spelling: ``pick('green cuboid')``, ``place('blue box','into')``."""
        if self.op is Op.PICK:
            return f"pick('{self.obj}')"
        if self.op is Op.PLACE:
            return f"place('{self.obj}','{self.rel}')"
        return f"{self.op.value}()"


def format_actions(actions: Sequence[Action]) -> list[str]:
    return [str(a) for a in actions]


# --------------------------------------------------------------------------------------------
# Plan steps (written to plan.json)


class ActionModel(BaseModel):
    """On-disk form of an :class:`Action`."""

    model_config = ConfigDict(frozen=True)

    op: Op
    obj: str | None = None
    rel: Relation | None = None

    @classmethod
    def of(cls, action: Action) -> ActionModel:
        return cls(op=action.op, obj=action.obj, rel=action.rel)

    def to_action(self) -> Action:
        return Action(self.op, self.obj, self.rel)


class PlanStep(BaseModel):
    """One plan step ⟨a_i, S_i, e_i⟩: a pick-and-place (two atomic actions), an ``open`` or a
    ``close``, the frames it spans and the explanation the planner gave.
    """

    actions: list[ActionModel]
    frames: list[int] = Field(default_factory=list)
    explanation: str = ""

    @classmethod
    def pick_place(
        cls, obj: str, ref: str, rel: Relation, frames: Sequence[int] = (), explanation: str = ""
    ) -> PlanStep:
        return cls(
            actions=[ActionModel.of(Action.pick(obj)), ActionModel.of(Action.place(ref, rel))],
            frames=list(frames),
            explanation=explanation,
        )

    @classmethod
    def single(cls, action: Action, frames: Sequence[int] = (), explanation: str = "") -> PlanStep:
        return cls(actions=[ActionModel.of(action)], frames=list(frames), explanation=explanation)

    def atomic(self) -> list[Action]:
        return [a.to_action() for a in self.actions]

    @property
    def description(self) -> str:
        """The paper's sentence: ``A hand picks up X and then places it to the left of Y.``"""
        return describe_actions(self.atomic())

    def sentence(self) -> str:
        """The sentence with its frames and reason, as upstream's ``Result.json`` writes it."""
        frames = ""
        if self.frames:
            label = "Frame" if len(self.frames) == 1 else "Frames"
            frames = f" ({label} {','.join(str(f) for f in self.frames)})"
        reason = f" [{self.explanation}]" if self.explanation else ""
        return f"{self.description}{frames}{reason}"


def describe_actions(actions: Sequence[Action]) -> str:
    """English for one step's atomic actions, in the paper's phrasing."""
    if len(actions) == 2 and actions[0].op is Op.PICK and actions[1].op is Op.PLACE:
        obj, place = actions[0], actions[1]
        assert place.rel is not None
        return (
            f"A hand picks up the {obj.obj} and then places it {place.rel.prose} the {place.obj}."
        )
    parts = []
    for a in actions:
        if a.op is Op.PICK:
            parts.append(f"picks up the {a.obj}")
        elif a.op is Op.PLACE:
            assert a.rel is not None
            parts.append(f"places it {a.rel.prose} the {a.obj}")
        elif a.op is Op.OPEN:
            parts.append("opens the drawer")
        else:
            parts.append("closes the drawer")
    return "A hand " + " and then ".join(parts) + "."


def group_into_steps(actions: Sequence[Action]) -> list[list[Action]]:
    """Group atomic actions into plan steps: each ``pick`` with the ``place`` that follows it."""
    steps: list[list[Action]] = []
    i = 0
    while i < len(actions):
        a = actions[i]
        if a.op is Op.PICK and i + 1 < len(actions) and actions[i + 1].op is Op.PLACE:
            steps.append([a, actions[i + 1]])
            i += 2
        else:
            steps.append([a])
            i += 1
    return steps
