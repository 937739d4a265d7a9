"""A small structural reader of LaTeX ``tabular`` environments (no LaTeX needed).

Enough for the paper's tables and for longvil's: comments dropped, rows split at ``\\\\``, cells at
``&``, rule commands (``\\hline``, ``\\toprule``, ``\\cmidrule(lr){2-4}``, ``\\cline{..}``) skipped,
``\\multicolumn{n}{..}{x}`` counted as ``n`` columns, ``\\textbf{x}`` read as a bold ``x``.  It
raises ``ValueError`` on what would not compile: unbalanced braces, a ``\\begin`` without its
``\\end``, a row whose columns do not add up to the column specification.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_RULES = re.compile(
    r"\\(?:hline|toprule|midrule|bottomrule|cmidrule(?:\([a-z]*\))?\{[^}]*\}|cline\{[^}]*\})"
)


@dataclass
class Cell:
    text: str
    bold: bool
    span: int = 1


@dataclass
class Tabular:
    spec: str
    rows: list[list[Cell]]

    @property
    def columns(self) -> int:
        return len(re.findall(r"[lcr]", re.sub(r"@\{[^}]*\}|\{[^}]*\}", "", self.spec)))


def strip_comments(text: str) -> str:
    return re.sub(r"(?<!\\)%.*", "", text)


def check_balanced(text: str) -> None:
    depth = 0
    for i, ch in enumerate(text):
        if ch in "{}" and i and text[i - 1] == "\\":
            continue
        depth += {"{": 1, "}": -1}.get(ch, 0)
        if depth < 0:
            raise ValueError(f"unbalanced '}}' at offset {i}")
    if depth:
        raise ValueError(f"{depth} unclosed '{{'")
    begins = re.findall(r"\\begin\{(\w+\*?)\}", text)
    ends = re.findall(r"\\end\{(\w+\*?)\}", text)
    if sorted(begins) != sorted(ends):
        raise ValueError(f"environments do not match: begin {begins}, end {ends}")


def _group(text: str, start: int) -> tuple[str, int]:
    """The brace group opening at ``start`` and the offset after it."""
    assert text[start] == "{", text[start:]
    depth = 0
    for i in range(start, len(text)):
        if text[i] == "{" and (i == 0 or text[i - 1] != "\\"):
            depth += 1
        elif text[i] == "}" and text[i - 1] != "\\":
            depth -= 1
            if depth == 0:
                return text[start + 1 : i], i + 1
    raise ValueError("unclosed group")


def _split(text: str, sep: str) -> list[str]:
    """Split at ``sep`` outside braces (``\\&`` is a literal ampersand)."""
    out, depth, cur, i = [], 0, [], 0
    while i < len(text):
        if text.startswith(sep, i) and depth == 0 and (i == 0 or text[i - 1] != "\\"):
            out.append("".join(cur))
            cur = []
            i += len(sep)
            continue
        ch = text[i]
        if ch == "{" and (i == 0 or text[i - 1] != "\\"):
            depth += 1
        elif ch == "}" and text[i - 1] != "\\":
            depth -= 1
        cur.append(ch)
        i += 1
    out.append("".join(cur))
    return out


def _cell(raw: str) -> Cell:
    text = " ".join(raw.split())
    span = 1
    m = re.match(r"\\multicolumn\{(\d+)\}\{[^}]*\}", text)
    if m:
        span = int(m.group(1))
        text, _ = _group(text, m.end())
    m = re.match(r"\\multirow\{[^}]*\}\{[^}]*\}", text)
    if m:
        text, _ = _group(text, m.end())
    bold = False
    for cmd in ("textbf", "textit"):
        if text.startswith(f"\\{cmd}{{"):
            inner, end = _group(text, len(cmd) + 1)
            if end == len(text):
                bold = bold or cmd == "textbf"
                text = inner
    return Cell(text.strip(), bold, span)


def tabulars(text: str) -> list[Tabular]:
    """Every ``tabular`` in ``text``, parsed; ``ValueError`` for a malformed one."""
    text = strip_comments(text)
    out: list[Tabular] = []
    for m in re.finditer(r"\\begin\{tabular\}", text):
        spec, body_start = _group(text, m.end())
        end = text.find(r"\end{tabular}", body_start)
        if end < 0:
            raise ValueError("tabular without \\end{tabular}")
        body = text[body_start:end]
        check_balanced(body)
        table = Tabular(spec, [])
        for raw_row in _split(body, r"\\"):
            row_text = _RULES.sub(" ", raw_row).strip()
            if not row_text:
                continue
            cells = [_cell(c) for c in _split(row_text, "&")]
            width = sum(c.span for c in cells)
            if width != table.columns:
                raise ValueError(f"a row of {width} columns in a {table.columns}-column tabular")
            table.rows.append(cells)
        out.append(table)
    return out


def table_with_label(text: str, label: str) -> Tabular:
    """The tabular of the table environment carrying ``\\label{label}``."""
    text = strip_comments(text)
    at = text.index(f"\\label{{{label}}}")
    start = text.rfind(r"\begin{table", 0, at)
    return tabulars(text[start:at])[-1]
