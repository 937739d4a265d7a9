"""Throughput of ``longvil imitate --backend vision``: the real sample side by side with another
commit, and seconds per video by level and condition.

**The real sample** (``../shared`` or the copy in the package) is timed as a user meets it: the
command line ``python -m longvil.cli imitate VIDEO --task SAMPLE.json --out DIR --no-cache`` in a
fresh process (imports, decoding, tracking, the written files and pictures all count), ``--repeat``
times (default 5), and the median is reported with the range and the process's CPU seconds.  With
``--baseline-commit C`` the same command runs from commit ``C``'s source too — its tree exported
with ``git archive`` into a temporary folder, the process started with ``PYTHONPATH`` set to its
``src`` (the same interpreter and packages) — alternating the two runs so that a change in the
machine's load hits both alike; the table then gives both medians, their ratio, and whether both
produced the same actions.

    .venv/bin/python benchmarks/vision_speed.py --baseline-commit 7f32346      # ratio vs 7f32346
    .venv/bin/python benchmarks/vision_speed.py --data /path/to/synth_root --per-level 4

**A benchmark root** (``--data``): the full pipeline in this process on up to ``--per-level``
videos per level and condition, with no cache, and per level and condition the median wall time
per video, the video's length, their ratio, and the share of the object analysis.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _sample() -> tuple[Path, Path]:
    """(video, sample json) of the real LongVILBench sample."""
    from longvil.bench.dataset import load_benchmark
    from longvil.demo import real_sample_root

    s = load_benchmark(real_sample_root(), conditions=["clean"])[0]
    assert s.video is not None
    return s.video, s.json_path


@dataclass
class Run:
    wall_s: float
    cpu_s: float
    actions: list[str]


def _run_cli(src: Path, video: Path, task: Path, out: Path, extra: list[str]) -> Run:
    """One ``longvil imitate`` process from the source tree ``src``: wall and CPU seconds (the
    child's user + system time, from ``wait4``) and the actions it wrote."""
    env = dict(os.environ, PYTHONPATH=str(src), LONGVIL_CACHE_DIR=str(out.parent / "cache"))
    argv = [sys.executable, "-m", "longvil.cli", "imitate", str(video), "--task", str(task),
            "--out", str(out), "--no-cache", *extra]  # fmt: skip
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=out.parent
    )
    assert proc.stderr is not None
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        tail = err.decode("utf-8", "replace").strip().splitlines()[-3:]
        raise SystemExit(f"{src}: imitate failed (exit {proc.returncode}): {' | '.join(tail)}")
    plan = json.loads((out / "plan.json").read_text(encoding="utf-8"))
    return Run(wall, usage.ru_utime + usage.ru_stime, list(plan.get("action_sequences", [])))


def _export(commit: str, into: Path) -> Path:
    """Commit ``commit``'s tree, exported into ``into`` (the repository is left untouched)."""
    into.mkdir(parents=True)
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", "--format=tar", commit],
        check=True,
        capture_output=True,
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    src = into / "src"
    pkg = src / "longvil"
    if not ((pkg / "cli.py").is_file() or (pkg / "cli" / "__init__.py").is_file()):
        raise SystemExit(f"commit {commit} has no longvil command line (src/longvil/cli)")
    return src


def _which_longvil(src: Path) -> str:
    env = dict(os.environ, PYTHONPATH=str(src))
    code = "import longvil, pathlib; print(pathlib.Path(longvil.__file__).parent.parent)"
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    return res.stdout.strip()


def side_by_side(
    repeat: int, warmup: int, baseline: str | None, extra: list[str], tmp: Path
) -> str:
    video, task = _sample()
    trees: dict[str, Path] = {"this checkout": ROOT / "src"}
    if baseline is not None:
        trees[baseline] = _export(baseline, tmp / "baseline")
    for name, src in trees.items():
        found = _which_longvil(src)
        if Path(found).resolve() != src.resolve():
            raise SystemExit(f"{name}: python imports longvil from {found}, not {src}")
    runs: dict[str, list[Run]] = defaultdict(list)
    names = list(trees)
    for i in range(warmup + repeat):
        order = names if i % 2 == 0 else names[::-1]  # alternate who goes first
        for name in order:
            out = tmp / f"{len(runs[name])}-{i}-{names.index(name)}" / "out"
            out.parent.mkdir(parents=True)
            run = _run_cli(trees[name], video, task, out, extra)
            if i >= warmup:
                runs[name].append(run)
            print(f"  {name}: {run.wall_s:.2f} s wall, {run.cpu_s:.2f} s CPU", file=sys.stderr)
    lines = [
        f"real sample ({video.name}), `longvil imitate --no-cache {' '.join(extra)}`, "
        f"median of {repeat} (after {warmup} warm-up), alternating",
        "",
        "| source | median wall s | range | median CPU s | actions |",
        "|---|---:|---|---:|---|",
    ]
    reference = runs[names[0]][0].actions
    for name in names:
        xs = runs[name]
        walls = [r.wall_s for r in xs]
        same = all(r.actions == reference for r in xs)
        lines.append(
            f"| {name} | {statistics.median(walls):.2f} | {min(walls):.2f}–{max(walls):.2f} | "
            f"{statistics.median(r.cpu_s for r in xs):.2f} | "
            f"{len(xs[0].actions)}{'' if same else ' (differ)'} |"
        )
    if baseline is not None:
        new, old = runs[names[0]], runs[baseline]
        wall = statistics.median(r.wall_s for r in old) / statistics.median(r.wall_s for r in new)
        cpu = statistics.median(r.cpu_s for r in old) / statistics.median(r.cpu_s for r in new)
        lines += ["", f"speed-up over {baseline}: {wall:.2f}x wall, {cpu:.2f}x CPU"]
    return "\n".join(lines)


def _time_in_process(video: Path, objects: list[str], out: Path) -> tuple[float, float, float]:
    """(wall seconds, analysis seconds, video seconds) of one pipeline run in this process."""
    from longvil.agent.pipeline import Pipeline, imitate
    from longvil.config import PipelineConfig
    from longvil.video.io import open_video

    pipe = Pipeline(PipelineConfig(backend="vision", cache=False), progress=False)
    t0 = time.perf_counter()
    res = imitate(video, objects, out, pipeline=pipe)
    wall = time.perf_counter() - t0
    entry = next(e for e in res.trace.entries if e.role == "GetPlan")
    analysis = float(entry.evidence.get("seconds", 0.0)) if entry.evidence else 0.0
    with open_video(video) as r:
        length = r.frame_count / r.fps
    return wall, analysis, length


def by_level(data: Path, per_level: int, tmp: Path) -> str:
    from longvil.bench.dataset import load_benchmark

    rows: dict[tuple[str, str], list[tuple[float, float, float]]] = defaultdict(list)
    taken: dict[tuple[int, str], int] = defaultdict(int)
    for s in load_benchmark(data):
        key = (s.task.level, s.condition)
        if s.video is None or taken[key] >= per_level:
            continue
        taken[key] += 1
        out = tmp / f"{s.task.id}_{s.condition}"
        row = _time_in_process(s.video, list(s.task.object_list), out)
        rows[(f"level {s.task.level}", s.condition)].append(row)
        print(f"  {s.task.id} {s.condition}: {row[0]:.1f} s", file=sys.stderr)
    lines = [
        "| videos | condition | n | median s/video | range | video length s | wall/length | analysis share |",
        "|---|---|---:|---:|---|---:|---:|---:|",
    ]
    for (name, cond), xs in sorted(rows.items()):
        walls = [x[0] for x in xs]
        med = statistics.median(walls)
        length = statistics.median(x[2] for x in xs)
        share = statistics.median(x[1] / x[0] for x in xs if x[0] > 0)
        lines.append(
            f"| {name} | {cond} | {len(xs)} | {med:.1f} | {min(walls):.1f}–{max(walls):.1f} | "
            f"{length:.1f} | {med / length:.2f} | {share:.0%} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed runs of the real sample (5)")
    ap.add_argument("--warmup", type=int, default=1, help="untimed runs first, each source (1)")
    ap.add_argument(
        "--baseline-commit", metavar="C", help="also time commit C's source, alternating"
    )
    ap.add_argument(
        "--imitate-option",
        action="append",
        default=[],
        metavar="OPT",
        help="an extra option for both commands (repeatable), e.g. --imitate-option=--ablation=A",
    )
    ap.add_argument("--data", type=Path, help="also a benchmark root, by level (in process)")
    ap.add_argument("--per-level", type=int, default=3, help="videos per level and condition")
    args = ap.parse_args(argv)
    if args.repeat < 1 or args.warmup < 0:
        ap.error("--repeat must be at least 1 and --warmup at least 0")
    with tempfile.TemporaryDirectory(prefix="vision-speed-") as tmp:
        print(side_by_side(args.repeat, args.warmup, args.baseline_commit,
                           args.imitate_option, Path(tmp)))  # fmt: skip
        if args.data is not None:
            print()
            print(by_level(args.data, args.per_level, Path(tmp) / "levels"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
