"""``--executor ray`` on a real Ray cluster: a head and one more worker node, both on this
machine (``ray start`` subprocesses, one CPU each), driven by the real CLI in subprocesses.

A small synthetic benchmark (3 tasks, clean and complex: 6 videos) is rendered once with the
local executor; against it: ``synth --executor ray`` writes the same tasks, ``bench run
--executor ray`` the same predictions and scores as the local pool, a worker node killed mid-run
is survived (Ray retries its task, or the sample is left to do and a rerun finishes it), and a
driver killed mid-run and started again ends as an uninterrupted run.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from longvil.vlm.cache import VLM_NAMESPACE, Cache
from longvil.vlm.testing import ChatServer
from tests.agent.support import API_KEY
from tests.bench.test_bench_run_kill import responder
from tests.conftest import REPO

pytestmark = pytest.mark.slow
ray = pytest.importorskip("ray")
pytest.importorskip("pybullet")
pytest.importorskip("imageio_ffmpeg")
cv2 = pytest.importorskip("cv2")

BIN = Path(sys.executable).parent
SYNTH = ["--tasks", "3", "--seed", "11", "--levels", "1", "--size", "128x80", "--fps", "8"]
#: Files of a prediction folder that do not depend on timing (trace.json holds latencies).
STABLE = ("Result.json", "plan.json", "program.py", "keyframes.json", "keyframelist.json")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Cluster:
    """A Ray head and worker nodes, each a ``ray start --block`` in its own session (so that
    killing one kills that node's raylet and workers, and nothing of anybody else's)."""

    def __init__(self, root: Path, env: dict[str, str]) -> None:
        self.temp = Path(tempfile.mkdtemp(prefix="lvray", dir="/tmp"))  # sockets: short paths
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.env = env
        self.log = root / "ray-nodes.log"
        self.nodes: list[subprocess.Popen[bytes]] = []
        self._start(["--head", f"--port={self.port}", f"--temp-dir={self.temp}",
                     "--include-dashboard=false"])  # fmt: skip
        self.wait_for_nodes(1)

    def _start(self, extra: list[str]) -> subprocess.Popen[bytes]:
        with self.log.open("ab") as log:
            proc = subprocess.Popen(
                [str(BIN / "ray"), "start", "--block", "--num-cpus=1", "--num-gpus=0",
                 "--node-ip-address=127.0.0.1", "--object-store-memory=80000000",
                 "--disable-usage-stats", *extra],
                env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
            )  # fmt: skip
        self.nodes.append(proc)
        return proc

    def add_worker(self) -> subprocess.Popen[bytes]:
        proc = self._start([f"--address={self.address}"])
        self.wait_for_nodes(len(self.nodes))
        return proc

    def alive(self) -> int:
        if not ray.is_initialized():  # this test process watches the cluster as a driver
            ray.init(address=self.address, log_to_driver=False, logging_level="ERROR")
        return sum(bool(n["Alive"]) for n in ray.nodes())

    def wait_for_nodes(self, n: int) -> None:
        deadline = time.monotonic() + 150
        while self.alive() < n:
            assert time.monotonic() < deadline, self.log.read_text()[-3000:]
            time.sleep(1)

    def kill(self, proc: subprocess.Popen[bytes]) -> None:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)

    def close(self) -> None:
        if ray.is_initialized():
            ray.shutdown()
        for proc in reversed(self.nodes):  # a test cluster: no need for Ray's orderly stop
            self.kill(proc)
        shutil.rmtree(self.temp, ignore_errors=True)


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("ray")


def environ(work: Path, cache: str) -> dict[str, str]:
    return dict(
        os.environ,
        LONGVIL_CACHE_DIR=str(work / cache),
        RAY_USAGE_STATS_ENABLED="0",
        RAY_health_check_period_ms="500",
        RAY_health_check_failure_threshold="6",
        PYTHONPATH=str(REPO / "src"),
        OPENAI_API_KEY=API_KEY,  # each node's own environment holds the key, as on a cluster
    )


@pytest.fixture(scope="module")
def cluster(work: Path) -> Iterator[Cluster]:
    # every node's workers use a cache of their own: not the driver's
    c = Cluster(work, environ(work, "worker-cache"))
    try:
        c.add_worker()
        yield c
    finally:
        c.close()


def longvil(
    work: Path, *argv: str, cache: str = "driver-cache"
) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(BIN / "longvil"), *argv], capture_output=True, text=True,
                          env=environ(work, cache), timeout=400)  # fmt: skip


@pytest.fixture(scope="module")
def bench(work: Path) -> Path:
    root = work / "bench"
    done = longvil(work, "synth", "--out", str(root), *SYNTH)
    assert done.returncode == 0, done.stderr
    return root


@pytest.fixture(scope="module")
def local_pred(work: Path, bench: Path) -> Path:
    pred = work / "local"
    done = longvil(work, "bench", "run", "--data", str(bench), "--out", str(pred), "--no-progress",
                   cache="local-cache")  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert len(list(pred.glob("*/Result.json"))) == 6
    return pred


def ray_run(bench: Path, pred: Path, cluster: Cluster, *extra: str) -> list[str]:
    return ["bench", "run", "--data", str(bench), "--out", str(pred), "--no-progress",
            "--executor", "ray", "--ray-address", cluster.address, *extra]  # fmt: skip


def stable_files(pred: Path) -> dict[str, bytes]:
    out = {str(p.relative_to(pred)): p.read_bytes() for p in pred.rglob("*") if p.name in STABLE}
    out["scores.json"] = (pred / "scores.json").read_bytes()
    return out


def assert_same_predictions(pred: Path, ref: Path) -> None:
    folders = sorted(p.name for p in pred.iterdir() if p.is_dir())
    assert folders == sorted(p.name for p in ref.iterdir() if p.is_dir())
    assert stable_files(pred) == stable_files(ref)
    leftovers = [p for p in pred.rglob("*") if ".staging" in p.parts or p.name.endswith(".tmp")]
    assert leftovers == []


def frame_count(path: Path) -> int:
    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


def test_synth_on_ray_writes_the_same_benchmark(work: Path, bench: Path, cluster: Cluster) -> None:
    root = work / "synth-ray"
    done = longvil(work, "synth", "--out", str(root), *SYNTH, "--executor", "ray",
                   "--ray-address", cluster.address)  # fmt: skip
    assert done.returncode == 0, done.stderr
    files = sorted(p.relative_to(root) for p in root.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(bench) for p in bench.rglob("*") if p.is_file())
    videos = [f for f in files if f.suffix == ".mp4"]
    assert len(videos) == 6
    for f in files:
        if f.suffix == ".json":  # tasks, dwell files, the manifest: byte for byte
            assert (root / f).read_bytes() == (bench / f).read_bytes(), f
    for f in videos:
        assert frame_count(root / f) == frame_count(bench / f) > 0, f


def test_bench_run_on_ray_equals_the_local_pool(
    work: Path, bench: Path, local_pred: Path, cluster: Cluster
) -> None:
    pred = work / "ray"
    done = longvil(work, *ray_run(bench, pred, cluster))
    assert done.returncode == 0, done.stderr
    assert "6 run, 0 already finished, 0 failed" in done.stdout
    assert_same_predictions(pred, local_pred)


def test_the_drivers_cache_is_seeded_so_a_rerun_on_the_driver_is_free(
    work: Path, bench: Path, cluster: Cluster
) -> None:
    """A model-calling run (an OpenAI-compatible server on 127.0.0.1) with the video sent as
    bytes: the workers call the model and cache the replies in their own caches; the driver's
    cache is seeded from what they return, so the same video run on the driver calls nothing."""
    one = ["--limit", "1", "--condition", "clean", "--backoff", "0.01"]
    with ChatServer(responder) as server:
        model = ["--backend", "openai", "--base-url", server.url, *one]
        pred = work / "ray-openai"
        done = longvil(work, *ray_run(bench, pred, cluster, "--ray-data", "bytes", *model),
                       cache="seeded-cache")  # fmt: skip
        assert done.returncode == 0, done.stderr
        calls = len(server.requests)
        assert calls > 0 and f"{calls} model call(s)" in done.stdout
        assert Cache(work / "seeded-cache").count(VLM_NAMESPACE) == calls
        assert Cache(work / "worker-cache").count(VLM_NAMESPACE) >= calls

        again = longvil(work, "bench", "run", "--data", str(bench), "--out", str(work / "rerun"),
                        "--no-progress", *model, cache="seeded-cache")  # fmt: skip
        assert again.returncode == 0, again.stderr
        assert "0 model call(s)" in again.stdout and len(server.requests) == calls
    key = next(pred.glob("*/Result.json")).parent.name
    assert (pred / key / "Result.json").read_bytes() == (
        work / "rerun" / key / "Result.json"
    ).read_bytes()
    assert (pred / key / "program.py").read_bytes() == (
        work / "rerun" / key / "program.py"
    ).read_bytes()
    for p in pred.rglob("*"):
        if p.is_file():
            assert API_KEY.encode() not in p.read_bytes(), p


def test_a_worker_node_killed_mid_run(
    work: Path, bench: Path, local_pred: Path, cluster: Cluster
) -> None:
    """Videos sent as bytes (no shared filesystem assumed); the extra node dies with a sample
    on it.  Ray retries it on the head (or the sample is left to do and a rerun finishes it)."""
    pred = work / "ray-node-killed"
    argv = ray_run(bench, pred, cluster, "--ray-data", "bytes", "--max-inflight", "2")
    env = environ(work, "bytes-driver-cache")
    proc = subprocess.Popen([str(BIN / "longvil"), *argv], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    deadline = time.monotonic() + 300
    while not list(pred.glob("*/Result.json")):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.1)
    cluster.kill(cluster.nodes[1])
    out, err = proc.communicate(timeout=400)
    if proc.returncode != 0:  # the sample was lost for good: left to do, not recorded failed
        assert "the same command runs them" in out, err
        again = subprocess.run([str(BIN / "longvil"), *argv], env=env, capture_output=True,
                               text=True, timeout=400)  # fmt: skip
        assert again.returncode == 0, again.stderr
    assert_same_predictions(pred, local_pred)


def test_a_killed_driver_restarted_ends_as_an_uninterrupted_run(
    work: Path, bench: Path, local_pred: Path, cluster: Cluster
) -> None:
    pred = work / "ray-driver-killed"
    argv = [str(BIN / "longvil"), *ray_run(bench, pred, cluster)]
    env = environ(work, "driver-cache-2")
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + 300
    while len(list(pred.glob("*/Result.json"))) < 2:
        assert proc.poll() is None and time.monotonic() < deadline, "ended before the kill"
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    finished = len(list(pred.glob("*/Result.json")))
    assert 2 <= finished < 6
    done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=400)
    assert done.returncode == 0, done.stderr
    assert f"{finished} already finished" in done.stdout
    assert_same_predictions(pred, local_pred)
