"""Keyframe recall on synthetic demonstrations: do the hand-speed keyframes find the planned dwells?

Generates a synthetic benchmark (``longvil synth``), runs the keyframe extractor of
``longvil keyframes`` (``longvil.video.keyframes.extract_keyframes``, skin tracker) on every
rendered video, and counts a planned grasp or release dwell as *found* when a keyframe (before
completion) lies within ±TOL frames of its span.  Prints recall per condition (the acceptance
target is ≥ 90 % in both) and the share of keyframes that are near no dwell.

    .venv/bin/python benchmarks/keyframe_recall.py --tasks 20 --seed 11 --jobs 2

Without ``longvil.video.keyframes`` (issue B not merged), ``--tracker fallback`` measures with a
stand-in written here — skin-chromaticity mask, distal end of the largest blob, the same speed
pipeline (Gaussian σ = 5 frames, local minima, 15-frame separation) — and says so.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np


def _fallback_keyframes(video: Path) -> list[int]:
    """Stand-in for issue B's extractor (used only when it is absent)."""
    import imageio.v2 as imageio
    from scipy.ndimage import gaussian_filter1d, label

    reader = imageio.get_reader(str(video))
    pos: list[tuple[float, float] | None] = []
    for frame in reader:
        f = frame[::2, ::2].astype(np.float32)
        s = f.sum(axis=2) + 1e-6
        r, g = f[..., 0] / s, f[..., 1] / s
        b = 1 - r - g
        mask = (s > 100) & (r - g > 0.035) & (g > 0.26) & (g < 0.37) & (b > 0.1) & (r < 0.62)
        lab, n = label(mask)
        if n == 0:
            pos.append(None)
            continue
        sizes = np.bincount(lab.ravel())[1:]
        k = int(np.argmax(sizes)) + 1
        if sizes[k - 1] < 0.001 * mask.size:
            pos.append(None)
            continue
        ys, xs = np.nonzero(lab == k)
        far = ys >= np.percentile(ys, 70)  # the arm enters from the top: the hand is its lower end
        pos.append((float(xs[far].mean()), float(ys[far].mean())))
    reader.close()
    p = np.array([q if q is not None else (math.nan, math.nan) for q in pos])
    v = np.linalg.norm(np.diff(p, axis=0), axis=1)
    ok = np.isfinite(v)
    if ok.sum() < 2:
        return []
    idx = np.arange(len(v))
    v = np.interp(idx, idx[ok], v[ok])
    v = gaussian_filter1d(v, 5.0)
    minima = [i for i in range(1, len(v) - 1) if v[i] <= v[i - 1] and v[i] < v[i + 1]]
    kept: list[int] = []
    for m in minima:
        if not kept or m - kept[-1] >= 15:
            kept.append(m)
    return kept


def _keyframes(video: Path, condition: str, tracker: str) -> list[int]:
    if tracker == "fallback":
        return _fallback_keyframes(video)
    from longvil.video.keyframes import KeyframeParams, extract_keyframes

    params = KeyframeParams(condition=condition)
    result = extract_keyframes(video, hands=tracker, params=params, keep_thumbnails=False)
    return list(result.keyframes)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", type=int, default=20)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--tol", type=int, default=5, help="frames either side of a dwell")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--tracker", default="skin", help="skin | auto | mediapipe | fallback")
    ap.add_argument("--out", type=Path, default=None, help="keep the benchmark here")
    ap.add_argument("--json", type=Path, default=None, help="write per-video results")
    args = ap.parse_args(argv)
    if args.tracker != "fallback":
        try:
            import longvil.video.keyframes  # noqa: F401
        except ImportError:
            print(
                "longvil.video.keyframes is not installed (issue B); rerun with --tracker fallback",
                file=sys.stderr,
            )
            return 2

    from longvil.bench.synth.generate import SynthOptions, generate

    w, h = (int(t) for t in args.size.split("x"))
    tmp = None
    root = args.out
    if root is None:
        tmp = tempfile.TemporaryDirectory(prefix="kf-recall-")
        root = Path(tmp.name)
    t0 = time.perf_counter()
    result = generate(
        SynthOptions(out=root, tasks=args.tasks, seed=args.seed, size=(w, h), jobs=args.jobs)
    )
    t_render = time.perf_counter() - t0
    rows: list[dict[str, Any]] = []
    for v in result.videos:
        video = Path(v.path)
        side = json.loads(video.with_name(video.stem + ".dwells.json").read_text())
        kf = _keyframes(video, v.condition, args.tracker)
        dwells = side["dwells"]
        found = [any(d["start"] - args.tol <= k <= d["end"] + args.tol for k in kf) for d in dwells]
        near = [any(d["start"] - args.tol <= k <= d["end"] + args.tol for d in dwells) for k in kf]
        rows.append(
            {
                "id": v.id,
                "condition": v.condition,
                "dwells": len(dwells),
                "found": int(sum(found)),
                "keyframes": len(kf),
                "stray": int(len(kf) - sum(near)),
                "missed": [d["frame"] for d, f in zip(dwells, found, strict=True) if not f],
            }
        )
    print(
        f"keyframe recall (±{args.tol} frames of a planned dwell), tracker {args.tracker}, "
        f"{args.tasks} tasks, seed {args.seed}, {w}x{h}; rendering took {t_render:.0f} s"
    )
    print(
        f"{'condition':<10}{'videos':>7}{'dwells':>8}{'found':>7}{'recall':>8}"
        f"{'median/video':>14}{'worst':>7}{'stray kf':>10}"
    )
    for cond in ("clean", "complex"):
        sel = [r for r in rows if r["condition"] == cond]
        if not sel:
            continue
        d = sum(r["dwells"] for r in sel)
        f = sum(r["found"] for r in sel)
        per = [r["found"] / r["dwells"] for r in sel if r["dwells"]]
        kfs = sum(r["keyframes"] for r in sel)
        stray = sum(r["stray"] for r in sel)
        print(
            f"{cond:<10}{len(sel):>7}{d:>8}{f:>7}{f / max(d, 1):>8.3f}"
            f"{statistics.median(per):>14.3f}{min(per):>7.3f}{stray / max(kfs, 1):>10.3f}"
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
