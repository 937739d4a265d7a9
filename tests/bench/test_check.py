"""``longvil bench check``: counts, decoded videos, validated annotations, exit 0 / 1 / 2."""

from __future__ import annotations

import json
import shutil
from collections import Counter
from pathlib import Path

import pytest

from longvil.bench.check import PUBLISHED_ACTIONS_PER_CONDITION, CheckReport
from longvil.bench.dataset import find_task_files
from longvil.cli import main
from tests.conftest import FIXTURES, SAMPLE_DIR, SAMPLE_ID, requires_shared_video

pytest.importorskip("cv2")

#: a rendered synthetic video whose index (moov) comes first: cut short, it still opens
VIDEO = FIXTURES / "synthetic" / "level2_8_tabletopcleanup_2_clean.mp4"
VIDEO_FRAMES = 596


@pytest.mark.slow
@requires_shared_video()
def test_the_shared_sample_counts_and_its_missing_complex_video(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = SAMPLE_DIR.parent.parent
    out = tmp_path / "check.json"
    assert main(["bench", "check", str(root), "--json", str(out), "--no-progress"]) == 1
    text = capsys.readouterr().out
    assert "tasks                                1        150" in text
    assert "  level 2                            1         50" in text
    assert "  clean                              1        150" in text
    assert "  complex                            0        150" in text
    assert f"{SAMPLE_ID}_complex.mp4" in text and "missing" in text
    report = json.loads(out.read_text())
    assert report["ok"] is False
    assert report["counts"]["by_class"] == {"blockmanipulation": 1}
    assert report["counts"]["actions_per_condition"] == 6
    (clean,) = [v for v in report["videos"] if v["condition"] == "clean"]
    assert (clean["frames"], clean["fps"], clean["duration_s"]) == (312, 30.0, 10.4)
    assert clean["ok"] and clean["container_frames"] == 312
    assert report["notes"] == []  # its ground truth replays in the strict world

    # the same task without the complex video it names: all is well as a subset
    copy = tmp_path / "sample" / "level2" / SAMPLE_ID
    shutil.copytree(SAMPLE_DIR, copy)
    task = json.loads((copy / f"{SAMPLE_ID}.json").read_text())
    (copy / f"{SAMPLE_ID}.json").write_text(json.dumps(dict(task, complex=None)))
    assert main(["bench", "check", str(copy.parent.parent), "--subset", "--no-progress"]) == 0
    assert capsys.readouterr().out.rstrip().endswith("ok; 0 note(s)")


def _synthetic(tmp_path: Path) -> Path:
    """A synthetic benchmark (one task per level), each task with a clean and a complex video."""
    root = tmp_path / "synth"
    assert main(["synth", "--out", str(root), "--tasks", "3", "--seed", "11", "--no-render"]) == 0
    for f in find_task_files(root):
        data = json.loads(f.read_text())
        for cond in ("clean", "complex"):
            data[cond] = f"./{data['id']}_{cond}.mp4"
            shutil.copyfile(VIDEO, f.parent / f"{data['id']}_{cond}.mp4")
        f.write_text(json.dumps(data, indent=4))
    return root


@pytest.mark.slow
def test_a_synthetic_benchmark_then_a_truncated_video_and_a_bad_annotation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = _synthetic(tmp_path)
    capsys.readouterr()
    first = tmp_path / "first.json"
    assert main(["bench", "check", str(root), "--subset", "--json", str(first)]) == 0
    files = find_task_files(root)
    tasks = [json.loads(f.read_text()) for f in files]
    report = CheckReport.model_validate_json(first.read_text())
    assert report.ok and report.counts.tasks == 3 and report.counts.videos == 6
    assert report.counts.by_level == dict(Counter(str(t["level"]) for t in tasks))
    assert report.counts.by_class == dict(Counter(t["class"] for t in tasks))
    assert report.counts.by_condition == {"clean": 3, "complex": 3}
    assert report.counts.actions_per_condition == sum(len(t["action_sequences"]) for t in tasks)
    assert all(v.frames == VIDEO_FRAMES and v.fps == 30.0 for v in report.videos)

    # plant a truncated video and an invalid annotation
    victim = files[0].parent / f"{tasks[0]['id']}_complex.mp4"
    data = VIDEO.read_bytes()
    victim.write_bytes(data[: len(data) // 2])
    bad = json.loads(files[1].read_text())
    bad["action_sequences"] = ["pick('golden teapot')"]
    bad["object_list"] = [*bad["object_list"], "golden teapot"]
    bad["positions"]["golden teapot"] = {"x": 0.0, "y": -0.5, "z": 0.03}
    files[1].write_text(json.dumps(bad))
    capsys.readouterr()
    out = tmp_path / "c.json"
    assert main(["bench", "check", str(root), "--subset", "--json", str(out), "--jobs", "2"]) == 1
    text = capsys.readouterr().out
    assert f"{victim}" in text and "truncated" in text
    assert f"{bad['id']}: object_list: not in the object catalog: 'golden teapot'" in text
    if int(bad["level"]) > 1:
        assert f"level {bad['level']} has" in text and "this task has 1" in text
    report_json = json.loads(out.read_text())
    (cut,) = [v for v in report_json["videos"] if not v["ok"]]
    assert cut["path"] == str(victim) and 0 < cut["frames"] < VIDEO_FRAMES
    assert {p["kind"] for p in report_json["problems"]} >= {"video", "object_list"}


def test_an_unreadable_annotation_and_an_unreplayable_ground_truth(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], sample_task: dict[str, object]
) -> None:
    root = tmp_path / "b"
    good = root / "level2" / SAMPLE_ID
    good.mkdir(parents=True)
    # a ground truth whose second pick happens with the hand still full: a note, not a problem
    task = dict(sample_task, clean=None, complex=None)
    actions = list(task["action_sequences"])  # type: ignore[call-overload]
    task["action_sequences"] = [actions[0], actions[2], *actions[1:2], *actions[3:]]
    task["code"] = []
    (good / f"{SAMPLE_ID}.json").write_text(json.dumps(task))
    assert main(["bench", "check", str(root), "--subset"]) == 0
    text = capsys.readouterr().out
    assert "note: level2_6_blockmanipulation_5: replay: the strict world cannot replay" in text

    broken = root / "level1" / "level1_1_blockmanipulation_0"
    broken.mkdir(parents=True)
    (broken / "level1_1_blockmanipulation_0.json").write_text(
        '{"id": "level1_1_blockmanipulation_0", '
    )
    assert main(["bench", "check", str(root), "--subset"]) == 1
    text = capsys.readouterr().out
    assert "problem: level1_1_blockmanipulation_0: annotation:" in text and "JSON" in text


def test_usage_errors_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "check", str(tmp_path / "nowhere")]) == 2
    assert "nowhere: not a benchmark folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["bench", "check", str(tmp_path / "empty")]) == 2
    assert "no task files" in capsys.readouterr().err
    assert main(["bench", "check"]) == 2  # argparse's usage error: exit 2, one line
    assert "the following arguments are required: ROOT" in capsys.readouterr().err


def test_counts_are_held_against_what_a_download_recorded(tmp_path: Path) -> None:
    from longvil.bench.check import expected_counts

    full = expected_counts((1, 2, 3), ("clean", "complex"), videos=True)
    assert (full.tasks, full.videos, full.by_level) == (150, 300, {"1": 50, "2": 50, "3": 50})
    assert full.actions_per_condition == PUBLISHED_ACTIONS_PER_CONDITION == 2332 // 2
    part = expected_counts((1,), ("clean",), videos=False)
    assert (part.tasks, part.videos, part.by_condition) == (50, 0, {"clean": 0})
