"""Report tables: pure functions of evaluation summaries.

The main table is shaped like the paper's (column groups Level 1 / Level 2 / Level 3 / Total, each
EMA, FSA, SMS — and any other metric the summaries hold, :func:`metric_columns`; one row per
method).  :func:`markdown_table` and :func:`text_table` render the same
cells from ``(name, summary)`` pairs, where ``summary`` is the ``summary`` object of ``eval --json``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from longvil.bench.scorers import summary_columns

PAPER_LEVELS = ("1", "2", "3")

Row = tuple[str, Mapping[str, Any]]


def _levels(rows: Sequence[Row]) -> list[str]:
    extra = {lvl for _, summary in rows for lvl in summary.get("by_level", {})}
    return list(PAPER_LEVELS) + sorted(extra - set(PAPER_LEVELS), key=int)


#: the columns of a table of no summary at all
DEFAULT_COLUMNS = ("EMA", "FSA", "SMS")


def metric_columns(rows: Sequence[Row]) -> list[str]:
    """The metric columns of ``rows``: every metric their summaries hold, in the registered
    column order (:func:`~longvil.bench.scorers.summary_columns`)."""
    return summary_columns(summary for _, summary in rows) or list(DEFAULT_COLUMNS)


def _fmt(value: Any, digits: int) -> str:
    return "–" if value is None else f"{float(value):.{digits}f}"


def table_cells(rows: Sequence[Row], digits: int = 4) -> tuple[list[str], list[list[str]]]:
    """Group names (``Level 1`` … ``Total``) and, per row, the method name and its cells."""
    levels = _levels(rows)
    metrics = metric_columns(rows)
    groups = [f"Level {lvl}" for lvl in levels] + ["Total"]
    body: list[list[str]] = []
    for name, summary in rows:
        cells = [name]
        for lvl in levels:
            group = summary.get("by_level", {}).get(lvl, {})
            cells += [_fmt(group.get(m), digits) for m in metrics]
        cells += [_fmt(summary.get("overall", {}).get(m), digits) for m in metrics]
        body.append(cells)
    return groups, body


def markdown_table(rows: Sequence[Row], digits: int = 4) -> str:
    """The paper's main table in Markdown.

    Markdown tables have one header row, so it names both levels of the paper's header:
    ``Level 1 EMA``, ``Level 1 FSA`` … ``Total SMS`` (a second row of EMA/FSA/SMS would be
    rendered as the first row of the body)."""
    groups, body = table_cells(rows, digits)
    head = ["Method"] + [f"{g} {m}" for g in groups for m in metric_columns(rows)]
    lines = [
        "| " + " | ".join(head) + " |",
        "|" + "|".join([":---"] + [":---:"] * (len(head) - 1)) + "|",
    ]
    lines += ["| " + " | ".join(r) + " |" for r in body]
    return "\n".join(lines) + "\n"


def text_table(rows: Sequence[Row], digits: int = 4) -> str:
    """The same table for a terminal, aligned with spaces."""
    groups, body = table_cells(rows, digits)
    metrics = metric_columns(rows)
    width = max(6, digits + 2)
    name_w = max([len("Method")] + [len(r[0]) for r in body])
    group_w = len(metrics) * (width + 1) - 1
    line1 = " " * name_w + "  " + " ".join(g.center(group_w) for g in groups)
    line2 = "Method".ljust(name_w) + "  " + " ".join(m.rjust(width) for m in metrics * len(groups))
    rule = "-" * len(line2)
    out = [line1.rstrip(), line2, rule]
    for r in body:
        out.append(r[0].ljust(name_w) + "  " + " ".join(c.rjust(width) for c in r[1:]))
    return "\n".join(out) + "\n"


def counts_line(counts: Mapping[str, int], mode: str) -> str:
    parts = [f"{n} {status}" for status, n in sorted(counts.items())]
    note = ""
    if mode == "official" and (counts.get("undefined_upstream") or counts.get("missing")):
        note = " (undefined_upstream and missing samples are left out of the averages, as upstream does)"
    if counts.get("no_video"):
        note += (
            "; no_video: samples whose video is absent and that have no prediction are not scored"
        )
    return "samples: " + ", ".join(parts) + note
