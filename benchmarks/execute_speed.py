"""Speed of the simulated Panda: simulated seconds per action and wall seconds, side by side.

Runs the ground-truth programs of a small synthetic benchmark (``longvil synth --no-render``)
one after the other in this process, without a video (``--video`` also renders one at
320x180, 15 fps, to show its cost), and prints per program and as medians: actions, simulated
seconds, wall seconds, simulated and wall seconds per action, and the real-time factor.

    .venv/bin/python benchmarks/execute_speed.py --tasks 6 --seed 7
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--tasks", type=int, default=6, help="programs to run (default 6)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--levels", default="1,2", help="synthetic levels (default 1,2)")
    ap.add_argument("--video", action="store_true", help="also render each run's video")
    args = ap.parse_args(argv)

    from longvil.bench.dataset import load_benchmark
    from longvil.sim.execute import execute_program, ground_truth_program

    with tempfile.TemporaryDirectory(prefix="longvil-execute-speed-") as tmp:
        root = Path(tmp) / "bench"
        subprocess.run(
            [sys.executable, "-m", "longvil.cli", "synth", "--out", str(root), "--tasks",
             str(args.tasks), "--seed", str(args.seed), "--levels", args.levels, "--no-render"],
            check=True, capture_output=True,
        )  # fmt: skip
        tasks = {s.json_path: s.task for s in load_benchmark(root)}
        rows = []
        print(f"{'task':34} {'actions':>7} {'sim s':>7} {'wall s':>7} {'sim/act':>8} "
              f"{'wall/act':>8} {'x real time':>11}  ok/match")  # fmt: skip
        for task in list(tasks.values())[: args.tasks]:
            video = Path(tmp) / f"{task.id}.mp4" if args.video else None
            res = execute_program(task, ground_truth_program(task), video=video,
                                  size=(320, 180), fps=15.0)  # fmt: skip
            n = max(res.planned_actions, 1)
            row = (res.sim_seconds / n, res.wall_seconds / n, res.sim_seconds / res.wall_seconds)
            rows.append(row)
            print(
                f"{task.id:34} {res.planned_actions:7d} {res.sim_seconds:7.1f} "
                f"{res.wall_seconds:7.1f} {row[0]:8.2f} {row[1]:8.2f} {row[2]:11.1f}  "
                f"{str(res.ok).lower()}/{str(res.matches_symbolic).lower()}"
            )
    med = [statistics.median(r[i] for r in rows) for i in range(3)]
    print(
        f"median over {len(rows)} programs: {med[0]:.2f} simulated s per action, "
        f"{med[1]:.2f} wall s per action, {med[2]:.1f}x real time"
        + (" (with video)" if args.video else " (no video)")
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
