from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import pytest

from longvil.bench.dataset import load_benchmark, load_task
from longvil.cli import main
from longvil.errors import DatasetError
from tests.conftest import SAMPLE_DIR, SAMPLE_ID, write_json


def test_shared_sample_loads_with_missing_complex_video(caplog: pytest.LogCaptureFixture) -> None:
    root = SAMPLE_DIR.parent.parent  # ../shared, or the copy bundled in the package
    with caplog.at_level(logging.WARNING):
        samples = load_benchmark(root)
    assert [(s.id, s.condition) for s in samples] == [(SAMPLE_ID, "clean"), (SAMPLE_ID, "complex")]
    assert samples[0].has_video and not samples[1].has_video
    assert "complex video" in caplog.text
    assert samples[0].task.level == 2 and samples[0].task.task_class == "blockmanipulation"


def test_flat_layout_and_condition_filter(tmp_path: Path, sample_task: dict[str, Any]) -> None:
    write_json(tmp_path / SAMPLE_ID / f"{SAMPLE_ID}.json", sample_task)
    assert [s.condition for s in load_benchmark(tmp_path, conditions=["complex"])] == ["complex"]
    assert len(load_benchmark(tmp_path, levels=[1])) == 0


def test_file_without_videos_is_one_clean_sample(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    task = {k: v for k, v in sample_task.items() if k not in ("clean", "complex")}
    write_json(tmp_path / "level2" / SAMPLE_ID / f"{SAMPLE_ID}.json", task)
    assert [s.key for s in load_benchmark(tmp_path)] == [f"{SAMPLE_ID}_clean"]


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda t: t.pop("object_list"), "object_list"),
        (lambda t: t.update(level="hard"), "level"),
        (lambda t: t.update(code="pick()") or t.update(code=[1, 2]), "code.0"),
        (lambda t: t["positions"].pop("red cylinder"), "positions"),
    ],
)
def test_malformed_field_is_named(
    tmp_path: Path, sample_task: dict[str, Any], mutate: Any, field: str
) -> None:
    mutate(sample_task)
    path = write_json(tmp_path / "x.json", sample_task)
    with pytest.raises(DatasetError) as info:
        load_task(path)
    assert info.value.field == field
    assert str(path) in str(info.value)


def test_bad_json_is_one_clear_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "level1" / "t1"
    d.mkdir(parents=True)
    (d / "t1.json").write_text('{"id": "t1", ')
    (tmp_path / "pred").mkdir()
    assert main(["eval", "--data", str(tmp_path), "--pred", str(tmp_path / "pred")]) == 2
    err = capsys.readouterr().err
    assert "t1.json" in err and "not valid JSON" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_prediction_folder_with_no_match(
    tmp_path: Path, sample_task: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    write_json(tmp_path / "data" / "level2" / SAMPLE_ID / f"{SAMPLE_ID}.json", sample_task)
    write_json(tmp_path / "pred" / "something_else" / "Result.json", {"code": []})
    assert main(["eval", "--data", str(tmp_path / "data"), "--pred", str(tmp_path / "pred")]) == 2
    err = capsys.readouterr().err
    assert "no prediction matches" in err and "Traceback" not in err
    assert main(["eval", "--data", str(tmp_path / "data"), "--pred", str(tmp_path / "nope")]) == 2
    assert (
        main(["eval", "--data", str(tmp_path / "nowhere"), "--pred", str(tmp_path / "pred")]) == 2
    )


def test_unknown_relation_in_prediction_is_a_status(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    write_json(tmp_path / "data" / "level2" / SAMPLE_ID / f"{SAMPLE_ID}.json", sample_task)
    code = list(sample_task["code"])
    code[3] = "blue_hexagonalprism_front=getpos('blue hexagonalprism','beside')"
    write_json(tmp_path / "pred" / f"{SAMPLE_ID}_clean" / "Result.json", {"code": code})
    write_json(tmp_path / "pred" / f"{SAMPLE_ID}_complex" / "Result.json", {"actions": []})
    out = tmp_path / "s.json"
    for mode in ("strict", "official"):
        assert (
            main(
                [
                    "eval",
                    "--data",
                    str(tmp_path / "data"),
                    "--pred",
                    str(tmp_path / "pred"),
                    "--mode",
                    mode,
                    "--json",
                    str(out),
                ]
            )
            == 0
        )
        rows = json.loads(out.read_text())["samples"]
        if mode == "strict":
            assert (
                rows[0]["status"] == "invalid" and "unknown relation 'beside'" in rows[0]["detail"]
            )
            assert rows[1]["status"] == "invalid" and "no 'code'" in rows[1]["detail"]
        else:
            assert rows[0]["status"] == "undefined_upstream"
