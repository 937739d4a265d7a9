"""``bench run --execute``: each sample's program runs on the simulated Panda after its imitate
(or, resumed, when its folder has a Result.json but no execution.json); ``execution.json`` is
published with the folder, execution success (ES) is a column of the scores and reports, a
failing execution scores ES 0 and the other samples go on."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from longvil.bench.dataset import BenchSample, load_benchmark
from longvil.bench.runner import run_benchmark, sample_state
from longvil.cli import main
from longvil.io_utils import atomic_write_json
from tests.conftest import FIXTURES, write_json

SYNTH = FIXTURES / "synthetic"
CLEAN = "level2_8_tabletopcleanup_2"  # its clean video is in the fixtures
COMPLEX = "level2_5_vegetablesorting_1"  # its complex video is

#: picks the corn, then places it *into* the banana: the strict world refuses the second action
IMPOSSIBLE = [
    "corn_pos=getpos('corn')\nmoveto(corn_pos)\npick()",
    "banana_into=getpos('banana','into')\nmoveto(banana_into)\nplace()",
]


def _data(root: Path) -> Path:
    for name in (CLEAN, COMPLEX):
        folder = root / "level2" / name
        folder.mkdir(parents=True)
        shutil.copy(SYNTH / f"{name}.json", folder)
        for video in SYNTH.glob(f"{name}_*.mp4"):
            shutil.copy(video, folder)
    return root


def _scores(pred: Path) -> dict[str, dict[str, Any]]:
    return {
        f"{s['id']}_{s['condition']}": s
        for s in json.loads((pred / "scores.json").read_text())["samples"]
    }


@pytest.mark.slow  # two vision runs and one whole program on the simulated arm (~2 min)
def test_bench_run_execute_then_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = _data(tmp_path / "data")
    pred = tmp_path / "pred"
    clean, complex_ = f"{CLEAN}_clean", f"{COMPLEX}_complex"
    base = ["bench", "run", "--data", str(data), "--out", str(pred), "--no-progress", "--no-cache"]
    # 1. the complex video without --execute: no execution, no ES column
    assert main([*base, "--condition", "complex"]) == 0
    assert "ES" not in capsys.readouterr().out
    assert not (pred / complex_ / "execution.json").exists()
    # its program made impossible (the robot will refuse its second action)
    result = pred / complex_ / "Result.json"
    atomic_write_json(result, {"action_sequences": ["x", "y"], "code": IMPOSSIBLE})
    before = result.read_bytes()
    trace = (pred / complex_ / "trace.json").read_bytes()

    # 2. both videos with --execute: the clean one is imitated and executed, the finished
    #    complex one only executed (resume)
    assert main([*base, "--condition", "all", "--execute"]) == 0
    out = capsys.readouterr().out
    assert "1 run, 1 already finished" not in out  # the complex one was not skipped
    header = next(line for line in out.splitlines() if line.startswith("Method"))
    assert header.split()[1:5] == ["EMA", "FSA", "SMS", "ES"], out
    for key in (clean, complex_):
        assert (pred / key / "execution.json").is_file(), key
        assert not (pred / key / "execution.mp4").exists()  # only with --execute-video
        report = (pred / key / "report.html").read_text()
        assert "matches the symbolic world" in report and "the task's goal reached" in report
    assert result.read_bytes() == before  # nothing lost, the prediction kept as it was
    assert (pred / complex_ / "trace.json").read_bytes() == trace  # not imitated again
    good = json.loads((pred / clean / "execution.json").read_text())
    assert good["ok"] is True and good["goal"] == {"reached": True, "differences": []}
    bad = json.loads((pred / complex_ / "execution.json").read_text())
    assert bad["ok"] is False and bad["goal"]["reached"] is False
    assert bad["errors"][0]["kind"] == "precondition" and bad["errors"][0]["index"] == 1
    scores = _scores(pred)
    assert scores[clean]["ES"] == 1.0 and scores[complex_]["ES"] == 0.0
    summary = json.loads((pred / "scores.json").read_text())["summary"]
    assert summary["overall"]["ES"] == 0.5 and summary["by_condition"]["clean"]["ES"] == 1.0
    assert not (pred / ".staging").exists()

    # 3. again: nothing left to do
    assert main([*base, "--condition", "all", "--execute"]) == 0
    assert "0 run, 2 already finished" in capsys.readouterr().out

    # 4. eval and the HTML report show ES
    js = tmp_path / "eval.json"
    assert main(["eval", "--data", str(data), "--pred", str(pred), "--json", str(js)]) == 0
    assert json.loads(js.read_text())["summary"]["overall"]["ES"] == 0.5
    html = tmp_path / "report.html"
    assert main(["report", str(pred), "--data", str(data), "--out", str(html)]) == 0
    assert ">ES<" in html.read_text()


def test_bench_run_execute_refuses_a_scene_it_cannot_build(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = _data(tmp_path / "data")
    task_file = data / "level2" / CLEAN / f"{CLEAN}.json"
    task = json.loads(task_file.read_text())
    task["positions"]["orange cube"] = task["positions"]["red cylinder"]  # one place, two objects
    task_file.write_text(json.dumps(task))
    pred = tmp_path / "pred"
    argv = ["bench", "run", "--data", str(data), "--out", str(pred), "--no-progress", "--execute"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "the scene is impossible" in err, err
    assert CLEAN in err and "Traceback" not in err
    assert not pred.exists() or not any(pred.iterdir())  # refused before any work


class _Finishing:
    """A sample function with work left in finished folders (the shape ``--execute`` has):
    writes ``done.json`` into a folder; raises for one sample."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, sample: BenchSample, out: Path) -> tuple[int, float]:
        atomic_write_json(out / "Result.json", {"action_sequences": [], "code": []})
        self.finish(sample, out)
        return 1, 0.0

    def unfinished(self, folder: Path) -> bool:
        return (folder / "Result.json").is_file() and not (folder / "done.json").is_file()

    def finish(self, sample: BenchSample, out: Path) -> None:
        if sample.id.split("_")[1] == "1":
            raise ValueError("cannot finish sample 1")
        atomic_write_json(out / "done.json", {"by": "finish"})


def test_resume_completes_finished_folders_and_keeps_them_on_failure(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    for k in range(3):
        t = dict(sample_task, id=f"level2_{k}_blockmanipulation_5")
        write_json(tmp_path / "data" / "level2" / t["id"] / f"{t['id']}.json", t)
    samples = load_benchmark(tmp_path / "data", conditions=["clean"])
    pred = tmp_path / "pred"
    for s in samples:  # finished by an earlier run that had nothing to finish
        write_json(pred / s.key / "Result.json", {"action_sequences": [], "code": ["pick()"]})
        write_json(pred / s.key / "trace.json", {"from": "the first run"})
    summary = run_benchmark(samples, pred, _Finishing(), progress=False)
    assert (summary.skipped, summary.done, summary.failed, summary.calls) == (0, 2, 1, 0)
    for s in samples:
        folder = pred / s.key
        assert sample_state(pred, s.key) == "done"
        # the earlier run's files are kept, the finishing added its own
        assert json.loads((folder / "Result.json").read_text())["code"] == ["pick()"]
        assert json.loads((folder / "trace.json").read_text()) == {"from": "the first run"}
        assert (folder / "done.json").is_file() is (s.id.split("_")[1] != "1")
        assert not (folder / "failure.json").exists()  # a failed finishing records nothing
    failed = next(o for o in summary.outcomes if not o.ok)
    assert "cannot finish sample 1" in failed.error and failed.kind == "internal"
    assert not (pred / ".staging").exists()
    again = run_benchmark(samples, pred, _Finishing(), progress=False)
    assert (again.skipped, again.done, again.failed) == (2, 0, 1)  # only the unfinished one


def test_the_run_report_shows_whether_the_goal_was_reached(tmp_path: Path) -> None:
    from longvil.bench.run_report import render_run_report

    write_json(tmp_path / "Result.json", {"action_sequences": [], "code": IMPOSSIBLE})
    goal = {"reached": False, "differences": ["corn: held instead of on the table"]}
    write_json(
        tmp_path / "execution.json",
        {"ok": False, "matches_symbolic": True, "errors": [], "goal": goal},
    )
    page = render_run_report(tmp_path)
    assert "the task's goal reached: <b>False</b> (execution success ES <b>0</b>)" in page
    assert "corn: held instead of on the table" in page
