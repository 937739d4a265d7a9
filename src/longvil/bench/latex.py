"""The paper's main table in LaTeX: Level 1 / 2 / 3 / Total × EMA, FSA, SMS (and any other metric
the summaries hold, as :func:`~longvil.bench.report.metric_columns` finds them), one row per method.

A pure function of ``(name, summary)`` rows (``summary`` as in ``eval --json``) and, optionally,
the paper's published rows (:mod:`longvil.bench.paper`), printed above the user's as the paper
prints them.  The best value of each column, over every row shown, is bold (ties all bold).
The output is a complete document that compiles with plain ``pdflatex`` (LaTeX kernel and
``graphicx`` only: no booktabs or multirow needed); the ``tabular`` between the ``% longvil
table`` markers can be pasted into a paper as is.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from longvil.bench.paper import GROUPS, PAPER_METRICS, PaperRow
from longvil.bench.report import metric_columns

Row = tuple[str, Mapping[str, Any]]

_ESCAPES = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
}


def escape(text: str) -> str:
    """``text`` as literal LaTeX (a run or method name may hold ``_``, ``&``, ``%``...)."""
    return "".join(_ESCAPES.get(c, c) for c in text)


@dataclass(frozen=True)
class _Line:
    name: str
    texts: list[str]  # groups × metrics printed cells ('--' where there is no value)
    values: list[float | None]


def _user_line(name: str, summary: Mapping[str, Any], metrics: Sequence[str], digits: int) -> _Line:
    texts: list[str] = []
    values: list[float | None] = []
    for g in GROUPS:
        group = (
            summary.get("overall", {}) if g == "total" else summary.get("by_level", {}).get(g, {})
        )
        for m in metrics:
            v = group.get(m)
            if v is None:
                texts.append("--")
                values.append(None)
            else:
                texts.append(f"{float(v):.{digits}f}")
                values.append(round(float(v), digits))
    return _Line(name, texts, values)


def _paper_line(row: PaperRow, metrics: Sequence[str]) -> _Line:
    """A published row; ``--`` under a metric the paper does not report."""
    texts: list[str] = []
    values: list[float | None] = []
    for g in GROUPS:
        for m in metrics:
            if m in PAPER_METRICS:
                text = row.cells[g][PAPER_METRICS.index(m)]
                texts.append(text)
                values.append(float(text))
            else:
                texts.append("--")
                values.append(None)
    return _Line(row.name, texts, values)


def _best(lines: Sequence[_Line], width: int) -> list[float | None]:
    best: list[float | None] = []
    for j in range(width):
        vals = [ln.values[j] for ln in lines if ln.values[j] is not None]
        best.append(max(v for v in vals if v is not None) if vals else None)
    return best


def _render(line: _Line, best: Sequence[float | None]) -> str:
    cells = [escape(line.name)]
    for text, v, b in zip(line.texts, line.values, best, strict=True):
        cells.append(rf"\textbf{{{text}}}" if v is not None and v == b else text)
    return " & ".join(cells) + r" \\"


def latex_tabular(rows: Sequence[Row], paper: Sequence[PaperRow] = (), digits: int = 4) -> str:
    """The ``tabular`` alone: a group header, the metric header, the paper's rows, the user's."""
    metrics = metric_columns(rows)
    k = len(metrics)
    mine = [_user_line(n, s, metrics, digits) for n, s in rows]
    theirs = [_paper_line(r, metrics) for r in paper]
    best = _best(mine + theirs, len(GROUPS) * k)
    ncols = 1 + len(GROUPS) * k
    groups = " & ".join(
        rf"\multicolumn{{{k}}}{{c}}{{\textbf{{{'Total' if g == 'total' else 'Level ' + g}}}}}"
        for g in GROUPS
    )
    clines = " ".join(rf"\cline{{{2 + k * i}-{1 + k * (i + 1)}}}" for i in range(len(GROUPS)))
    out = [
        r"\begin{tabular}{l" + "c" * k * len(GROUPS) + "}",
        r"\hline",
        rf"\textbf{{Method}} & {groups} \\",
        clines,
        " & " + " & ".join(list(metrics) * len(GROUPS)) + r" \\",
        r"\hline",
    ]
    if theirs:
        out.append(rf"\multicolumn{{{ncols}}}{{l}}{{\textit{{Published (LongVIL paper)}}}} \\")
        out += [_render(ln, best) for ln in theirs]
        out.append(r"\hline")
        if mine:
            out.append(rf"\multicolumn{{{ncols}}}{{l}}{{\textit{{This evaluation}}}} \\")
    out += [_render(ln, best) for ln in mine]
    out += [r"\hline", r"\end{tabular}"]
    return "\n".join(out) + "\n"


def latex_document(
    rows: Sequence[Row],
    paper: Sequence[PaperRow] = (),
    digits: int = 4,
    caption: str = "Results on LongVILBench across three task levels.",
) -> str:
    """A complete document holding the table (compiles with ``pdflatex F.tex``)."""
    note = " Best results are in bold." if rows or paper else ""
    if paper:
        note += " Published rows as printed in the LongVIL paper."
    return "\n".join(
        [
            r"\documentclass{article}",
            r"\usepackage{graphicx}",
            r"\begin{document}",
            r"\begin{table}[t]",
            r"\centering",
            r"\small",
            r"\resizebox{\textwidth}{!}{%",
            "% longvil table: begin",
            latex_tabular(rows, paper, digits).rstrip("\n"),
            "% longvil table: end",
            "}",
            rf"\caption{{{escape(caption)}{escape(note)}}}",
            r"\label{tab:longvilbench}",
            r"\end{table}",
            r"\end{document}",
            "",
        ]
    )


def write_latex_report(path: Path, rows: Sequence[Row], with_paper: bool) -> str:
    """Write :func:`latex_document` to ``path`` (published by rename); the line to print."""
    from longvil.bench.paper import reference_rows
    from longvil.io_utils import atomic_write_text

    paper = reference_rows() if with_paper else []
    atomic_write_text(path, latex_document(rows, paper))
    extra = f" with the paper's {len(paper)} published rows" if paper else ""
    return f"wrote {path} ({len(rows)} row(s){extra}; compile with: pdflatex {path.name})"
