"""The paper-style table, against a golden file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from longvil.bench.report import markdown_table, text_table
from longvil.cli import main
from tests.conftest import FIXTURES, write_json

GOLDEN = FIXTURES / "golden_main_table.md"


def test_markdown_table_matches_golden(tmp_path: Path, sample_task: dict[str, Any]) -> None:
    data = tmp_path / "data"
    for lvl, k in ((1, 0), (2, 1), (3, 2), (2, 3)):
        t = dict(sample_task, id=f"level{lvl}_{k}_blockmanipulation_5", level=str(lvl))
        t.pop("complex")
        write_json(data / f"level{lvl}" / t["id"] / f"{t['id']}.json", t)
    gt = tmp_path / "GroundTruth"
    rec = tmp_path / "GPT4o-recorded"
    recorded = json.loads((FIXTURES / "recorded_gpt4o_Result.json").read_text())
    for lvl, k in ((1, 0), (2, 1), (3, 2), (2, 3)):
        key = f"level{lvl}_{k}_blockmanipulation_5_clean"
        write_json(gt / key / "Result.json", {"code": sample_task["code"]})
        if k != 3:
            write_json(rec / key / "Result.json", recorded)
    md = tmp_path / "t.md"
    assert (
        main(
            [
                "eval",
                "--data",
                str(data),
                "--pred",
                str(gt),
                "--pred",
                str(rec),
                "--markdown",
                str(md),
            ]
        )
        == 0
    )
    assert md.read_text() == GOLDEN.read_text()


def test_text_table_has_same_cells() -> None:
    rows = [
        (
            "m",
            {
                "overall": {"EMA": 0.5, "FSA": 0.25, "SMS": 0.75},
                "by_level": {"1": {"EMA": 1.0, "FSA": 1.0, "SMS": 1.0}},
            },
        )
    ]
    text = text_table(rows)
    md = markdown_table(rows)
    for cell in ("0.5000", "0.2500", "0.7500", "1.0000", "Level 1", "Level 3", "Total"):
        assert cell in text and cell in md
    assert "–" in md  # levels without samples


def test_markdown_has_one_header_row() -> None:
    """Markdown renders the row after the separator as body: EMA/FSA/SMS must be in the header."""
    rows = [("m", {"overall": {"EMA": 0.5, "FSA": 0.25, "SMS": 0.75}, "by_level": {}})]
    lines = markdown_table(rows).splitlines()
    assert set(lines[1]) <= set("|:-")  # the separator is the second line
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    assert head[:4] == ["Method", "Level 1 EMA", "Level 1 FSA", "Level 1 SMS"]
    assert head[-1] == "Total SMS"
    body = [[c.strip() for c in ln.strip("|").split("|")] for ln in lines[2:]]
    assert [r[0] for r in body] == ["m"]  # no row of metric names among the methods
