"""Metrics as registered scorers: a scorer registered in-process is a column of ``eval``'s and
``report``'s tables and JSON; execution success reads ``execution.json``; the registry refuses
what is not a scorer."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from longvil.bench.scorers import METRICS, ScoreContext, Scorer, scorers_for
from longvil.cli import main
from longvil.errors import ConfigError
from tests.conftest import write_json


def _code_length(task: Any, ctx: ScoreContext) -> float | None:
    """A toy but real metric: 1.0 when the prediction has as many code blocks as the truth."""
    if ctx.pred_path is None:
        return 0.0
    pred = json.loads(ctx.pred_path.read_text())
    return float(len(pred["code"]) == len(task.code))


@pytest.fixture
def blocks_metric() -> Iterator[str]:
    METRICS.register(
        "blocks", Scorer("BLK", ("strict",), _code_length, "same number of code blocks")
    )
    try:
        yield "BLK"
    finally:
        METRICS.unregister("blocks")


def _tree(root: Path, sample_task: dict[str, Any], pred_code: list[str]) -> tuple[Path, Path]:
    data, pred = root / "data", root / "pred"
    sid = sample_task["id"]
    write_json(data / "level2" / sid / f"{sid}.json", sample_task)
    write_json(pred / f"{sid}_clean" / "Result.json", {"action_sequences": [], "code": pred_code})
    return data, pred


def test_a_registered_metric_is_a_column_of_eval_and_report(
    tmp_path: Path,
    sample_task: dict[str, Any],
    blocks_metric: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    data, pred = _tree(tmp_path, sample_task, sample_task["code"])
    out = tmp_path / "scores.json"
    md = tmp_path / "t.md"
    argv = ["eval", "--data", str(data), "--pred", str(pred), "--condition", "clean",
            "--json", str(out), "--markdown", str(md)]  # fmt: skip
    assert main(argv) == 0
    table = capsys.readouterr().out
    assert " BLK" in table.splitlines()[2], table  # the metric header row
    scores = json.loads(out.read_text())
    assert scores["summary"]["overall"] == {"EMA": 1.0, "FSA": 1.0, "SMS": 1.0, "BLK": 1.0, "n": 1}
    assert list(scores["samples"][0])[4:8] == ["EMA", "SMS", "FSA", "BLK"]
    assert scores["samples"][0]["BLK"] == 1.0
    assert "Total BLK" in md.read_text()
    # strict only: the official tables do not have it
    assert main([*argv[:-4], "--mode", "official", "--json", str(out)]) == 0
    assert "BLK" not in json.loads(out.read_text())["summary"]["overall"]
    capsys.readouterr()
    # the HTML report and the LaTeX table too
    html, tex = tmp_path / "r.html", tmp_path / "r.tex"
    argv = ["report", str(pred), "--data", str(data), "--out", str(html), "--latex", str(tex)]
    assert main(argv) == 0
    assert "BLK" in capsys.readouterr().out
    assert ">BLK<" in html.read_text()
    assert "BLK" in tex.read_text()


def test_without_the_metric_the_columns_are_the_three(
    tmp_path: Path, sample_task: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    data, pred = _tree(tmp_path, sample_task, sample_task["code"][:3])
    out = tmp_path / "s.json"
    assert main(["eval", "--data", str(data), "--pred", str(pred), "--json", str(out)]) == 0
    assert list(json.loads(out.read_text())["summary"]["overall"]) == ["EMA", "FSA", "SMS", "n"]
    assert "ES" not in capsys.readouterr().out  # not executed: no execution-success column


@pytest.mark.parametrize(
    "record,expected",
    [
        ({"ok": True, "goal": {"reached": True, "differences": []}}, 1.0),
        ({"ok": True, "goal": {"reached": False, "differences": ["x"]}}, 0.0),
        ({"ok": False, "goal": {"reached": False, "differences": []}}, 0.0),
        ({"ok": True, "goal": {"reached": None, "reason": "no ground truth"}}, 0.0),
        (None, None),
    ],
)
def test_execution_success_reads_execution_json(
    tmp_path: Path, sample_task: dict[str, Any], record: dict[str, Any] | None, expected: Any
) -> None:
    data, pred = _tree(tmp_path, sample_task, sample_task["code"])
    folder = pred / f"{sample_task['id']}_clean"
    if record is not None:
        write_json(folder / "execution.json", record)
    out = tmp_path / "s.json"
    assert main(["eval", "--data", str(data), "--pred", str(pred), "--json", str(out)]) == 0
    got = json.loads(out.read_text())
    assert got["samples"][0].get("ES") == expected
    assert ("ES" in got["summary"]["overall"]) is (expected is not None)
    if expected is not None:
        assert got["summary"]["overall"]["ES"] == expected


def test_an_unreadable_execution_json_is_not_scored(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    data, pred = _tree(tmp_path, sample_task, sample_task["code"])
    (pred / f"{sample_task['id']}_clean" / "execution.json").write_text("{not json")
    out = tmp_path / "s.json"
    assert main(["eval", "--data", str(data), "--pred", str(pred), "--json", str(out)]) == 0
    assert "ES" not in json.loads(out.read_text())["samples"][0]


def test_the_registry_refuses_what_is_not_a_scorer() -> None:
    METRICS.register("broken", "json:dumps")
    try:
        with pytest.raises(ConfigError, match=r"not a longvil\.bench\.scorers\.Scorer"):
            scorers_for("strict")
    finally:
        METRICS.unregister("broken")
    with pytest.raises(ConfigError, match=r"unknown metric 'nope' \(valid: EMA, ES, FSA"):
        METRICS.get("nope")


def test_two_metrics_with_one_label_in_a_mode_are_refused() -> None:
    METRICS.register("ema2", Scorer("EMA", ("strict",), _code_length, "a second EMA"))
    try:
        with pytest.raises(ConfigError, match="two strict metrics are labelled EMA"):
            scorers_for("strict")
        assert [s.label for s in scorers_for("official")] == ["EMA", "FSA", "SMS", "ES"]
    finally:
        METRICS.unregister("ema2")


def _raises(task: Any, ctx: ScoreContext) -> float | None:
    raise KeyError("code_lengths")


def _out_of_range(task: Any, ctx: ScoreContext) -> float | None:
    return 3.0


@pytest.mark.parametrize(
    "fn,message",
    [
        (_raises, r"metric 'BAD' on \S+ \(clean\) failed: KeyError: 'code_lengths'"),
        (_out_of_range, r"metric 'BAD' on \S+ \(clean\) returned 3\.0; a score is None"),
    ],
)
def test_a_failing_metric_is_one_clear_user_error(
    tmp_path: Path,
    sample_task: dict[str, Any],
    capsys: pytest.CaptureFixture[str],
    fn: Any,
    message: str,
) -> None:
    """A plug-in scorer's bug ends ``eval`` with exit 2 and a line naming the metric and the
    sample, not with a traceback presented as longvil's internal error."""
    data, pred = _tree(tmp_path, sample_task, sample_task["code"])
    METRICS.register("bad", Scorer("BAD", ("strict",), fn, "a broken plug-in"))
    try:
        assert main(["eval", "--data", str(data), "--pred", str(pred)]) == 2
    finally:
        METRICS.unregister("bad")
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert "Traceback" not in err
