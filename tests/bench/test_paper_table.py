"""``data/paper_table.json`` against the paper's LaTeX source, number by number."""

from __future__ import annotations

import re

import pytest

from longvil.bench.paper import GROUPS, paper_tables, reference_rows
from tests.bench.latex_tables import table_with_label
from tests.conftest import SHARED

PAPER = SHARED / "design" / "longvil_paper.tex"

pytestmark = pytest.mark.skipif(not PAPER.is_file(), reason="../shared paper source absent")


def _paper_rows(label: str) -> dict[str, list[str]]:
    """The data rows of a paper table: name → its 12 numbers as printed (bold stripped)."""
    table = table_with_label(PAPER.read_text(encoding="utf-8"), label)
    rows: dict[str, list[str]] = {}
    for row in table.rows:
        cells = [c.text for c in row]
        if re.fullmatch(r"\d\.\d+", cells[-1]):
            rows[cells[0]] = cells[1:]
    return rows


def test_every_main_table_number_is_the_papers() -> None:
    printed = _paper_rows("tab:main_results")
    ours = {
        r.name: [v for g in GROUPS for v in r.cells[g]]
        for r in paper_tables().tables["main_results"]
    }
    assert ours == printed
    assert len(printed) == 6 and "GPTforRobots-GPT4o" in printed and "SeeDo-GPT4o" in printed


def test_every_ablation_number_is_the_papers() -> None:
    printed = {name[0]: cells for name, cells in _paper_rows("tab:ablation").items()}
    ours = {
        r.name[0]: [v for g in GROUPS for v in r.cells[g]]
        for r in paper_tables().tables["ablation"]
    }
    assert ours == printed and sorted(printed) == ["A", "B", "C", "D"]


def test_the_ablations_a_and_d_are_the_main_tables_gpt4o_rows() -> None:
    main = {r.name: r.cells for r in paper_tables().tables["main_results"]}
    abl = {r.name[0]: r.cells for r in paper_tables().tables["ablation"]}
    assert abl["A"] == main["Ours-Base-GPT4o"] and abl["D"] == main["Ours-Reflection-GPT4o"]


def test_reference_rows_and_their_summaries() -> None:
    rows = reference_rows()
    names = [r.name for r in rows]
    assert names[:2] == ["GPTforRobots-GPT4o", "SeeDo-GPT4o"]
    assert [n for n in names if n.startswith("Ablation")] == [
        "Ablation B (+Keyframe Completion)",
        "Ablation C (+R_plan, Plan Reflection)",
    ]
    best = next(r for r in rows if r.name == "Ours-Reflection-GPT4o").summary()
    assert best["overall"] == {"EMA": 0.4867, "FSA": 0.49, "SMS": 0.6611}
    assert best["by_level"]["3"] == {"EMA": 0.25, "FSA": 0.26, "SMS": 0.4649}
