"""``longvil report --latex F.tex [--with-paper]``: the paper's main table, parsed and compiled."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from longvil.bench.dataset import find_task_files
from longvil.bench.latex import escape, latex_document
from longvil.bench.paper import GROUPS, reference_rows
from longvil.cli import main
from tests.bench.latex_tables import Tabular, check_balanced, tabulars


def _run(tmp_path: Path) -> tuple[Path, Path]:
    """A synthetic benchmark (ground truth only) and a run: right on all but one task."""
    root = tmp_path / "bench"
    assert main(["synth", "--out", str(root), "--tasks", "6", "--seed", "5", "--no-render"]) == 0
    pred = tmp_path / "pred"
    for i, f in enumerate(find_task_files(root)):
        task = json.loads(f.read_text())
        code = task["code"] if i else task["code"][:3]  # the first: only its first action
        (pred / f"{task['id']}_clean").mkdir(parents=True)
        (pred / f"{task['id']}_clean" / "Result.json").write_text(
            json.dumps({"action_sequences": [], "code": code})
        )
    return root, pred


def _data_rows(table: Tabular) -> list[list[str]]:
    return [[c.text for c in r] for r in table.rows if len(r) == 13 and r[1].text[:1].isdigit()]


def test_report_latex_with_paper_on_a_synthetic_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root, pred = _run(tmp_path)
    tex = tmp_path / "table.tex"
    scores = tmp_path / "s.json"
    assert main(["eval", "--data", str(root), "--pred", str(pred), "--json", str(scores)]) == 0
    capsys.readouterr()
    args = ["report", str(pred), "--data", str(root), "--latex", str(tex), "--with-paper"]
    assert main([*args, "--name", "my_run & co"]) == 0
    printed = capsys.readouterr().out
    assert "with the paper's 8 published rows" in printed
    assert "published (LongVIL paper" in printed and "SeeDo-GPT4o" in printed
    text = tex.read_text()
    check_balanced(text)
    (table,) = tabulars(text)
    assert table.columns == 13
    groups = [c.text for c in table.rows[0]]
    assert groups == ["Method", "Level 1", "Level 2", "Level 3", "Total"]
    assert [c.text for c in table.rows[1]][1:] == ["EMA", "FSA", "SMS"] * 4
    rows = _data_rows(table)
    paper = reference_rows()
    assert [r[0] for r in rows] == [escape(p.name) for p in paper] + [r"my\_run \& co"]
    for row, ref in zip(rows, paper, strict=False):
        assert row[1:] == [v for g in GROUPS for v in ref.cells[g]], ref.name
    summary = json.loads(scores.read_text())["summary"]
    mine = [
        f"{summary['by_level'][g][m]:.4f}" if g in summary["by_level"] else "--"
        for g in ("1", "2", "3")
        for m in ("EMA", "FSA", "SMS")
    ]
    mine += [f"{summary['overall'][m]:.4f}" for m in ("EMA", "FSA", "SMS")]
    assert rows[-1][1:] == mine
    # best of each column in bold, over every row shown (ties all bold)
    cells = [r for r in table.rows if len(r) == 13 and r[1].text[:1].isdigit()]
    for j in range(1, 13):
        values = [float(r[j].text) for r in cells if r[j].text != "--"]
        for r in cells:
            if r[j].text != "--":
                assert r[j].bold == (float(r[j].text) == max(values)), (r[0].text, j)


def test_report_needs_an_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    root, pred = _run(tmp_path)
    assert main(["report", str(pred), "--data", str(root)]) == 2
    assert "--out FILE.html and/or --latex F.tex" in capsys.readouterr().err


def test_the_table_without_paper_rows_and_a_missing_level() -> None:
    summary = {
        "overall": {"EMA": 0.5, "FSA": 0.5, "SMS": 0.75},
        "by_level": {
            "1": {"EMA": 1.0, "FSA": 1.0, "SMS": 1.0},
            "2": {"EMA": 0.0, "FSA": 0.0, "SMS": 0.5},
        },
    }
    (table,) = tabulars(latex_document([("a", summary), ("b_%", summary)]))
    rows = _data_rows(table)
    assert rows[0] == ["a", "1.0000", "1.0000", "1.0000", "0.0000", "0.0000", "0.5000",
                       "--", "--", "--", "0.5000", "0.5000", "0.7500"]  # fmt: skip
    assert rows[1][0] == r"b\_\%"
    assert all(c.bold for c in table.rows[2][1:4])  # a tie: both rows bold
    with pytest.raises(ValueError):
        tabulars(latex_document([("a", summary)]).replace(r" \\", "", 3))


@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="pdflatex absent (texlive-latex-base)")
def test_the_table_compiles_with_pdflatex(tmp_path: Path) -> None:
    summary = {"overall": {"EMA": 0.25, "FSA": 0.3, "SMS": 0.5}, "by_level": {}}
    tex = tmp_path / "t.tex"
    tex.write_text(latex_document([("my_run & 50% {x}", summary)], reference_rows()))
    proc = subprocess.run(
        ["pdflatex", "-interaction=nonstopmode", "-halt-on-error", tex.name],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout[-2000:]
    assert (tmp_path / "t.pdf").stat().st_size > 1000
