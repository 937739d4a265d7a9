"""GPT-4V for Robotics' answers: the scene dictionary, the planner's task sequence, and the
mapping of its actions onto LongVIL's robot language.

Parsing never executes anything: a reply's dictionary is read with :func:`json.loads` or, for a
Python-style dictionary (single quotes, ``True``), :func:`ast.literal_eval` (literals only).

**Mapping** (:func:`map_task_sequence`) — the action list is Grab, MoveHand, Release, PickUp,
Put, SlideOpen, RotateOpen:

* ``Grab(X)`` (with or without the ``PickUp(X)`` that follows) → ``pick(X)``;
* ``Put(X, Y)`` (its ``MoveHand`` before and ``Release`` after belong to it) → ``place(Y, r)``
  with ``r = into`` when Y is a container (or a drawer) and ``top`` otherwise — ``Put`` means
  "put arg1 on arg2", and the scene's only relations are on() and inside();
* ``Release(X)`` with no ``Put`` since ``X`` was grabbed → a place relative to the object the last
  ``MoveHand`` named (``into`` a container, else ``top``); with no object named there, the pick
  is dropped (the object was put back down where it was);
* ``SlideOpen`` / ``RotateOpen`` → ``open()`` (grabbing the drawer's handle for it is not a pick);
* left, right, in front of and behind cannot be expressed — as in the original, whose actions
  have no such argument — so those placements come out as ``top`` (or ``into``); closing a drawer
  cannot be expressed either (there is no closing action);
* a verb outside the list, an object outside the object list, or an object still held at the end
  is left out and noted.  An invented object never reaches the program.
"""

from __future__ import annotations

import ast
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from longvil.domain import Action, ObjectKind, PlanStep, Relation, is_container, object_kind
from longvil.names import resolve_mention, resolve_tail
from longvil.vlm.base import extract_json

ACTIONS = ("Grab", "MoveHand", "Release", "PickUp", "Put", "SlideOpen", "RotateOpen")

_FENCE_RE = re.compile(r"```[ \t]*(?:python|py|json)?[ \t]*\n?(.*?)```", re.S | re.I)


def read_dict(text: str) -> dict[str, Any] | None:
    """The dictionary a reply holds (a fenced block, the whole text, or the first ``{...}``)."""
    candidates = [m.group(1).strip() for m in _FENCE_RE.finditer(text)] + [text.strip()]
    for cand in candidates:
        for attempt in (_json, _literal):
            value = attempt(cand)
            if isinstance(value, dict):
                return value
    value = extract_json(text)
    return value if isinstance(value, dict) else None


def _json(text: str) -> Any:
    try:
        return json.loads(text, strict=False)
    except ValueError:
        return None


def _literal(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        return None


def task_sequence(plan: Mapping[str, Any]) -> list[str] | None:
    """``plan["task_cohesion"]["task_sequence"]`` when it is a list of strings."""
    cohesion = plan.get("task_cohesion")
    seq = cohesion.get("task_sequence") if isinstance(cohesion, Mapping) else None
    if isinstance(seq, list) and all(isinstance(x, str) for x in seq):
        return [str(x) for x in seq]
    return None


_CALL_RE = re.compile(r"^\s*([A-Za-z_]+)\s*\((.*)\)\s*\.?\s*$", re.S)


def parse_call(text: str) -> tuple[str, list[str]] | None:
    """``Put(<cup>, <tray>)`` → ``("Put", ["cup", "tray"])``; ``MoveHand("near the cup")`` →
    ``("MoveHand", ["near the cup"])``; ``None`` when the text is not a call."""
    m = _CALL_RE.match(text)
    if m is None:
        return None
    args: list[str] = []
    depth, quote, cur = 0, "", ""
    for ch in m.group(2):
        if quote:
            if ch == quote:
                quote = ""
            else:
                cur += ch
            continue
        if ch in "\"'":
            quote = ch
        elif ch in "<([":
            depth += 1
            if ch != "<":
                cur += ch
        elif ch in ">)]":
            depth -= 1
            if ch != ">":
                cur += ch
        elif ch == "," and depth <= 0:
            args.append(cur)
            cur = ""
        else:
            cur += ch
    if cur.strip() or args:
        args.append(cur)
    return m.group(1), [a.strip().replace("_", " ") for a in args]


def scene_object_names(scene: Mapping[str, Any]) -> list[str]:
    objs = scene.get("objects")
    if not isinstance(objs, list):
        return []
    return [str(o).strip().strip("<>").replace("_", " ") for o in objs if str(o).strip()]


@dataclass
class MappedPlan:
    steps: list[PlanStep] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    #: per task-sequence entry: what it became
    log: list[dict[str, Any]] = field(default_factory=list)


def _relation_for(ref: str) -> Relation:
    return Relation.INTO if is_container(ref) else Relation.TOP


def map_task_sequence(seq: Sequence[str], objects: Sequence[str]) -> MappedPlan:
    """LongVIL plan steps from a GPT-4V task sequence (see the module docstring)."""
    out = MappedPlan()
    holding: str | None = None  # an object of the list, or "?name" for one outside it
    handle = False  # holding a drawer's handle (for SlideOpen / RotateOpen)
    placed: int | None = None  # index in out.steps of the held object's place, if any
    last_move = ""
    drawers = [o for o in objects if object_kind(o) is ObjectKind.DRAWER]

    def note(k: int, entry: str, what: str) -> None:
        out.log.append({"entry": k, "action": entry, "became": what})

    def resolve(arg: str) -> str | None:
        return resolve_mention(arg, objects) if arg else None

    for k, entry in enumerate(seq, start=1):
        call = parse_call(entry)
        if call is None:
            out.notes.append(f"entry {k} {entry!r} is not an action call; left out")
            note(k, entry, "left out: not a call")
            continue
        verb, args = call
        verb_key = verb.lower()
        first = args[0] if args else ""
        if verb_key == "movehand":
            last_move = first
            note(k, entry, "hand moved")
        elif verb_key in ("grab", "pickup"):
            obj = resolve(first)
            is_handle = "handle" in first.lower() or (
                obj is not None and object_kind(obj) is ObjectKind.DRAWER
            )
            if is_handle:
                handle = True
                note(k, entry, "drawer handle grasped")
                continue
            if verb_key == "pickup" and holding is not None:
                note(k, entry, "merged with the grab")
                continue
            if holding is not None and placed is None:
                out.notes.append(
                    f"entry {k}: {first!r} grabbed while {holding.lstrip('?')!r} is held; "
                    "the earlier grab is left out"
                )
            holding = obj if obj is not None else f"?{first}"
            placed = None
            if obj is None:
                out.notes.append(f"entry {k}: {first!r} is not in the object list; left out")
            note(k, entry, f"pick('{obj}')" if obj else "left out: unknown object")
        elif verb_key == "put":
            dest = args[1] if len(args) > 1 else ""
            ref = resolve(dest)
            if holding is None:
                out.notes.append(f"entry {k}: Put with nothing grabbed; left out")
                note(k, entry, "left out: nothing held")
                continue
            if holding.startswith("?"):
                note(k, entry, "left out: the held object is not in the list")
                continue
            if ref is None or ref == holding:
                out.notes.append(
                    f"entry {k}: {dest!r} is not another object of the list; the put is left out"
                )
                note(k, entry, "left out: unknown destination")
                continue
            step = PlanStep.pick_place(holding, ref, _relation_for(ref), (), entry)
            if placed is not None:
                out.steps[placed] = step  # a second Put of the same grab moves the place
            else:
                out.steps.append(step)
                placed = len(out.steps) - 1
            note(k, entry, str(step.atomic()[-1]))
        elif verb_key == "release":
            if handle and (holding is None or "handle" in first.lower()):
                handle = False
                note(k, entry, "drawer handle released")
                continue
            if holding is None:
                note(k, entry, "nothing held")
                continue
            if placed is None and not holding.startswith("?"):
                ref = resolve_tail(last_move, objects)
                if ref is not None and ref != holding:
                    out.steps.append(
                        PlanStep.pick_place(holding, ref, _relation_for(ref), (), entry)
                    )
                    note(k, entry, str(out.steps[-1].atomic()[-1]) + " (from MoveHand)")
                else:
                    out.notes.append(
                        f"entry {k}: {holding!r} released with no destination named; its pick is left out"
                    )
                    note(k, entry, "left out: no destination")
            else:
                note(k, entry, "released")
            holding, placed = None, None
        elif verb_key in ("slideopen", "rotateopen"):
            if not drawers:
                out.notes.append(f"entry {k}: {verb} but no drawer in the object list; left out")
                note(k, entry, "left out: no drawer")
                continue
            out.steps.append(PlanStep.single(Action.open(), (), entry))
            note(k, entry, "open()")
        else:
            out.notes.append(
                f"entry {k}: {verb!r} is not in the action list ({', '.join(ACTIONS)}); left out"
            )
            note(k, entry, "left out: unknown action")
    if holding is not None and not holding.startswith("?") and placed is None:
        out.notes.append(f"{holding!r} is still held at the end; its pick is left out")
    return out
