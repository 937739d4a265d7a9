"""Is the object tracker's output unchanged?  A check for behaviour-neutral refactors.

Runs :func:`longvil.perception.analysis.analyse` on the real LongVILBench sample (``../shared``,
else the copy the package ships) and on the rendered regression videos of
``tests/fixtures/synthetic``, and writes, per video, ``SceneAnalysis.describe()`` (its wall time
left out) together with the tracker's full record: every rest (frames, origin, footprint box and
area), departure, drawer reading and event, and a digest of the hand track and the per-frame
contacts.  Run it before a change and after it, and compare the two files:

    .venv/bin/python benchmarks/tracker_equivalence.py --out /tmp/before.json
    ... change the tracker ...
    .venv/bin/python benchmarks/tracker_equivalence.py --out /tmp/after.json
    cmp /tmp/before.json /tmp/after.json && echo identical

``--quick`` analyses only the real sample and two rendered videos (about a minute on one core).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SYNTH = ROOT / "tests" / "fixtures" / "synthetic"

#: rendered regression videos and their object lists (as tests/perception use them)
VIDEOS: list[tuple[str, tuple[str, ...]]] = [
    ("level2_8_tabletopcleanup_2_clean.mp4", ()),
    ("level2_5_vegetablesorting_1_complex.mp4", ()),
    (
        "drawer_untouched_complex.mp4",
        ("tomato", "chili", "blue box", "drawer", "carrot", "eggplant"),
    ),
    (
        "put_down_under_the_hand_clean.mp4",
        ("chili", "banana", "eggplant", "corn", "white bowl", "drawer", "tomato"),
    ),
    (
        "drawer_hidden_by_the_arm_clean.mp4",
        ("chili", "drawer", "carrot", "white bowl", "tomato", "banana", "eggplant"),
    ),
    (
        "moved_nearby_complex.mp4",
        (
            "blue hexagonalprism",
            "green cuboid",
            "red cylinder",
            "purple triangularprism",
            "orange cube",
        ),
    ),
    (
        "same_colour_handed_back_to_back_clean.mp4",
        ("chili", "corn", "tomato", "eggplant", "white bowl", "banana"),
    ),
]
QUICK = {"level2_8_tabletopcleanup_2_clean.mp4", "moved_nearby_complex.mp4"}


def _objects_of(video: str) -> tuple[str, ...]:
    """The object list of a rendered task video, from its task file beside it."""
    stem = video.rsplit("_", 1)[0]
    data = json.loads((SYNTH / f"{stem}.json").read_text())
    return tuple(data["object_list"])


def _box(b: Any) -> list[int]:
    return [int(b.x0), int(b.y0), int(b.x1), int(b.y1), int(b.area)]


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _record(a: Any) -> dict[str, Any]:
    import numpy as np

    tr = a.tracking
    out = a.describe()
    out.pop("seconds", None)
    out["tracks"] = {
        name: {
            "state": t.state,
            "rests": [
                [
                    r.start,
                    r.confirmed,
                    r.end,
                    r.origin,
                    r.touched_since,
                    _box(r.blob),
                    _box(r.first),
                ]
                for r in t.rests
            ],
        }
        for name, t in tr.tracks.items()
    }
    out["departures"] = [[d.obj, d.frame, d.touched, d.rest.confirmed] for d in tr.departures]
    out["drawer_readings"] = [[r.frame, r.bottom] for r in tr.drawer_readings]
    out["drawer_events"] = [
        [e.op, e.start, e.end, e.before, e.after, e.timed_by] for e in tr.drawer_events
    ]
    out["drawer_boxes"] = {k: list(v) for k, v in sorted(tr.drawer_boxes.items())}
    out["hand_tip"] = _digest(np.ascontiguousarray(tr.hand_tip).tobytes())
    out["hand_area"] = _digest(np.ascontiguousarray(tr.hand_area).tobytes())
    out["touching"] = {n: _digest(np.packbits(v).tobytes()) for n, v in sorted(tr.touching.items())}
    return out


def _analyse(video: Path, objects: tuple[str, ...]) -> dict[str, Any]:
    from longvil.perception.analysis import analyse
    from longvil.video.io import open_video

    with open_video(video) as r:
        return _record(analyse(str(video), r, objects, progress=False))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="JSON file to write")
    ap.add_argument("--quick", action="store_true", help="the sample and two rendered videos")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "src"))
    from longvil.bench.dataset import load_benchmark
    from longvil.demo import real_sample_root

    sample = load_benchmark(real_sample_root(), conditions=["clean"])[0]
    assert sample.video is not None
    results: dict[str, Any] = {
        "real_sample": _analyse(sample.video, tuple(sample.task.object_list)),
    }
    for name, objects in VIDEOS:
        if args.quick and name not in QUICK:
            continue
        results[name] = _analyse(SYNTH / name, objects or _objects_of(name))
        print(f"{name}: {len(results[name]['events'])} events", file=sys.stderr)
    args.out.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
