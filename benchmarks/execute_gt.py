"""Ground-truth programs on the simulated Panda: how many execute and match the strict world?

Synthesises benchmarks (``longvil synth --out DIR --tasks N --seed S --no-render``) for each seed,
or reads ``--data ROOT``, runs every task's own program (``code``) with ``longvil.sim.execute``
(no video) and prints the share with ``ok`` and with ``matches_symbolic`` overall, by level and by
class, the failures by kind, and the placement error of objects left on the table.

    .venv/bin/python benchmarks/execute_gt.py --seeds 1,2,3 --tasks 30 --jobs 2 --json out.json
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from tqdm import tqdm


def _run(path: str) -> dict[str, Any]:
    from longvil.bench.dataset import load_task
    from longvil.sim.execute import execute_program, ground_truth_program

    task = load_task(path)
    res = execute_program(task, ground_truth_program(task))
    errs = []
    phys = res.physical.world_state().supports
    sym = res.symbolic.supports
    for name, s in sym.items():
        p = phys.get(name)
        if s.kind == "table" and p is not None and p.kind == "table" and not math.isnan(s.x):
            errs.append(math.hypot(p.x - s.x, p.y - s.y))
    return {
        "id": task.id,
        "path": path,
        "level": task.level,
        "class": task.task_class,
        "ok": res.ok,
        "matches": res.matches_symbolic,
        "errors": [e.to_json() for e in res.errors],
        "differences": res.differences,
        "actions": res.planned_actions,
        "sim_seconds": res.sim_seconds,
        "wall_seconds": res.wall_seconds,
        "table_errors": errs,
    }


def _synth(root: Path, seed: int, tasks: int) -> None:
    cmd = [
        sys.executable, "-m", "longvil.cli", "synth", "--out", str(root), "--tasks", str(tasks),
        "--seed", str(seed), "--no-render",
    ]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True)


def _share(rows: Sequence[dict[str, Any]], key: str) -> str:
    n = len(rows)
    k = sum(bool(r[key]) for r in rows)
    return f"{k}/{n} ({100 * k / n:.1f}%)" if n else "-"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--data", type=Path, action="append", help="benchmark root (repeatable)")
    ap.add_argument("--seeds", default="1,2,3", help="synthesise one benchmark per seed")
    ap.add_argument("--tasks", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", type=Path, help="write every task's result here")
    args = ap.parse_args(argv)

    from longvil.bench.dataset import load_benchmark

    tmp = tempfile.TemporaryDirectory(prefix="longvil-execute-gt-")
    roots: list[tuple[str, Path]] = []
    if args.data:
        roots = [(str(p), p) for p in args.data]
    else:
        for s in (int(v) for v in args.seeds.split(",") if v.strip()):
            root = Path(tmp.name) / f"seed{s}"
            _synth(root, s, args.tasks)
            roots.append((f"seed {s}", root))
    paths: list[tuple[str, str]] = []
    for label, root in roots:
        seen = set()
        for sample in load_benchmark(root):
            if sample.json_path in seen:
                continue
            seen.add(sample.json_path)
            paths.append((label, str(sample.json_path)))
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(_run, p): label for label, p in paths}
        for fut in tqdm(futures, desc="tasks", unit="task", file=sys.stderr):
            row = fut.result()
            row["benchmark"] = futures[fut]
            rows.append(row)
    wall = time.perf_counter() - t0

    print(f"{len(rows)} ground-truth programs from {len(roots)} benchmark(s), {wall:.0f} s wall")
    print(f"{'':24} {'ok':>18} {'matches_symbolic':>18}")
    print(f"{'all':24} {_share(rows, 'ok'):>18} {_share(rows, 'matches'):>18}")
    for key in ("benchmark", "level", "class"):
        groups: dict[Any, list[dict[str, Any]]] = defaultdict(list)
        for r in rows:
            groups[r[key]].append(r)
        for g in sorted(groups):
            name = f"{key} {g}"
            print(f"{name:24} {_share(groups[g], 'ok'):>18} {_share(groups[g], 'matches'):>18}")
    kinds = Counter(e["kind"] for r in rows for e in r["errors"])
    if kinds:
        print("errors by kind: " + ", ".join(f"{k} {v}" for k, v in kinds.most_common()))
    errs = [e for r in rows for e in r["table_errors"]]
    if errs:
        errs.sort()
        print(
            f"table positions vs the strict world: median {1000 * statistics.median(errs):.1f} mm, "
            f"95th percentile {1000 * errs[int(0.95 * (len(errs) - 1))]:.1f} mm, "
            f"max {1000 * errs[-1]:.1f} mm (n = {len(errs)})"
        )
    n_act = sum(r["actions"] for r in rows)
    sim = sum(r["sim_seconds"] for r in rows)
    print(f"{n_act} actions, {sim:.0f} simulated s ({sim / max(n_act, 1):.2f} s per action)")
    for r in rows:
        if not (r["ok"] and r["matches"]):
            first = r["errors"][0]["message"] if r["errors"] else "; ".join(r["differences"][:2])
            print(f"  FAIL {r['benchmark']} {r['id']}: {first}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1), encoding="utf-8")
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
