"""``longvil eval --pred OUT`` with one ``imitate`` output folder: one sample, found from the
run's video (trace.json) or the folder's name."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from longvil.cli import main
from tests.conftest import FIXTURES, write_json


def bench(tmp_path: Path, sample_task: dict[str, Any]) -> Path:
    data = tmp_path / "data"
    for k in (1, 2):
        t = dict(sample_task, id=f"level2_{k}_blockmanipulation_5")
        write_json(data / "level2" / t["id"] / f"{t['id']}.json", t)
    return data


def test_eval_accepts_one_imitate_folder(
    tmp_path: Path, sample_task: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    data = bench(tmp_path, sample_task)
    out = tmp_path / "my_run"  # a name that is no sample's: the trace's video says which
    recorded = json.loads((FIXTURES / "recorded_gpt4o_Result.json").read_text())
    write_json(out / "Result.json", recorded)
    write_json(out / "trace.json", {"video": "/videos/level2_2_blockmanipulation_5_complex.mp4"})
    scores = tmp_path / "scores.json"
    assert main(["eval", "--data", str(data), "--pred", str(out), "--json", str(scores)]) == 0
    got = json.loads(scores.read_text())
    assert [(s["id"], s["condition"]) for s in got["samples"]] == [
        ("level2_2_blockmanipulation_5", "complex")
    ]
    assert got["summary"]["overall"]["n"] == 1
    assert got["samples"][0]["SMS"] == pytest.approx(5 / 6)  # the recorded reply's one mistake
    assert "1 sample(s)" in capsys.readouterr().out


def test_eval_single_folder_by_its_name_and_a_clear_error(
    tmp_path: Path, sample_task: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    data = bench(tmp_path, sample_task)
    out = tmp_path / "level2_1_blockmanipulation_5_clean"
    write_json(out / "Result.json", {"code": sample_task["code"]})
    scores = tmp_path / "scores.json"
    assert main(["eval", "--data", str(data), "--pred", str(out), "--json", str(scores)]) == 0
    got = json.loads(scores.read_text())
    assert [s["id"] for s in got["samples"]] == ["level2_1_blockmanipulation_5"]
    assert got["summary"]["overall"]["EMA"] == 1.0
    stray = tmp_path / "elsewhere"
    write_json(stray / "Result.json", {"code": sample_task["code"]})
    write_json(stray / "trace.json", {"video": "demo.mp4"})
    capsys.readouterr()
    assert main(["eval", "--data", str(data), "--pred", str(stray)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "names no sample of the benchmark" in err[0] and "demo" in err[0]
