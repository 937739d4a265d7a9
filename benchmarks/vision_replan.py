"""Fast iteration on the vision backend's event and placement rules: track once, re-plan often.

The object tracking (``longvil.perception.tracking``) is most of the analysis time; the events
(``perception.events``) and the placement judgements (``perception.relations``, planned by
``perception.analysis.plan_events``) take milliseconds.  ``track`` analyses every video of a
benchmark once and stores its :class:`~longvil.perception.tracking.Tracking` (pickle) with the
ground truth; ``plan`` re-runs events + planning over the stored tracks with the code as it is
now and prints, per source and level × condition, how many videos GetPlan alone gets exactly
right (strict action lists equal; no reflection), then every wrong video as an edit script of
pick/place steps (what the ground truth has, what was planned instead).

    python benchmarks/vision_replan.py track --data S --out TRACKS
    python benchmarks/vision_replan.py plan TRACKS [TRACKS2 ...] [--diff]

Re-run ``track`` after changing the tracker or the detector; ``plan`` sees every other change.
These are development figures (analysis only); the benchmark's scores come from
``benchmarks/vision_results.py``.  The pickles hold no secrets but are tied to this code
version: they are a cache, not a format.
"""

from __future__ import annotations

import argparse
import difflib
import json
import pickle
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any


def _steps(actions: list[str]) -> list[str]:
    """Atomic actions grouped into pick + place steps (drawer actions stay alone)."""
    out: list[str] = []
    i = 0
    while i < len(actions):
        if actions[i].startswith("pick") and i + 1 < len(actions):
            out.append(f"{actions[i]} {actions[i + 1]}")
            i += 2
        else:
            out.append(actions[i])
            i += 1
    return out


def track(data: Path, out: Path) -> int:
    from tqdm import tqdm

    from longvil.bench.dataset import load_benchmark
    from longvil.perception.analysis import analyse
    from longvil.video.io import open_video

    out.mkdir(parents=True, exist_ok=True)
    samples = [s for s in load_benchmark(data) if s.has_video]
    for s in tqdm(samples, desc="tracking", unit="video"):
        dst = out / f"{s.task.id}_{s.condition}.pkl"
        if dst.exists():
            continue
        assert s.video is not None
        t0 = time.perf_counter()
        with open_video(s.video) as reader:
            a = analyse(str(s.video), reader, tuple(s.task.object_list), progress=False)
        record = {
            "tracking": a.tracking,
            "gt": list(s.task.action_sequences),
            "level": s.task.level,
            "condition": s.condition,
            "seconds": time.perf_counter() - t0,
        }
        tmp = dst.with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps(record))
        tmp.replace(dst)
    return 0


def plan(roots: list[Path], diff: bool) -> int:
    from longvil.perception.analysis import plan_events
    from longvil.perception.events import manipulation_events
    from longvil.perception.tracking import timed_by_hand

    right: dict[tuple[str, int, str], list[int]] = defaultdict(lambda: [0, 0])
    wrong: list[tuple[str, str, list[str]]] = []
    for root in roots:
        for f in sorted(root.glob("*.pkl")):
            rec: dict[str, Any] = pickle.loads(f.read_bytes())
            tr = rec["tracking"]
            # tracks stored before the drawer's events were timed by the hand get it here
            # (timing twice changes nothing)
            tr.drawer_events = timed_by_hand(tr)
            planned = plan_events(tr, manipulation_events(tr))
            pred = [str(a) for p in planned if p.step is not None for a in p.step.atomic()]
            key = (root.name, int(rec["level"]), str(rec["condition"]))
            right[key][1] += 1
            if pred == rec["gt"]:
                right[key][0] += 1
                continue
            gt, got = _steps(rec["gt"]), _steps(pred)
            ops = difflib.SequenceMatcher(a=gt, b=got, autojunk=False).get_opcodes()
            lines = [
                f"  {tag:7s} truth {json.dumps(gt[i1:i2])}  planned {json.dumps(got[j1:j2])}"
                for tag, i1, i2, j1, j2 in ops
                if tag != "equal"
            ]
            wrong.append((root.name, f.stem, lines))
    print("| tracks | level | condition | right | videos |")
    print("|---|---:|---|---:|---:|")
    for (name, level, cond), (k, n) in sorted(right.items()):
        print(f"| {name} | {level} | {cond} | {k} | {n} |")
    for name, stem, lines in wrong:
        print(f"{name} {stem}")
        if diff:
            print("\n".join(lines))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("track", help="analyse every video once and store its tracks")
    t.add_argument("--data", type=Path, required=True, help="benchmark root")
    t.add_argument("--out", type=Path, required=True, help="folder for the stored tracks")
    p = sub.add_parser("plan", help="re-plan stored tracks with the current rules")
    p.add_argument("tracks", type=Path, nargs="+", help="folders written by `track`")
    p.add_argument("--diff", action="store_true", help="print each wrong video's edit script")
    args = ap.parse_args(argv)
    if args.cmd == "track":
        return track(args.data, args.out)
    return plan(args.tracks, args.diff)


if __name__ == "__main__":
    sys.exit(main())
