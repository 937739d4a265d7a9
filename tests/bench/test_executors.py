"""The executor seam without a cluster: the registry, the missing extra, and how a Ray worker's
files are mapped back to the driver's paths (the cluster itself: tests/bench/test_ray_executor.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from longvil.bench.executors import EXECUTORS, ExecutorOptions, get_executor
from longvil.bench.local_executor import LocalExecutor
from longvil.bench.ray_tasks import VideoInput, driver_paths, map_paths, map_value, read_tree
from longvil.errors import ConfigError
from longvil.vlm.cache import Cache, journal
from tests.conftest import REPO

NO_EXTRAS = REPO / "tests" / "no_extras"


def test_local_is_the_default_and_unknown_names_list_the_valid_ones() -> None:
    assert {"local", "ray"} <= set(EXECUTORS.names())
    local = get_executor("local", ExecutorOptions(jobs=3))
    assert isinstance(local, LocalExecutor) and local.jobs == 3
    with pytest.raises(ConfigError, match=r"unknown executor 'slurm' \(valid: local, ray"):
        get_executor("slurm")


@pytest.mark.parametrize("command", ["bench", "synth"])
def test_without_the_extra_executor_ray_exits_2_naming_it(tmp_path: Path, command: str) -> None:
    argv = {
        "bench": [
            "bench",
            "run",
            "--data",
            str(tmp_path / "data"),
            "--out",
            str(tmp_path / "p"),
            "--no-progress",
        ],
        "synth": ["synth", "--out", str(tmp_path / "s"), "--tasks", "1", "--seed", "0"],
    }[command]
    if command == "bench":  # a benchmark with one video, so the run gets as far as the executor
        task = tmp_path / "data" / "level1" / "level1_0_x_1" / "level1_0_x_1.json"
        task.parent.mkdir(parents=True)
        task.write_text(
            json.dumps(
                {
                    "id": "level1_0_x_1",
                    "object_list": ["red cube"],
                    "level": "1",
                    "action_sequences": ["pick('red cube')"],
                    "class": "x",
                    "code": ["red_cube_pos=getpos('red cube')\nmoveto(red_cube_pos)\npick()"],
                    "clean": "./level1_0_x_1_clean.mp4",
                }
            ),
            encoding="utf-8",
        )
        (task.parent / "level1_0_x_1_clean.mp4").write_bytes(b"\0" * 64)
    env = dict(os.environ, PYTHONPATH=str(NO_EXTRAS), LONGVIL_BLOCK_IMPORTS="ray")
    proc = subprocess.run(
        [sys.executable, "-m", "longvil.cli", *argv, "--executor", "ray"],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "ray" in lines[0] and "pip install 'longvil[ray]'" in lines[0]
    assert not (tmp_path / "p").exists() and not (tmp_path / "s").exists()


def test_worker_paths_are_mapped_back_in_text_files_only(tmp_path: Path) -> None:
    worker, driver = "/tmp/longvil-ray-x1/pred", "/data/pred"
    mapping = driver_paths([(worker, driver), ("/tmp/in/v.mp4", "/data/v.mp4")])
    text = json.dumps({"video": "/tmp/in/v.mp4", "out": f"{worker}/k"}).encode()
    mapped = json.loads(map_paths("plan.json", text, mapping))
    assert mapped == {"video": "/data/v.mp4", "out": "/data/pred/k"}
    assert map_paths("frame.png", text, mapping) == text  # binary files are left as they are
    assert map_value({"keyframes": {"video": "/tmp/in/v.mp4"}}, mapping) == {
        "keyframes": {"video": "/data/v.mp4"}
    }
    # a path that JSON or HTML would escape is not replaced byte-wise (it would differ)
    assert driver_paths([(worker, '/data/"odd"'), (worker, "/data/é"), (worker, worker)]) == []


def test_a_worker_sees_a_file_only_when_size_and_beginning_match(tmp_path: Path) -> None:
    video = tmp_path / "v.mp4"
    video.write_bytes(b"a" * 5000)
    ref = VideoInput.of(video, with_bytes=False)
    assert ref.data is None and ref.visible()
    video.write_bytes(b"b" * 5000)  # same size, other bytes: another machine's file
    assert not ref.visible()
    video.unlink()
    assert not ref.visible()
    assert VideoInput.of(_file(tmp_path), with_bytes=True).data == b"xyz"


def _file(tmp: Path) -> Path:
    p = tmp / "w.bin"
    p.write_bytes(b"xyz")
    return p


def test_the_journal_records_hits_and_stores_of_every_cache(tmp_path: Path) -> None:
    a, b = Cache(tmp_path / "a"), Cache(tmp_path / "b")
    a.put("vlm", "old", {"text": "before"})
    with journal() as used:
        b.put("kf", "k1", {"n": 1})
        assert a.get("vlm", "old") == {"text": "before"}
        assert a.get("vlm", "missing") is None
    a.put("vlm", "after", 1)  # outside the block: not recorded
    assert used == [("kf", "k1", {"n": 1}), ("vlm", "old", {"text": "before"})]


def test_read_tree_lists_files_by_relative_path(tmp_path: Path) -> None:
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "f.json").write_text("{}")
    (tmp_path / "Result.json").write_text("[]")
    assert read_tree(tmp_path) == {"Result.json": b"[]", "d/f.json": b"{}"}


def test_future_locks_left_held_by_an_interrupted_wait_are_released() -> None:
    """The stop path's deadlock: a Ctrl-C inside ``concurrent.futures.wait()`` can leave a
    future's condition lock held by the main thread; the pool's manager thread then blocks
    failing that future, and the exit (which joins it) hangs."""
    import threading
    from concurrent.futures import Future

    from longvil.bench.local_executor import release_leaked_locks

    held, free = Future[int](), Future[int]()
    held._condition.acquire()  # as _AcquireFutures.__enter__ does, interrupted mid-way
    held._condition.acquire()
    manager = threading.Thread(target=lambda: (held.set_result(1), free.set_result(2)))
    manager.start()
    manager.join(0.3)
    assert manager.is_alive()  # blocked on the leaked lock
    release_leaked_locks([held, free])
    manager.join(5)
    assert not manager.is_alive() and held.result() == 1 and free.result() == 2
