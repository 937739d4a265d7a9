"""The benchmark report renders in a real headless browser: tables, the horizon plot, links."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from longvil.cli import main
from tests.browser import colourful_fraction, has_table_grid, image_region, needs_browser, render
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


def make_varied_runs(tmp_path: Path, sample_task: dict[str, Any]) -> tuple[Path, list[Path]]:
    """Three level-2 tasks of one horizon; two methods with equal scores (GroundTruth and a copy)
    and one whose double-quoted names the published evaluate.py cannot read (official mode drops
    it: undefined_upstream)."""
    data = tmp_path / "data"
    gt, copy, quoted = tmp_path / "GroundTruth", tmp_path / "Copy", tmp_path / "Quoted"
    for k in (1, 2, 3):
        t = dict(sample_task, id=f"level2_{k}_blockmanipulation_5")
        t.pop("complex")
        d = write_json(data / "level2" / t["id"] / f"{t['id']}.json", t).parent
        (d / t["clean"]).write_bytes(b"")
        for pred in (gt, copy):
            write_json(pred / f"{t['id']}_clean" / "Result.json", {"code": sample_task["code"]})
        code = [b.replace("'", '"') for b in sample_task["code"]] if k == 1 else sample_task["code"]
        write_json(quoted / f"{t['id']}_clean" / "Result.json", {"code": code})
    write_json(
        gt / "run.json",
        {
            "config": {
                "method": "longvil",
                "pipeline": {
                    "backend": "vision",
                    "ablation": "D",
                    "codegen": "compiler",
                    "vlm": {"model": None},
                },
            },
            "versions": {"longvil": "0.1.0", "python": "3.11.7"},
            "git_revision": "0123abcd",
            "command": ["longvil", "bench", "run"],
        },
    )
    return data, [gt, copy, quoted]


def test_official_table_shows_n_and_what_was_left_out(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    data, preds = make_varied_runs(tmp_path, sample_task)
    out = tmp_path / "report.html"
    assert main(["report", *map(str, preds), "--data", str(data), "--out", str(out)]) == 0
    html = out.read_text()
    official = html.split("<h2>Official metrics", 1)[1].split("<h2>", 1)[0]
    assert "<th>n</th>" in official
    assert "<td>2</td>" in official  # Quoted's official means average 2 of its 3 samples
    assert "1 sample(s) left out" in official and "undefined_upstream" in official
    assert "level2_1_blockmanipulation_5_clean" in official  # which one, and why
    strict = html.split("<h2>Strict metrics", 1)[1].split("<h2>", 1)[0]
    assert "<td>3</td>" in strict and "Every sample is in the strict averages" in strict


def test_horizon_plot_integer_ticks_lone_point_and_coinciding_lines(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    from longvil.bench.bench_report import build_methods, horizon_figure
    from longvil.bench.dataset import load_benchmark

    data, preds = make_varied_runs(tmp_path, sample_task)
    methods = build_methods(load_benchmark(data), [(p.name, p) for p in preds[:2]])
    fig = horizon_figure(methods)
    for ax in fig.axes:
        ticks = [float(t) for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
        assert ticks == [6.0]  # the one horizon present, as an integer
        gt, copy = ax.get_lines()[:2]
        assert list(gt.get_ydata()) == list(copy.get_ydata())  # equal scores ...
        assert gt.get_xdata()[0] != copy.get_xdata()[0]  # ... drawn side by side
        assert gt.get_marker() != copy.get_marker()
        assert gt.get_markersize() >= 9  # a lone point is drawn as a point, large
        assert any(t.get_text() == "1.00" for t in ax.texts)  # with its value
    assert "one horizon, n=3" in fig.axes[1].get_legend().get_texts()[0].get_text()


def test_run_record_is_a_settings_table_with_the_json_folded(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    from longvil.bench.bench_report import run_record

    _, preds = make_varied_runs(tmp_path, sample_task)
    html = run_record(preds[0])
    for setting in ("<td class=\"l\">method</td><td class=\"l\">longvil</td>",
                    "<td class=\"l\">backend</td><td class=\"l\">vision</td>",
                    "<td class=\"l\">ablation</td><td class=\"l\">D</td>",
                    "<td class=\"l\">codegen</td><td class=\"l\">compiler</td>",
                    "<td class=\"l\">revision</td><td class=\"l\">0123abcd</td>"):  # fmt: skip
        assert setting in html
    assert "longvil 0.1.0, python 3.11.7" in html
    table, folded = html.split("<details>", 1)
    assert "&quot;pipeline&quot;" not in table and "&quot;pipeline&quot;" in folded


@needs_browser
def test_report_items_in_chromium(tmp_path: Path, sample_task: dict[str, Any]) -> None:
    data, preds = make_varied_runs(tmp_path, sample_task)
    out = tmp_path / "report.html"
    assert main(["report", *map(str, preds), "--data", str(data), "--out", str(out)]) == 0
    page = render(out, height=4200)
    assert "left out of these averages" in page.text and "undefined_upstream" in page.text
    assert "run.json in full" in page.text  # the folded record's summary line ...
    assert '"pipeline"' not in page.text  # ... and its JSON hidden until opened
    assert "revision" in page.text and "0123abcd" in page.text
    plot = image_region(page, 0)
    assert plot.size > 0 and colourful_fraction(plot) > 0.002  # the markers are drawn
