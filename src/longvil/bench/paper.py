"""The LongVIL paper's published results, as printed (``data/paper_table.json``).

Rows of its main table (GPTforRobots-GPT4o, SeeDo-GPT4o, Ours-Base/Reflection with Qwen and
GPT-4o) and of its ablation table (A–D), for ``longvil report --with-paper``.  Numbers are kept as
the paper prints them (``0.8050``, ``0.4867``) so a table shows them digit for digit; each is
checked against the paper's LaTeX source by a test.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from typing import Any

from pydantic import BaseModel

GROUPS = ("1", "2", "3", "total")
#: the paper's metrics, in the order of its cells
PAPER_METRICS = ("EMA", "FSA", "SMS")


class PaperRow(BaseModel):
    name: str
    cells: dict[str, list[str]]  # group → [EMA, FSA, SMS] as printed

    def value(self, group: str, metric: str) -> float:
        return float(self.cells[group][PAPER_METRICS.index(metric)])

    def summary(self) -> dict[str, Any]:
        """The row as an ``eval --json`` summary (by_level / overall), numbers as floats."""
        return {
            "by_level": {
                g: {m: self.value(g, m) for m in PAPER_METRICS} for g in GROUPS if g != "total"
            },
            "overall": {m: self.value("total", m) for m in PAPER_METRICS},
        }


class PaperTables(BaseModel):
    source: str
    metrics: list[str]
    groups: list[str]
    tables: dict[str, list[PaperRow]]


@cache
def paper_tables() -> PaperTables:
    text = (resources.files("longvil") / "data" / "paper_table.json").read_text(encoding="utf-8")
    return PaperTables.model_validate_json(text)


def reference_rows() -> list[PaperRow]:
    """What ``--with-paper`` puts beside a user's rows: the main table, then the ablations
    B and C (A and D are the main table's Ours-Base-GPT4o and Ours-Reflection-GPT4o)."""
    tables = paper_tables().tables
    ablations = [
        r.model_copy(update={"name": f"Ablation {r.name}"})
        for r in tables["ablation"]
        if r.name[:1] in ("B", "C")
    ]
    return list(tables["main_results"]) + ablations


def paper_text_table() -> str:
    """The published rows as a terminal table (the paper's 2- and 4-digit numbers, 4 digits)."""
    from longvil.bench.report import text_table

    rows = [(r.name, r.summary()) for r in reference_rows()]
    return "published (LongVIL paper, GPT-4o / Qwen-VL-Max, real videos):\n" + text_table(rows)
