"""The baselines' prompt files (package data under ``longvil/baselines/prompts/``).

A file is a conversation: each ``## system``, ``## user`` or ``## assistant`` line starts a
message, whose text runs to the next such line (anything before the first one is a comment).
``$name`` fields are filled with :class:`string.Template` (``$$`` is a literal dollar sign), so
the JSON of few-shot examples needs no escaping.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources
from string import Template
from typing import Literal

from longvil.errors import ConfigError

Speaker = Literal["system", "user", "assistant"]
_HEADS: dict[str, Speaker] = {"## system": "system", "## user": "user", "## assistant": "assistant"}


@dataclass(frozen=True)
class Turn:
    speaker: Speaker
    text: str


@cache
def _read(name: str) -> str:
    try:
        return (
            resources.files("longvil.baselines")
            .joinpath("prompts", name)
            .read_text(encoding="utf-8")
        )
    except (FileNotFoundError, OSError) as exc:
        raise ConfigError(f"prompt file {name} is missing from the package ({exc})") from None


def parse_turns(text: str, name: str = "<prompt>") -> list[Turn]:
    """The messages of a prompt file, in order (see the module docstring)."""
    turns: list[tuple[Speaker, list[str]]] = []
    for line in text.splitlines():
        head = _HEADS.get(line.strip().lower())
        if head is not None:
            turns.append((head, []))
        elif turns:
            turns[-1][1].append(line)
    out = [Turn(s, "\n".join(lines).strip()) for s, lines in turns]
    if not out or all(t.speaker != "user" for t in out):
        raise ConfigError(f"prompt file {name} needs at least one '## user' section")
    return out


def render_turns(name: str, **fields: object) -> list[Turn]:
    """The messages of prompt file ``name`` with its ``$fields`` filled in."""
    turns = parse_turns(_read(name), name)
    values = {k: str(v) for k, v in fields.items()}
    try:
        return [Turn(t.speaker, Template(t.text).substitute(values)) for t in turns]
    except (KeyError, ValueError) as exc:
        raise ConfigError(f"prompt {name}: cannot fill {exc}") from None
