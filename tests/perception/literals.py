"""The numeric literals of a source file, for tests that keep tuned numbers out of the code.

Every tuned threshold of the vision backend lives in :class:`~longvil.perception.config.VisionConfig`;
a test lists the numbers written in a module's code with :func:`numeric_literals` and fails on
any outside an allowed set of arithmetic constants (zero, one, two, a half, minus one, the 8-bit
range).  ``True``/``False`` are not numbers here; a negative number counts as one literal
(``-1``, not ``1``).  A line that must keep another number (a format width, an array's shape
that is no threshold) says so with a trailing ``# literal: <why>`` comment and is skipped.

    from tests.perception.literals import numeric_literals
    assert numeric_literals(Path("src/longvil/perception/segment.py")) == []
"""

from __future__ import annotations

import ast
import io
import tokenize
from collections.abc import Iterable
from pathlib import Path

#: numbers that are arithmetic, not thresholds: zero, one, two, halves, minus one, 8-bit range
ARITHMETIC: frozenset[float] = frozenset({0, 1, 2, -1, 0.5, 255, 256})
#: the comment that exempts its line (followed by the reason)
PRAGMA = "# literal:"


def _exempt_lines(source: str) -> set[int]:
    lines: set[int] = set()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT and tok.string.startswith(PRAGMA):
            lines.add(tok.start[0])
    return lines


def _number(node: ast.AST) -> float | None:
    value = node.value if isinstance(node, ast.Constant) else None
    if isinstance(value, int | float) and not isinstance(value, bool):
        return value
    return None


def numeric_literals(path: Path, allowed: Iterable[float] = ARITHMETIC) -> list[tuple[int, float]]:
    """``(line, value)`` of every numeric literal in ``path``'s code that is not in ``allowed``
    (default :data:`ARITHMETIC`) and not on a line marked :data:`PRAGMA`."""
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source, filename=str(path))
    ok = frozenset(allowed)
    exempt = _exempt_lines(source)
    negated: set[int] = set()
    out: list[tuple[int, float]] = []
    for node in ast.walk(tree):
        value: float | None = None
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            inner = _number(node.operand)
            if inner is not None:
                negated.add(id(node.operand))
                value = -inner
        elif id(node) not in negated:
            value = _number(node)
        if value is None or value in ok:
            continue
        line = getattr(node, "lineno", 0)
        if line not in exempt:
            out.append((line, value))
    return sorted(out)


__all__ = ["ARITHMETIC", "PRAGMA", "numeric_literals"]
