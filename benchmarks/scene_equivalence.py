"""Is a refactor of the scene modules behaviour-neutral?  Dump the vision backend's analysis of a
few videos, before and after, and compare.

The videos: the real LongVILBench sample (``../shared``, skipped when absent) and rendered
synthetic videos from ``tests/fixtures/synthetic`` (a clean and a complex level-2 task, and the
drawer-untouched complex clip).  For each, :meth:`SceneAnalysis.describe` (tracking, events,
placements, steps, notes — everything but the wall time) is written to one JSON file.

    .venv/bin/python benchmarks/scene_equivalence.py --out /tmp/before.json   # on the old commit
    .venv/bin/python benchmarks/scene_equivalence.py --out /tmp/after.json --compare /tmp/before.json

With ``--compare`` the exit status is 0 when every video's analysis is identical, 1 otherwise
(the first differing video and key path are printed).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SYNTH = ROOT / "tests" / "fixtures" / "synthetic"


def _videos() -> list[tuple[str, Path, tuple[str, ...]]]:
    """(label, video, object list) of the videos compared."""
    from longvil.jsonio import read_json

    out: list[tuple[str, Path, tuple[str, ...]]] = []
    sample = (
        ROOT.parent / "shared" / "longvilbench_sample" / "level2" / "level2_6_blockmanipulation_5"
    )
    video = sample / "level2_6_blockmanipulation_5_clean.mp4"
    if video.is_file():
        task = read_json(sample / "level2_6_blockmanipulation_5.json")
        out.append(("real_sample", video, tuple(task["object_list"])))
    for stem, cond in (
        ("level2_8_tabletopcleanup_2", "clean"),
        ("level2_5_vegetablesorting_1", "complex"),
    ):
        task = read_json(SYNTH / f"{stem}.json")
        out.append((f"{stem}_{cond}", SYNTH / f"{stem}_{cond}.mp4", tuple(task["object_list"])))
    drawer = ("tomato", "chili", "blue box", "drawer", "carrot", "eggplant")
    out.append(("drawer_untouched_complex", SYNTH / "drawer_untouched_complex.mp4", drawer))
    return out


def dump() -> dict[str, Any]:
    from longvil.perception.analysis import analyse
    from longvil.video.io import open_video

    result: dict[str, Any] = {}
    for label, video, objects in _videos():
        with open_video(video) as r:
            described = analyse(str(video), r, objects, progress=False).describe()
        described.pop("seconds", None)
        result[label] = described
        print(f"{label}: {len(described['events'])} events", file=sys.stderr)
    return result


def first_difference(a: Any, b: Any, path: str = "") -> str | None:
    """The key path of the first difference between two JSON values, or ``None``."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}/{k} (only in {'after' if k in a else 'before'})"
            d = first_difference(a[k], b[k], f"{path}/{k}")
            if d is not None:
                return d
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return f"{path} (length {len(b)} → {len(a)})"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            d = first_difference(x, y, f"{path}[{i}]")
            if d is not None:
                return d
        return None
    return None if a == b else f"{path} ({b!r} → {a!r})"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True, help="where to write the analyses (JSON)")
    ap.add_argument("--compare", type=Path, help="an earlier --out file to compare with")
    args = ap.parse_args(argv)
    now = dump()
    args.out.write_text(json.dumps(now, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    if args.compare is None:
        return 0
    before = json.loads(args.compare.read_text(encoding="utf-8"))
    for label in sorted(set(now) | set(before)):
        diff = first_difference(now.get(label), before.get(label), label)
        if diff is not None:
            print(f"DIFFERENT: {diff}")
            return 1
    print(f"identical: {', '.join(sorted(now))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
