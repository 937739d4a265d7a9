"""The runner's guards (issue J items 1, 7, 10, 11, 20; issue N's partial runs): paths inside
PRED only, one owner of PRED, an unreadable run.json, unwritable or full output locations, a run
whose every video fails, and partial runs that each keep the others' view."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from longvil.bench.dataset import BenchSample, TaskSample, load_benchmark
from longvil.bench.lock import LOCK_FILE, LockedError, PredLock
from longvil.bench.pred_scores import score_finished
from longvil.bench.runner import STAGING, run_benchmark
from longvil.cli import main
from longvil.errors import DatasetError
from longvil.io_utils import OutputError, child_path
from tests.bench.test_runner import replay_ground_truth
from tests.conftest import REPO, write_json


def make_data(root: Path, sample_task: dict[str, Any], ids: list[str], video: bool) -> Path:
    for tid in ids:
        t = dict(sample_task, id=tid, clean=f"./{tid}_clean.mp4")
        t.pop("complex", None)
        t["level"] = int(tid[5])
        d = write_json(root / f"level{t['level']}" / tid / f"{tid}.json", t).parent
        if video:  # a file that is not a video: the vision backend fails fast, as input
            (d / f"{tid}_clean.mp4").write_bytes(b"not a video")
    return root


IDS = [f"level2_{k}_blockmanipulation_5" for k in range(3)]


# -- paths -----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["../victim", "/etc", "a/b", "..", ".", ""])
def test_child_path_refuses_anything_but_a_plain_name(tmp_path: Path, name: str) -> None:
    with pytest.raises(OutputError):
        child_path(tmp_path, name)


def test_the_runner_refuses_a_key_outside_pred_even_if_the_loader_let_it_through(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    victim = tmp_path / "victim_clean"
    victim.mkdir()
    (victim / "precious.txt").write_text("keep me")
    task = TaskSample.model_construct(**dict(sample_task, id="../victim"))  # no validation
    sample = BenchSample(task, "clean", None, tmp_path / "x.json")
    with pytest.raises(OutputError, match="refusing to write"):
        run_benchmark([sample], tmp_path / "pred", replay_ground_truth, progress=False)
    assert (victim / "precious.txt").read_text() == "keep me"
    assert not any((tmp_path / "pred").glob("*_clean"))


def test_a_symlink_in_pred_pointing_outside_is_refused(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    samples = load_benchmark(make_data(tmp_path / "data", sample_task, IDS[:1], False))
    outside = tmp_path / "outside"
    (outside / "failure.json").parent.mkdir()
    (outside / "failure.json").write_text("{}")
    (tmp_path / "pred").mkdir()
    (tmp_path / "pred" / samples[0].key).symlink_to(outside)
    with pytest.raises(OutputError, match="resolves outside"):
        run_benchmark(samples, tmp_path / "pred", replay_ground_truth, progress=False,
                      retry_failed=True)  # fmt: skip
    assert (outside / "failure.json").read_text() == "{}"


# -- one owner -------------------------------------------------------------------------------


def test_a_live_owner_keeps_a_second_run_out(tmp_path: Path, sample_task: dict[str, Any]) -> None:
    samples = load_benchmark(make_data(tmp_path / "data", sample_task, IDS, False))
    pred = tmp_path / "pred"
    pred.mkdir()
    with PredLock(pred):
        with pytest.raises(LockedError, match=f"pid {os.getpid()} on "):
            run_benchmark(samples, pred, replay_ground_truth, progress=False)
        assert sorted(p.name for p in pred.iterdir()) == [LOCK_FILE]  # nothing else written
    assert not (pred / LOCK_FILE).exists()
    run_benchmark(samples, pred, replay_ground_truth, progress=False)
    assert not (pred / LOCK_FILE).exists()


def test_a_stale_lock_is_taken_over(
    tmp_path: Path, sample_task: dict[str, Any], caplog: pytest.LogCaptureFixture
) -> None:
    samples = load_benchmark(make_data(tmp_path / "data", sample_task, IDS, False))
    pred = tmp_path / "pred"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    write_json(pred / LOCK_FILE, {"pid": int(dead.stdout), "host": "gone", "started": "then"})
    summary = run_benchmark(samples, pred, replay_ground_truth, progress=False)
    assert summary.done + summary.failed == len(samples)
    assert f"stale lock of a run that ended (pid {int(dead.stdout)} on gone" in caplog.text


# -- run.json --------------------------------------------------------------------------------


def test_a_deeply_nested_run_json_is_one_clear_error(
    tmp_path: Path, sample_task: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    """On 7f32346 bench run overwrote it silently (and `report` crashed on it)."""
    data = make_data(tmp_path / "data", sample_task, IDS[:1], True)
    pred = tmp_path / "pred"
    pred.mkdir()
    (pred / "run.json").write_text("[" * 1000 + "]" * 1000)
    assert main(["bench", "run", "--data", str(data), "--out", str(pred), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "run.json" in err and "nested deeper" in err
    assert "Traceback" not in err and not any(pred.glob("level*"))


def test_partial_runs_keep_every_invocation_and_score_every_finished_sample(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    ids = ["level1_0_blockmanipulation_5", "level1_1_blockmanipulation_5", *IDS]
    data = make_data(tmp_path / "data", sample_task, ids, True)
    pred = tmp_path / "pred"
    for level in (1, 2):
        samples = load_benchmark(data, levels=[level])
        run_benchmark(samples, pred, replay_ground_truth, progress=False,
                      config={"levels": [level]})  # fmt: skip
    run = json.loads((pred / "run.json").read_text())
    assert [i["config"] for i in run["invocations"]] == [{"levels": [1]}, {"levels": [2]}]
    assert [i["summary"]["samples"] for i in run["invocations"]] == [2, 3]
    assert run["config"] == {"levels": [2]} and run["summary"]["samples"] == 3  # the latest
    ev = score_finished(data, pred, "t")
    assert sorted((s.id, s.status) for s in ev.samples) == sorted(
        [(i, "ok") for i in ids if not i.startswith("level2_2")] + [(IDS[2], "missing")]
    )  # replay_ground_truth fails sample k=2; its failure counts as missing
    assert json.loads((pred / "scores.json").read_text())["summary"]["overall"]["n"] == 5


# -- a run whose every video fails ------------------------------------------------------------


def test_every_video_failing_ends_with_the_failures_summary(
    tmp_path: Path, sample_task: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    """On 7f32346: 'no prediction matches any sample of the benchmark'."""
    data = make_data(tmp_path / "data", sample_task, IDS, True)
    pred = tmp_path / "pred"
    assert main(["bench", "run", "--data", str(data), "--out", str(pred), "--no-progress"]) == 2
    out, err = capsys.readouterr()
    assert out.count("failed: level2_") == 3
    last = err.strip().splitlines()[-1]
    assert "every video failed (3), nothing to score: 3 × " in last, err
    assert "no prediction matches" not in err and "Traceback" not in err
    assert len(list(pred.glob("*/failure.json"))) == 3


# -- output locations ------------------------------------------------------------------------


def test_an_output_location_under_a_file_is_refused_before_the_work(
    tmp_path: Path, sample_task: dict[str, Any], capsys: pytest.CaptureFixture[str]
) -> None:
    data = make_data(tmp_path / "data", sample_task, IDS, True)
    (tmp_path / "afile").write_text("x")
    for out in (tmp_path / "afile", tmp_path / "afile" / "pred"):
        assert main(["bench", "run", "--data", str(data), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and str(out) in err and "Traceback" not in err


def _in_own_mount(script: str) -> subprocess.CompletedProcess[str]:
    """Run ``script`` (sh) in a private user and mount namespace, where it may mount a tmpfs."""
    if shutil.which("unshare") is None:
        pytest.skip("no unshare")
    probe = subprocess.run(["unshare", "--user", "--map-root-user", "--mount", "true"],
                           capture_output=True)  # fmt: skip
    if probe.returncode != 0:
        pytest.skip("user namespaces unavailable")
    return subprocess.run(["unshare", "--user", "--map-root-user", "--mount", "sh", "-c", script],
                          capture_output=True, text=True, timeout=300, cwd=REPO)  # fmt: skip


def bench_cmd(data: Path, pred: Path) -> str:
    return f"{sys.executable} -m longvil.cli bench run --data {data} --out {pred} --no-progress"


def test_a_read_only_output_location_is_refused_before_the_work(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    data = make_data(tmp_path / "data", sample_task, IDS, True)
    mnt = tmp_path / "ro"
    mnt.mkdir()
    proc = _in_own_mount(
        f"mount -t tmpfs -o ro tmpfs {mnt} && {bench_cmd(data, mnt / 'pred')}; echo rc=$?"
    )
    assert "rc=2" in proc.stdout, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Read-only file system" in lines[0] and str(mnt) in lines[0]


@pytest.mark.slow  # twelve samples in a subprocess: ~10 s on a loaded machine
def test_a_disk_filling_up_mid_run_stops_with_one_line_and_keeps_what_finished(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    ids = [f"level2_{k}_blockmanipulation_5" for k in range(12)]
    data = make_data(tmp_path / "data", sample_task, ids, True)
    mnt = tmp_path / "full"
    mnt.mkdir()
    pred = mnt / "pred"
    # 20 pages: the lock, run.json and a handful of samples fit, the twelve do not
    proc = _in_own_mount(
        f"mount -t tmpfs -o size=80k tmpfs {mnt} && {bench_cmd(data, pred)}; echo rc=$?; "
        f"find {pred} | sort"
    )
    assert "rc=1" in proc.stdout, (proc.stdout, proc.stderr)
    last = proc.stderr.strip().splitlines()[-1]
    assert "No space left on device" in last and "finished sample(s) kept" in last, proc.stderr
    assert "Traceback" not in proc.stderr
    listing = proc.stdout.splitlines()
    assert not any(STAGING in line for line in listing), listing
    folders = {Path(p).name for p in listing if Path(p).parent == pred}
    done = {f for f in folders if f.startswith("level2_")}
    assert 0 < len(done) < len(ids), listing
    for f in done:  # every published folder is complete
        assert str(pred / f / "failure.json") in listing


def test_run_json_that_is_not_an_object_is_refused(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    samples = load_benchmark(make_data(tmp_path / "data", sample_task, IDS, False))
    pred = tmp_path / "pred"
    pred.mkdir()
    (pred / "run.json").write_text("[1, 2]")
    with pytest.raises(DatasetError, match="expected a JSON object"):
        run_benchmark(samples, pred, replay_ground_truth, progress=False)
