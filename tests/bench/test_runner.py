"""Runner mechanics: staging + rename, resume, recorded failures (the SIGKILL test of the real
`longvil bench run` lives in tests/test_bench_cli.py)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from longvil.bench.dataset import BenchSample, load_benchmark
from longvil.bench.runner import STAGING, run_benchmark, sample_state
from longvil.io_utils import atomic_write_json
from tests.conftest import write_json


def make_data(root: Path, sample_task: dict[str, Any], n: int) -> list[BenchSample]:
    for k in range(n):
        t = dict(sample_task, id=f"level2_{k}_blockmanipulation_5")
        write_json(root / "level2" / t["id"] / f"{t['id']}.json", t)
    return load_benchmark(root, conditions=["clean"])


def replay_ground_truth(sample: BenchSample, out: Path) -> tuple[int, float]:
    """A deterministic method for the mechanics test: k % 3 == 2 fails."""
    k = int(sample.id.split("_")[1])
    if k % 3 == 2:
        raise ValueError(f"cannot do sample {k}")
    atomic_write_json(out / "Result.json", {"action_sequences": [], "code": sample.task.code})
    (out / "trace.json").write_text("[]")
    return 2, 0.01


def test_run_resume_and_failures(tmp_path: Path, sample_task: dict[str, Any]) -> None:
    samples = make_data(tmp_path / "data", sample_task, 5)
    pred = tmp_path / "pred"
    s1 = run_benchmark(samples, pred, replay_ground_truth, progress=False, config={"method": "t"})
    assert (s1.done, s1.failed, s1.skipped, s1.calls) == (4 - 0, 1, 0, 8)
    assert sample_state(pred, samples[2].key) == "failed"
    failure = json.loads((pred / samples[2].key / "failure.json").read_text())
    assert "cannot do sample 2" in failure["error"]
    assert not (pred / samples[2].key / "Result.json").exists()
    run = json.loads((pred / "run.json").read_text())
    assert run["config"] == {"method": "t"} and run["summary"]["failed"] == 1
    assert "numpy" in run["versions"]
    # A restart skips everything finished; --retry-failed reruns only the failure.
    s2 = run_benchmark(samples, pred, replay_ground_truth, progress=False)
    assert (s2.skipped, s2.done, s2.failed) == (5, 0, 0)
    s3 = run_benchmark(samples, pred, replay_ground_truth, progress=False, retry_failed=True)
    assert (s3.skipped, s3.failed) == (4, 1)


def test_leftover_staging_is_removed(tmp_path: Path, sample_task: dict[str, Any]) -> None:
    samples = make_data(tmp_path / "data", sample_task, 2)
    pred = tmp_path / "pred"
    half = pred / STAGING / samples[0].key
    half.mkdir(parents=True)
    (half / "Result.json").write_text("{partial")
    run_benchmark(samples, pred, replay_ground_truth, progress=False)
    assert not (pred / STAGING).exists()
    assert (
        json.loads((pred / samples[0].key / "Result.json").read_text())["code"]
        == sample_task["code"]
    )


def test_parallel_equals_serial(tmp_path: Path, sample_task: dict[str, Any]) -> None:
    samples = make_data(tmp_path / "data", sample_task, 6)
    run_benchmark(samples, tmp_path / "a", replay_ground_truth, progress=False, jobs=1)
    run_benchmark(samples, tmp_path / "b", replay_ground_truth, progress=False, jobs=2)
    for s in samples:
        for name in ("Result.json", "failure.json"):
            a, b = tmp_path / "a" / s.key / name, tmp_path / "b" / s.key / name
            assert a.exists() == b.exists()
            if name == "Result.json" and a.exists():
                assert a.read_bytes() == b.read_bytes()


def test_a_sample_whose_object_names_cannot_be_objects_fails_alone(
    tmp_path: Path, sample_task: dict[str, Any]
) -> None:
    """``bench run`` holds a task's ``object_list`` to what ``imitate --objects`` accepts: a name
    with a newline fails that sample with a line naming it, before the method runs."""
    import pytest

    from longvil.config import PipelineConfig
    from longvil.errors import ConfigError
    from longvil.methods import MethodSample

    positions = dict(sample_task["positions"], **{"red\ncube": {"x": 0.9, "y": 0.9}})
    bad = dict(sample_task, object_list=[*sample_task["object_list"], "red\ncube"])
    bad["positions"] = positions
    write_json(tmp_path / "data" / "level2" / bad["id"] / f"{bad['id']}.json", bad)
    (sample,) = load_benchmark(tmp_path / "data", conditions=["clean"])
    sample = BenchSample(sample.task, "clean", tmp_path / "never_read.mp4", sample.json_path)
    fn = MethodSample("longvil", PipelineConfig(backend="vision"))
    with pytest.raises(ConfigError, match=r"field 'object_list': object name 'red\\ncube' holds"):
        fn(sample, tmp_path / "out")
    assert not (tmp_path / "out").exists()
