"""Reading SeeDo's free-text answers: ``Objects: a, b``, ``Object Picked: x``,
``Reference Object: y``, ``Drop x to the left of the y``.  Names are resolved against the object
list by :func:`longvil.names.resolve_mention`; a name that matches none is never guessed."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from longvil.domain import Relation, find_relation_phrase
from longvil.names import clean_name as clean_name
from longvil.names import resolve_mention


def labelled_value(text: str, label: str) -> str | None:
    """The text after ``label:`` (``Object Picked: red block`` → ``red block``), else ``None``."""
    m = re.search(rf"{re.escape(label)}\s*[:：]\s*(.+)", text, re.I)
    if m is None:
        return None
    value = clean_name(m.group(1).splitlines()[0])
    return value or None


def object_list_reply(text: str) -> tuple[int | None, list[str]]:
    """``Number: 3`` / ``Objects: a, b, c`` → (3, [a, b, c])."""
    num = re.search(r"number\s*[:：]\s*(\d+)", text, re.I)
    found = labelled_value(text, "Objects")
    names = [clean_name(n) for n in re.split(r",|;|\band\b", found)] if found else []
    return (int(num.group(1)) if num else None), [n for n in names if n]


def is_manipulating(text: str) -> bool:
    """The relevance answer: ``Hand is manipulating an object`` (the negative form does not
    contain that phrase)."""
    return "hand is manipulating an object" in " ".join(text.lower().split())


@dataclass(frozen=True)
class DropReply:
    obj: str | None  # the dropped object, resolved (None when the answer names none of the list)
    relation: Relation | None
    reference: str | None
    obj_text: str = ""
    reference_text: str = ""
    problems: tuple[str, ...] = ()


_DROP_VERB_RE = re.compile(r"^\W*(?:drop|dropped|place|placed|put|move|moved|set)\s+", re.I)


def drop_reply(text: str, objects: Sequence[str]) -> DropReply:
    """``Drop <object> <relation> <reference>``: one of the six relations (``in`` → into,
    ``on top of`` → top, ``at the back of`` → behind, ...)."""
    line = next((ln for ln in text.splitlines() if _DROP_VERB_RE.match(ln)), None)
    if line is None:
        line = next((ln for ln in text.splitlines() if ln.strip()), "")
    body = _DROP_VERB_RE.sub("", clean_name(line), count=1)
    found = find_relation_phrase(body)
    if found is None:
        return DropReply(None, None, None, problems=(f"no relation in {text.strip()[:120]!r}",))
    rel, start, end = found
    obj_text = clean_name(body[:start])
    ref_text = clean_name(re.sub(r"^(?:the\s+)?(?:top|inside)\s+of\s+", "", body[end:], flags=re.I))
    obj = resolve_mention(obj_text, objects) if obj_text else None
    ref = resolve_mention(ref_text, objects) if ref_text else None
    problems = []
    if obj_text and obj is None:
        problems.append(f"{obj_text!r} is not an object of this scene")
    if ref is None:
        problems.append(f"{ref_text or '(nothing)'!r} is not an object of this scene")
    return DropReply(obj, rel, ref, obj_text, ref_text, tuple(problems))
