"""Prompt files (package data under ``longvil/agent/prompts/``) and their rendering.

Each role's file has a ``## system`` and a ``## user`` section; ``{name}`` fields are filled with
:meth:`str.format` (literal braces are doubled).  ``_rules.md`` — viewpoint, the six relations and
the single dominant choice, reference-object criteria, names — is shared by the visual roles as
``{rules}``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

from longvil.errors import ConfigError

PROMPT_FILES = {
    "GetPlan": "get_plan.md",
    "TemporalVerify": "temporal_verify.md",
    "SpatialVerify": "spatial_verify.md",
    "CorrectPlan": "correct_plan.md",
    "GenerateCode": "generate_code.md",
    "CodeVerify": "code_verify.md",
    "CorrectCode": "correct_code.md",
}


@dataclass(frozen=True)
class Prompt:
    system: str
    user: str


@cache
def _read(name: str) -> str:
    try:
        return (
            resources.files("longvil.agent").joinpath("prompts", name).read_text(encoding="utf-8")
        )
    except (FileNotFoundError, OSError) as exc:
        raise ConfigError(f"prompt file {name} is missing from the package ({exc})") from None


def _sections(text: str, name: str) -> tuple[str, str]:
    system: list[str] = []
    user: list[str] = []
    current: list[str] | None = None
    for line in text.splitlines():
        head = line.strip().lower()
        if head == "## system":
            current = system
        elif head == "## user":
            current = user
        elif current is not None:
            current.append(line)
    if not system or not user:
        raise ConfigError(f"prompt file {name} needs '## system' and '## user' sections")
    return "\n".join(system).strip(), "\n".join(user).strip()


def render(role: str, objects: list[str] | tuple[str, ...], **fields: Any) -> Prompt:
    """The system and user text of ``role``'s prompt with ``fields`` filled in."""
    if role not in PROMPT_FILES:
        raise ConfigError(f"no prompt for role {role!r}")
    names = ", ".join(f"'{o}'" for o in objects)
    rules = _read("_rules.md").format(objects=names).strip()
    system, user = _sections(_read(PROMPT_FILES[role]), PROMPT_FILES[role])
    values = {"rules": rules, "objects": names, **fields}
    try:
        return Prompt(system.format(**values), user.format(**values))
    except (KeyError, IndexError, ValueError) as exc:
        raise ConfigError(f"prompt {PROMPT_FILES[role]}: cannot fill {exc}") from None
