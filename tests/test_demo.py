"""``longvil demo`` — the main job on the embedded default — in a fresh process, offline: the real
sample and a freshly rendered synthetic task (clean and complex) through the vision backend,
scored, with the benchmark report and one report per video."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import SAMPLE_ACTIONS

pytest.importorskip("cv2")
pytest.importorskip("pybullet")


def demo(tmp_path: Path, out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.endswith("API_KEY")}
    env["LONGVIL_CACHE_DIR"] = str(tmp_path / "cache")
    env["NO_PROXY"] = env["no_proxy"] = "*"
    env["LONGVIL_PROGRESS_INTERVAL"] = "5"
    return subprocess.run(
        [sys.executable, "-m", "longvil", "demo", "--out", str(out), *extra],
        capture_output=True,
        text=True,
        env=env,
        timeout=1800,  # about 16 minutes on 2 cores shared with other jobs; 18 s when reused
    )


def listed(stdout: str) -> list[str]:
    return [ln.split(":")[0].strip() for ln in stdout.splitlines() if ln.startswith("  level")]


def test_demo_runs_offline_and_scores(tmp_path: Path) -> None:
    out = tmp_path / "demo_out"
    proc = demo(tmp_path, out)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (out / "report.html").is_file()
    runs = sorted(p.name for p in (out / "predictions").iterdir() if p.is_dir())
    assert "level2_6_blockmanipulation_5_clean" in runs
    assert sum(r.endswith("_complex") for r in runs) == 1
    for r in runs:
        assert (out / "predictions" / r / "Result.json").is_file(), r
        assert (out / "predictions" / r / "report.html").is_file(), r
    record = json.loads((out / "predictions" / "run.json").read_text())
    assert record["config"]["pipeline"]["backend"] == "vision"
    assert record["summary"]["failed"] == 0 and record["summary"]["calls"] == 0
    plan = json.loads(
        (out / "predictions" / "level2_6_blockmanipulation_5_clean" / "plan.json").read_text()
    )
    assert plan["action_sequences"] == SAMPLE_ACTIONS
    assert "EMA" in proc.stdout and "report.html" in proc.stdout
    # stderr is a pipe here: progress comes as whole lines, not a silent wait
    assert "longvil: bench run: 3/3 video (100%)" in proc.stderr and "\r" not in proc.stderr
    # the count it announces is the number of samples it lists
    head = next(ln for ln in proc.stdout.splitlines() if ln.startswith("longvil demo: "))
    assert head.startswith(f"longvil demo: {len(runs)} video(s) in ")
    assert "1 sample(s) without a video, not run: level2_6_blockmanipulation_5_complex" in head
    assert sorted(listed(proc.stdout)) == runs
    # a second demo reuses the predictions and says so, before and after
    again = demo(tmp_path, out)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "longvil demo: reusing 3 prediction(s) of an earlier demo" in again.stdout
    assert "longvil demo --fresh" in again.stdout
    assert sorted(listed(again.stdout)) == runs


@pytest.mark.slow
def test_demo_fresh_runs_every_video_again(tmp_path: Path) -> None:
    out = tmp_path / "demo_out"
    stale = out / "predictions" / "level2_6_blockmanipulation_5_clean"
    stale.mkdir(parents=True)
    (stale / "Result.json").write_text(json.dumps({"code": ["open()"]}), encoding="utf-8")
    reused = demo(tmp_path, out, "--no-progress")  # the stale prediction is reused (and said so)
    assert reused.returncode == 0, reused.stderr[-3000:]
    assert "reusing 1 prediction(s)" in reused.stdout
    assert "level2_6_blockmanipulation_5_clean: EMA 0" in reused.stdout
    fresh = demo(tmp_path, out, "--fresh", "--no-progress")
    assert fresh.returncode == 0, fresh.stderr[-3000:]
    assert "reusing" not in fresh.stdout and fresh.stderr.count("longvil: bench run") == 0
    assert "level2_6_blockmanipulation_5_clean: EMA 1" in fresh.stdout
    plan = json.loads((stale / "plan.json").read_text())
    assert plan["action_sequences"] == SAMPLE_ACTIONS
