"""Throughput of ``longvil imitate --backend vision``: seconds per video, by level and condition.

Runs the full pipeline (keyframes from hand speed, the vision backend's four roles, code
generation and reflection, the written files) in this process on every video of a benchmark root,
with no cache (each video is analysed from scratch), and prints per level and condition the median
and the range of the wall time per video, the video's own length and the ratio of the two, and how
much of the time the object analysis (tracking, events, placements) took.

    .venv/bin/python benchmarks/vision_speed.py --data /path/to/synth_root --per-level 4
    .venv/bin/python benchmarks/vision_speed.py            # the real LongVILBench sample only

The real sample (``../shared`` or the copy in the package) is always measured first.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path


def _sample_video() -> tuple[Path, list[str]]:
    from longvil.bench.dataset import load_benchmark
    from longvil.demo import real_sample_root

    root = real_sample_root()

    s = load_benchmark(root, conditions=["clean"])[0]
    return s.video, list(s.task.object_list)


def _time_one(video: Path, objects: list[str], out: Path) -> tuple[float, float, float]:
    """(wall seconds, analysis seconds, video seconds)."""
    from longvil.agent.pipeline import Pipeline, imitate
    from longvil.config import PipelineConfig
    from longvil.perception import backend

    backend.ANALYSES.clear()
    pipe = Pipeline(PipelineConfig(backend="vision", cache=False), progress=False)
    t0 = time.perf_counter()
    res = imitate(video, objects, out, pipeline=pipe)
    wall = time.perf_counter() - t0
    entry = next(e for e in res.trace.entries if e.role == "GetPlan")
    analysis = float(entry.evidence.get("seconds", 0.0)) if entry.evidence else 0.0
    from longvil.video.io import open_video

    with open_video(video) as r:
        length = r.frame_count / r.fps
    return wall, analysis, length


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, help="a benchmark root (e.g. from longvil synth)")
    ap.add_argument("--per-level", type=int, default=3, help="videos per level and condition")
    ap.add_argument("--repeat", type=int, default=1, help="runs of the real sample")
    args = ap.parse_args(argv)

    rows: dict[tuple[str, str], list[tuple[float, float, float]]] = defaultdict(list)
    with tempfile.TemporaryDirectory() as tmp:
        video, objects = _sample_video()
        for i in range(args.repeat):
            rows[("real sample (L2)", "clean")].append(
                _time_one(video, objects, Path(tmp) / f"real{i}")
            )
        if args.data is not None:
            from longvil.bench.dataset import load_benchmark

            samples = load_benchmark(args.data)
            taken: dict[tuple[int, str], int] = defaultdict(int)
            for s in samples:
                key = (s.task.level, s.condition)
                if s.video is None or taken[key] >= args.per_level:
                    continue
                taken[key] += 1
                out = Path(tmp) / f"{s.task.id}_{s.condition}"
                rows[(f"level {s.task.level}", s.condition)].append(
                    _time_one(s.video, list(s.task.object_list), out)
                )
                print(f"  {s.task.id} {s.condition}: {rows[(f'level {s.task.level}', s.condition)][-1][0]:.1f} s",
                      file=sys.stderr)  # fmt: skip
    print(
        "| videos | condition | n | median s/video | range | video length s | wall/length | analysis share |"
    )
    print("|---|---|---:|---:|---|---:|---:|---:|")
    for (name, cond), xs in sorted(rows.items()):
        walls = [x[0] for x in xs]
        med = statistics.median(walls)
        length = statistics.median(x[2] for x in xs)
        share = statistics.median(x[1] / x[0] for x in xs if x[0] > 0)
        print(
            f"| {name} | {cond} | {len(xs)} | {med:.1f} | {min(walls):.1f}–{max(walls):.1f} | "
            f"{length:.1f} | {med / length:.2f} | {share:.0%} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
