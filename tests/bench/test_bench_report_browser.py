"""The benchmark report renders in a real headless browser: tables, the horizon plot, links."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from longvil.cli import main
from tests.browser import colourful_fraction, has_table_grid, needs_browser, render
from tests.conftest import FIXTURES, write_json


def make_runs(tmp_path: Path, sample_task: dict[str, Any]) -> tuple[Path, Path, Path]:
    data = tmp_path / "data"
    recorded = json.loads((FIXTURES / "recorded_gpt4o_Result.json").read_text())
    gt, rec = tmp_path / "GroundTruth", tmp_path / "GPT4o"
    for lvl in (1, 2, 3):
        t = dict(sample_task, id=f"level{lvl}_{lvl}_blockmanipulation_5", level=str(lvl))
        t.pop("complex")
        d = write_json(data / f"level{lvl}" / t["id"] / f"{t['id']}.json", t).parent
        (d / t["clean"]).write_bytes(b"")
        write_json(gt / f"{t['id']}_clean" / "Result.json", {"code": sample_task["code"]})
        write_json(rec / f"{t['id']}_clean" / "Result.json", recorded)
        (rec / f"{t['id']}_clean" / "report.html").write_text("<html><body>run</body></html>")
    return data, gt, rec


def test_report_html_content(tmp_path: Path, sample_task: dict[str, Any]) -> None:
    data, gt, rec = make_runs(tmp_path, sample_task)
    out = tmp_path / "site" / "report.html"
    assert main(["report", str(gt), str(rec), "--data", str(data), "--out", str(out)]) == 0
    html = out.read_text()
    assert html.count("<table>") >= 5 and "data:image/png;base64," in html
    assert 'href="../GPT4o/level1_1_blockmanipulation_5_clean/report.html"' in html
    assert "red cylinder" in html  # the worst samples show why they failed


@needs_browser
def test_report_renders_in_chromium(tmp_path: Path, sample_task: dict[str, Any]) -> None:
    data, gt, rec = make_runs(tmp_path, sample_task)
    out = tmp_path / "report.html"
    assert main(["report", str(gt), str(rec), "--data", str(data), "--out", str(out)]) == 0
    page = render(out)
    assert page.tables >= 5 and page.table_cells > 60
    assert page.images and all(i["complete"] and i["w"] > 300 and i["h"] > 100 for i in page.images)
    assert "Level 3" in page.text and "GroundTruth" in page.text and "0.8333" in page.text
    # Look at the screenshot: table borders are drawn and the plot's coloured lines are visible.
    assert has_table_grid(page.screenshot)
    assert colourful_fraction(page.screenshot) > 0.0005
