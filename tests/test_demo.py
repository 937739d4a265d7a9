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


def test_demo_runs_offline_and_scores(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if not k.endswith("API_KEY")}
    env["LONGVIL_CACHE_DIR"] = str(tmp_path / "cache")
    env["NO_PROXY"] = env["no_proxy"] = "*"
    out = tmp_path / "demo_out"
    proc = subprocess.run(
        [sys.executable, "-m", "longvil", "demo", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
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
