"""Name resolution: which object of the scene's list a model-written mention means.

Every method that reads object names out of a model's reply — LongVIL's reply parser
(:mod:`longvil.agent.parse`), the GPT-4V and SeeDo baselines — resolves them here, the same way:
:func:`resolve_mention` maps ``"the green cuboid"``, ``"purple triangular prism"`` →
``purple triangularprism`` and a unique colour/shape match such as ``"the green block"`` →
``green cuboid``; a mention that matches nothing, or more than one object, resolves to ``None``
(never a guess) and the caller records :func:`unknown_object`'s problem.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from longvil.domain import CATALOG, ObjectKind, canonical_name, object_kind, resolve_object

_ARTICLES = {"the", "a", "an", "this", "that", "its"}
_GENERIC: dict[ObjectKind, set[str]] = {
    ObjectKind.BLOCK: {"block", "object", "item", "piece", "shape", "toy", "thing", "one"},
    ObjectKind.CONTAINER: {"container", "object", "item", "thing", "one"},
    ObjectKind.VEGETABLE: {"vegetable", "fruit", "object", "item", "thing", "one", "toy"},
    ObjectKind.DRAWER: {"drawer", "object", "cabinet", "one"},
}


def _words(text: str) -> list[str]:
    out = []
    for w in re.split(r"[^0-9a-z]+", text.lower()):
        if not w or w in _ARTICLES:
            continue
        if len(w) > 3 and w.endswith("s") and not w.endswith("ss"):
            w = w[:-1]
        out.append(w)
    return out


def _vocabulary(name: str) -> set[str]:
    words = set(_words(name))
    entry = CATALOG.get(canonical_name(name))
    if entry is not None:
        words.add(entry.color)
        words |= set(_words(entry.shape))
    return words


def resolve_mention(text: str, object_list: Sequence[str]) -> str | None:
    """A name of ``object_list`` for a mention, or ``None`` (never a guess).

    First :func:`longvil.domain.resolve_object` (spelling, spacing, articles, plurals); then a
    unique match by words: every word of the mention is one of the object's own words, its colour
    or shape words, or a generic noun for its kind (``block``, ``object``, ``container`` …), and at
    least one is not generic.  ``"the green block"`` → ``green cuboid`` when it is the only green
    object; ``"the blue block"`` with a ``blue box`` and a ``blue hexagonalprism`` → the prism
    (a box is not a block); ``"the red one"`` with two red objects → ``None``.
    """
    direct = resolve_object(text, object_list)
    if direct is not None:
        return direct
    words = _words(text)
    if not words or len(words) > 6:
        return None
    matches = []
    for name in object_list:
        vocab = _vocabulary(name)
        generic = _GENERIC[object_kind(name)]
        if all(w in vocab or w in generic for w in words) and any(w in vocab for w in words):
            # a generic noun of another kind rules the object out ("blue block" is not a box)
            matches.append(name)
    return matches[0] if len(matches) == 1 else None


def unknown_object(mention: str, object_list: Sequence[str]) -> str:
    """The problem recorded for a mention that names no object of the list."""
    return f"{mention!r} is not an object of this scene (objects: {', '.join(object_list)})"


def resolve_tail(text: str, object_list: Sequence[str]) -> str | None:
    """The object the longest tail of ``text``'s words names (``"above the blue box"`` → ``blue
    box``, ``"left of the red cylinder"`` → ``red cylinder``), or ``None``."""
    words = text.strip().strip("<>").split()
    for k in range(len(words)):
        found = resolve_mention(" ".join(words[k:]), object_list)
        if found is not None:
            return found
    return None


_ID_RE = re.compile(r"\(\s*id\s*[:#]?\s*\d+\s*\)|\bid\s*[:#]\s*\d+\b", re.I)


def clean_name(text: str) -> str:
    """A mention without ID annotations, quotes, markdown or trailing punctuation."""
    t = _ID_RE.sub(" ", text.replace("**", "").replace("`", ""))
    return " ".join(t.strip().strip("\"'“”").strip().rstrip(".;:,!").split())
