"""`longvil report` over a prediction folder whose run.json or failure.json is hostile
(issue J item 10): the page is written and says the record is unreadable; no RecursionError."""

from __future__ import annotations

import shutil
from pathlib import Path

from longvil.cli import main
from tests.conftest import FIXTURES, SAMPLE_ID, SAMPLE_JSON


def test_a_deeply_nested_run_record_is_unreadable_not_a_crash(tmp_path: Path) -> None:
    data = tmp_path / "data" / "level2" / SAMPLE_ID
    data.mkdir(parents=True)
    shutil.copy(SAMPLE_JSON, data / f"{SAMPLE_ID}.json")
    pred = tmp_path / "pred"
    run = pred / f"{SAMPLE_ID}_clean"
    run.mkdir(parents=True)
    shutil.copy(FIXTURES / "recorded_gpt4o_Result.json", run / "Result.json")
    (pred / "run.json").write_text("[" * 5000 + "]" * 5000)
    failed = pred / f"{SAMPLE_ID}_complex"
    failed.mkdir()
    (failed / "failure.json").write_text('{"error": ' + "[" * 5000 + "]" * 5000 + "}")
    out = tmp_path / "report.html"
    assert main(["report", str(pred), "--data", str(tmp_path / "data"), "--out", str(out)]) == 0
    html = out.read_text(encoding="utf-8")
    assert "run.json unreadable" in html
    assert "unreadable failure record" in html
