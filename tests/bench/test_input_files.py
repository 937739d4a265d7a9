"""Benchmark input files read strictly (issue J, items 1, 10, 14, 20): sample ids that are paths,
deeply nested JSON, non-finite numbers, a byte-order mark, predictions of two models in one folder."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from longvil.bench.dataset import load_benchmark, load_task, validate_task
from longvil.bench.metrics import evaluate
from longvil.cli import main
from longvil.errors import DatasetError
from tests.conftest import SAMPLE_ID, write_json

DEEP = "[" * 1000 + "]" * 1000


def one_task(root: Path, task: dict[str, Any], text: str | None = None) -> Path:
    path = root / "level2" / SAMPLE_ID / f"{SAMPLE_ID}.json"
    if text is None:
        return write_json(path, task)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    "bad_id, why",
    [
        ("../victim", "separator"),
        ("/tmp/victim", "separator"),
        ("level2/../../x", "separator"),
        ("a\\b", "separator"),
        ("..", "'..'"),
        ("x\n# injected", "control character"),
        ("bell\x07", "control character"),
        ("", "empty"),
        ("x" * 300, "longer than"),
    ],
)
def test_a_sample_id_that_is_not_a_folder_name_is_refused_at_load(
    tmp_path: Path, sample_task: dict[str, Any], bad_id: str, why: str
) -> None:
    path = one_task(tmp_path, dict(sample_task, id=bad_id))
    with pytest.raises(DatasetError) as info:
        load_benchmark(tmp_path)
    assert info.value.field == "id" and str(path) in str(info.value)
    assert why in str(info.value)


def test_bench_run_with_a_path_as_id_touches_nothing_outside_pred(
    tmp_path: Path, sample_task: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    """On 7f32346 this deleted ``victim_clean`` (a sibling of PRED) and published into it."""
    victim = tmp_path / "victim_clean"
    (victim / "precious.txt").parent.mkdir()
    (victim / "precious.txt").write_text("keep me")
    data = tmp_path / "data"
    path = one_task(data, dict(sample_task, id="../victim", clean="./v.mp4"))
    (path.parent / "v.mp4").write_bytes(b"not a video")
    pred = tmp_path / "pred"
    argv = ["bench", "run", "--data", str(data), "--out", str(pred), "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and str(path) in err and "separator" in err
    assert (victim / "precious.txt").read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data", "victim_clean"]


@pytest.mark.parametrize(
    "text, reason",
    [
        ('{"id": "' + SAMPLE_ID + '", "nest": ' + DEEP + "}", "nested deeper"),
        ('{"id": "' + SAMPLE_ID + '", "level": 1' + "0" * 5000 + "}", "too many digits"),
    ],
)
def test_a_ground_truth_nested_too_deep_or_too_long_is_one_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, reason: str
) -> None:
    path = one_task(tmp_path / "data", {}, text)
    (tmp_path / "pred").mkdir()
    assert main(["eval", "--data", str(tmp_path / "data"), "--pred", str(tmp_path / "pred")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert str(path) in err and reason in err


@pytest.mark.parametrize("number", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_positions_are_refused_at_load(
    tmp_path: Path, sample_task: dict[str, Any], number: str
) -> None:
    """On 7f32346 NaN gave FSA 1 to a wrong program and inf told equal positions apart."""
    text = json.dumps(sample_task).replace('"x": ' + json.dumps(
        sample_task["positions"]["red cylinder"]["x"]), '"x": ' + number, 1)  # fmt: skip
    assert number in text
    path = one_task(tmp_path, {}, text)
    with pytest.raises(DatasetError) as info:
        load_task(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_non_finite_positions_are_refused_from_python_too(
    sample_task: dict[str, Any], value: float
) -> None:
    sample_task["positions"]["red cylinder"]["y"] = value
    with pytest.raises(DatasetError) as info:
        validate_task(sample_task)
    assert info.value.field == "positions.red cylinder.y" and "finite" in info.value.reason


def test_a_byte_order_mark_is_accepted_in_a_task_and_a_result(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    path = one_task(tmp_path / "data", {}, "\ufeff" + json.dumps(sample_task))
    assert load_task(path).id == SAMPLE_ID
    result = tmp_path / "pred" / f"{SAMPLE_ID}_clean" / "Result.json"
    result.parent.mkdir(parents=True)
    result.write_text("\ufeff" + json.dumps({"code": sample_task["code"]}), encoding="utf-8")
    ev = evaluate(load_benchmark(tmp_path / "data", conditions=["clean"]), tmp_path / "pred")
    assert [(s.status, s.EMA, s.FSA) for s in ev.samples] == [("ok", 1.0, 1.0)]


def test_a_deeply_nested_result_is_an_invalid_prediction(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    one_task(tmp_path / "data", sample_task)
    result = tmp_path / "pred" / f"{SAMPLE_ID}_clean" / "Result.json"
    result.parent.mkdir(parents=True)
    result.write_text('{"code": ' + DEEP + "}", encoding="utf-8")
    samples = load_benchmark(tmp_path / "data", conditions=["clean"])
    for mode in ("strict", "official"):
        (score,) = evaluate(samples, tmp_path / "pred", mode).samples
        assert score.status in ("invalid", "undefined_upstream") and "nested" in score.detail
    assert evaluate(samples, tmp_path / "pred").samples[0].status == "invalid"


def test_two_model_sub_folders_are_ambiguous_not_missing(
    tmp_path: Path, sample_task: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    one_task(tmp_path / "data", sample_task)
    for model in ("gpt-4o", "qwen-vl"):
        write_json(
            tmp_path / "pred" / f"{SAMPLE_ID}_clean" / model / "Result.json",
            {"code": sample_task["code"]},
        )
    argv = ["eval", "--data", str(tmp_path / "data"), "--pred", str(tmp_path / "pred")]
    assert main([*argv, "--condition", "clean"]) == 2
    err = capsys.readouterr().err
    assert "ambiguous" in err and "gpt-4o, qwen-vl" in err and "no prediction matches" not in err
    assert len(err.strip().splitlines()) == 1
