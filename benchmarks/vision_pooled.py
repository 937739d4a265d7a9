"""Pool several held-out seeds' ``vision_results.py`` outputs and check them against targets.

Reads ``OUT/results.json`` of each folder given, pools every sample of the chosen mode (strict by
default), and prints EMA per condition × level × ablation with the videos counted, then each
target cell (ablation D) as met or missed, and whether D ≥ A in every cell.  The default
targets are issue I's: clean ≥ 1.0 / 0.85 / 0.75 and complex ≥ 0.925 / 0.85 / 0.75 for levels
1 / 2 / 3.  Exit status 0 when every target holds, 1 otherwise.

    .venv/bin/python benchmarks/vision_pooled.py res4141 res5252
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

TARGETS: dict[str, tuple[float, float, float]] = {
    "clean": (1.0, 0.85, 0.75),
    "complex": (0.925, 0.85, 0.75),
}
LEVELS = (1, 2, 3)


def _pooled(folders: list[Path], mode: str) -> dict[str, dict[tuple[str, int], list[float]]]:
    """ablation → (condition, level) → EMA of every scored sample of every folder."""
    out: dict[str, dict[tuple[str, int], list[float]]] = defaultdict(lambda: defaultdict(list))
    for folder in folders:
        data: dict[str, Any] = json.loads((folder / "results.json").read_text(encoding="utf-8"))
        for ablation, by_mode in data.items():
            for s in by_mode[mode]["samples"]:
                if s.get("EMA") is not None:
                    out[ablation][(s["condition"], int(s["level"]))].append(float(s["EMA"]))
    return out


def _mean(values: list[float]) -> float | None:
    return sum(values) / len(values) if values else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="vision_results.py --out folders")
    ap.add_argument("--mode", default="strict", choices=("strict", "official"))
    args = ap.parse_args(argv)

    pooled = _pooled(args.folders, args.mode)
    names = ", ".join(f.name for f in args.folders)
    print(f"**{args.mode} EMA pooled over {names}** (videos per cell in brackets)\n")
    print("| condition | ablation | L1 | L2 | L3 |")
    print("|---|---|---:|---:|---:|")
    for cond in TARGETS:
        for ab in sorted(pooled):
            cells = []
            for level in LEVELS:
                v = pooled[ab][(cond, level)]
                m = _mean(v)
                cells.append("–" if m is None else f"{m:.3f} ({len(v)})")
            print(f"| {cond} | {ab} | {' | '.join(cells)} |")
    ok = True
    print()
    if "D" in pooled:
        for cond, targets in TARGETS.items():
            for level, target in zip(LEVELS, targets, strict=True):
                m = _mean(pooled["D"][(cond, level)])
                met = m is not None and m >= target - 1e-9
                ok &= met
                got = "–" if m is None else f"{m:.3f}"
                print(
                    f"- {cond} L{level}: D {got} vs target {target:.3f}: {'met' if met else 'MISSED'}"
                )
    if "A" in pooled and "D" in pooled:
        worse = [
            f"{cond} L{level}"
            for cond in TARGETS
            for level in LEVELS
            if (_mean(pooled["D"][(cond, level)]) or 0.0)
            < (_mean(pooled["A"][(cond, level)]) or 0.0)
        ]
        ok &= not worse
        print("- D >= A in every cell" if not worse else f"- D < A in: {', '.join(worse)}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
