"""The vision backend's scores on a benchmark, by level, condition and ablation (A–D).

For every video the four ablation presets run one after the other in this process; each run
analyses the video afresh (the backend keeps its analysis for one run only, and takes its
keyframes from it: no hand-speed pass).  Each ablation's predictions go to
``OUT/<ablation>/<id>_<condition>/`` exactly as ``longvil bench run --backend vision --ablation X
--out OUT/X`` writes them (same sample function, staging and ``failure.json``; finished samples
are skipped, so a killed run can be started again), and each folder is a valid input of
``longvil eval`` and ``longvil report``.  At the end it prints strict (and official) EMA / FSA /
SMS per level × condition × ablation as Markdown, and writes ``OUT/results.md`` and
``OUT/results.json``.

    .venv/bin/longvil synth --out /tmp/heldout --tasks 60 --seed 555 --condition all
    .venv/bin/python benchmarks/vision_results.py --data /tmp/heldout --out /tmp/heldout_pred
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

ABLATIONS = ("A", "B", "C", "D")


def _table(evals: dict[str, Any], mode: str) -> str:
    from longvil.bench.metrics import aggregate

    lines = [
        f"**{mode}** (EMA / FSA / SMS; n = scored videos)",
        "",
        "| condition | ablation | L1 EMA | L1 FSA | L1 SMS | L2 EMA | L2 FSA | L2 SMS "
        "| L3 EMA | L3 FSA | L3 SMS | all EMA | n |",
        "|---|---|" + "---:|" * 11,
    ]
    for cond in ("clean", "complex"):
        for ab in ABLATIONS:
            ev = evals.get(ab)
            if ev is None:
                continue
            scores = [s for s in ev[mode].samples if s.condition == cond]
            if not scores:
                continue
            cells: list[str] = []
            for level in (1, 2, 3):
                agg = aggregate([s for s in scores if s.level == level], mode)  # type: ignore[arg-type]
                for k in ("EMA", "FSA", "SMS"):
                    cells.append("–" if agg[k] is None else f"{agg[k]:.3f}")
            tot = aggregate(scores, mode)  # type: ignore[arg-type]
            ema = "–" if tot["EMA"] is None else f"{tot['EMA']:.3f}"
            lines.append(f"| {cond} | {ab} | {' | '.join(cells)} | {ema} | {tot['n']} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, required=True, help="benchmark root")
    ap.add_argument("--out", type=Path, required=True, help="folder for the four prediction roots")
    ap.add_argument("--cache-dir", type=Path, help="keyframe cache (default OUT/cache)")
    ap.add_argument("--ablations", default=",".join(ABLATIONS))
    ap.add_argument("--shard", default="0/1", metavar="I/N", help="run every N-th video from I")
    ap.add_argument("--score-only", action="store_true", help="only score what is on disk")
    args = ap.parse_args(argv)

    from tqdm import tqdm

    from longvil.bench.dataset import load_benchmark
    from longvil.bench.metrics import evaluate
    from longvil.bench.runner import run_sample, sample_state, write_run_record
    from longvil.config import PipelineConfig
    from longvil.methods import MethodSample

    ablations = [a.strip() for a in args.ablations.split(",") if a.strip()]
    cache = args.cache_dir or (args.out / "cache")
    samples = [s for s in load_benchmark(args.data) if s.has_video]
    i, n = (int(v) for v in args.shard.split("/"))
    mine = samples[i::n]
    configs = {
        ab: PipelineConfig(backend="vision", ablation=ab, cache_dir=cache) for ab in ablations
    }
    fns = {ab: MethodSample("longvil", cfg) for ab, cfg in configs.items()}
    for ab, cfg in configs.items():
        record = {
            "method": "longvil",
            "method_details": fns[ab].details,
            "data": str(args.data),
            "pipeline": cfg.model_dump(mode="json"),
        }
        write_run_record(args.out / ab, record, None)
    seconds: dict[str, list[float]] = defaultdict(list)
    if not args.score_only:
        for s in tqdm(mine, desc="videos", unit="video", file=sys.stderr):
            for ab in configs:
                root = args.out / ab
                if sample_state(root, s.key) != "todo":
                    continue
                t0 = time.perf_counter()
                outcome = run_sample(fns[ab], s, root)
                seconds[ab].append(time.perf_counter() - t0)
                if not outcome.ok:
                    print(f"{s.key} ({ab}) failed: {outcome.error}", file=sys.stderr)
    evals: dict[str, Any] = {}
    for ab in ablations:
        root = args.out / ab
        staging = root / ".staging"
        if staging.is_dir() and not any(staging.iterdir()):
            staging.rmdir()
        evals[ab] = {m: evaluate(samples, root, m, name=ab) for m in ("strict", "official")}
    text = "\n\n".join(_table(evals, m) for m in ("strict", "official"))
    print(text)
    if seconds:
        print("\nseconds per video (this run): " + ", ".join(
            f"{ab} median {sorted(v)[len(v) // 2]:.1f}" for ab, v in seconds.items() if v
        ))  # fmt: skip
    (args.out / "results.md").write_text(text + "\n", encoding="utf-8")
    json_out = {ab: {m: e.to_json() for m, e in ev.items()} for ab, ev in evals.items()}
    (args.out / "results.json").write_text(json.dumps(json_out, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
