"""``bench run`` on the local pool and on Ray with 1 and 2 worker nodes: wall time, per-video
cost, and whether the predictions are the same (docs/scale.md).

Renders (once) a small synthetic benchmark, then runs the vision backend over it with
``--executor local --jobs 1``, ``--jobs 2``, and ``--executor ray`` on a local Ray cluster of
one, then two, nodes of one CPU each (``ray start --block`` subprocesses on 127.0.0.1, stopped at
the end).  Every run starts from an empty ``PRED`` and an empty cache.  Prints a Markdown table
and the load average it ran under (the machine is shared: say so next to the numbers).

    .venv/bin/python benchmarks/ray_scaling.py [--tasks 3] [--size 160x96] [--fps 8] [--work DIR]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _results_hash(pred: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(pred.glob("*/Result.json")):
        h.update(p.parent.name.encode() + b"\0" + p.read_bytes())
    h.update((pred / "scores.json").read_bytes())
    return h.hexdigest()[:12]


def _longvil(argv: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([str(BIN / "longvil"), *argv], env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


class _Nodes:
    def __init__(self, temp: Path, env: dict[str, str]) -> None:
        self.port = _free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.temp, self.env = temp, env
        self.procs: list[subprocess.Popen[bytes]] = []

    def add(self) -> float:
        t0 = time.perf_counter()
        extra = (
            [f"--address={self.address}"]
            if self.procs
            else ["--head", f"--port={self.port}", f"--temp-dir={self.temp}",
                  "--include-dashboard=false"]
        )  # fmt: skip
        self.procs.append(
            subprocess.Popen(
                [
                    str(BIN / "ray"),
                    "start",
                    "--block",
                    "--num-cpus=1",
                    "--num-gpus=0",
                    "--node-ip-address=127.0.0.1",
                    "--object-store-memory=80000000",
                    "--disable-usage-stats",
                    *extra,
                ],
                env=self.env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
        )
        import ray

        while True:
            try:
                if not ray.is_initialized():
                    ray.init(address=self.address, log_to_driver=False, logging_level="ERROR")
                if sum(bool(n["Alive"]) for n in ray.nodes()) >= len(self.procs):
                    return time.perf_counter() - t0
            except ConnectionError:
                pass
            time.sleep(0.5)

    def close(self) -> None:
        import ray

        if ray.is_initialized():
            ray.shutdown()
        for p in reversed(self.procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in self.procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", type=int, default=3)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--size", default="160x96")
    ap.add_argument("--fps", default="8")
    ap.add_argument("--work", type=Path, help="keep the runs here (default: a temporary folder)")
    args = ap.parse_args(argv)
    work = args.work or Path(tempfile.mkdtemp(prefix="longvil-scale-"))
    temp = Path(tempfile.mkdtemp(prefix="lvray", dir="/tmp"))
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0", LONGVIL_CACHE_DIR=str(work / "cache"))
    data = work / "bench"
    if not data.is_dir():
        subprocess.run(
            [str(BIN / "longvil"), "synth", "--out", str(data), "--tasks", str(args.tasks),
             "--seed", str(args.seed), "--levels", "1", "--size", args.size, "--fps", args.fps],
            env=env, check=True, capture_output=True,
        )  # fmt: skip
    videos = len(list(data.rglob("*.mp4")))
    rows: list[tuple[str, int, float, str]] = []
    load = [os.getloadavg()[0]]

    def run(name: str, cpus: int, extra: list[str]) -> None:
        pred = work / name.replace(" ", "-").replace(",", "")
        shutil.rmtree(pred, ignore_errors=True)
        shutil.rmtree(work / "cache", ignore_errors=True)
        seconds = _longvil(
            ["bench", "run", "--data", str(data), "--out", str(pred), "--no-progress", *extra], env
        )
        rows.append((name, cpus, seconds, _results_hash(pred)))
        load.append(os.getloadavg()[0])
        print(f"{name}: {seconds:.1f} s", file=sys.stderr, flush=True)

    run("local, --jobs 1", 1, ["--jobs", "1"])
    run("local, --jobs 2", 2, ["--jobs", "2"])
    nodes = _Nodes(temp, env)
    try:
        started = [nodes.add()]
        run("ray, 1 node", 1, ["--executor", "ray", "--ray-address", nodes.address])
        started.append(nodes.add())
        run("ray, 2 nodes", 2, ["--executor", "ray", "--ray-address", nodes.address])
    finally:
        nodes.close()
        shutil.rmtree(temp, ignore_errors=True)
    base = rows[0][2]
    print(f"{videos} videos ({args.tasks} tasks x clean, complex; {args.size}, {args.fps} fps); "
          f"vision backend: 0 model calls, $0 per video in every row")  # fmt: skip
    print(f"Ray nodes took {started[0]:.0f} s (head) and {started[1]:.0f} s (second) to start")
    print(f"load average (1 min) during the runs: {min(load):.1f}–{max(load):.1f} on "
          f"{os.cpu_count()} cores\n")  # fmt: skip
    print("| executor | CPUs | wall s | s / video | CPU·s / video | speed-up | results |")
    print("|---|---|---|---|---|---|---|")
    for name, cpus, s, digest in rows:
        print(f"| {name} | {cpus} | {s:.1f} | {s / videos:.1f} | {s * cpus / videos:.1f} | "
              f"{base / s:.2f}× | `{digest}` |")  # fmt: skip
    same = len({r[3] for r in rows}) == 1
    print(f"\nsame Result.json and scores.json bytes in every row: {'yes' if same else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
