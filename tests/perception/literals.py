"""Numeric literals in Python source that are not arithmetic: what a threshold written inline
looks like to ``ast`` (shared by the no-inline-thresholds tests of the perception modules)."""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

#: Numbers that are arithmetic, not tuning: zero, one, halves and doubles, 8-bit scaling (255)
#: and OpenCV's hue circle (180, and its half).
ARITHMETIC: frozenset[float] = frozenset({0, 1, 2, -1, 0.5, 255, 180, 90})
#: Calls whose numeric arguments are never thresholds: rounding digits of a record, array shapes.
_SHAPE_CALLS = frozenset({"round", "reshape", "range"})


@dataclass(frozen=True)
class Literal:
    path: str
    line: int
    value: float
    source: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.value!r} in {self.source.strip()!r}"


def _exempt_nodes(tree: ast.AST, guards: frozenset[str]) -> set[int]:
    """Ids of the constant nodes that are indices, shape or rounding arguments, or the value of
    a named numerical guard (``_EPS = 1e-6``)."""
    out: set[int] = set()
    for node in ast.walk(tree):
        parts: list[ast.AST] = []
        if isinstance(node, ast.Subscript):
            parts = [node.slice]
        elif isinstance(node, ast.Call):
            fn = node.func
            name = fn.id if isinstance(fn, ast.Name) else getattr(fn, "attr", "")
            if name in _SHAPE_CALLS:
                parts = [*node.args[1:]] if name == "round" else [*node.args]
        elif isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(t, ast.Name) and t.id in guards for t in targets):
                parts = [node.value] if node.value is not None else []
        for part in parts:
            out.update(id(n) for n in ast.walk(part))
    return out


def inline_numbers(path: Path, guards: frozenset[str] = frozenset()) -> list[Literal]:
    """Every int or float literal of ``path`` that is not :data:`ARITHMETIC`, an index, a shape
    or rounding argument, or the value of one of the named ``guards``."""
    text = path.read_text(encoding="utf-8")
    tree = ast.parse(text)
    lines = text.splitlines()
    exempt = _exempt_nodes(tree, guards)
    found = []
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Constant)
            and type(node.value) in (int, float)
            and id(node) not in exempt
            and node.value not in ARITHMETIC
        ):
            found.append(Literal(path.name, node.lineno, node.value, lines[node.lineno - 1]))
    return sorted(found, key=lambda x: x.line)
