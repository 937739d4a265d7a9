"""How much does ``longvil keyframes`` cost over its floor, decoding plus MediaPipe alone?

Measured side by side in one run, pinned to one CPU core (``--core``, default 0; child processes
inherit the pinning), repeats interleaved so drifting machine load hits every variant alike,
medians reported:

* in process — the floor (``MediaPipeTracker().track(open_video(VIDEO))``: decoding plus the
  tracker exactly as the command configures it) against the command's work
  (``extract_keyframes`` + ``write_keyframe_outputs``: tracking, keyframes, JSON, speed plot,
  contact sheet);
* as whole processes — ``longvil keyframes VIDEO --out DIR`` against a process that only decodes
  and tracks with the same tracker, and against one running the stock ``mp.solutions.hands``
  loop over OpenCV frames (palm detection on every frame, as MediaPipe ships it);
* the ``--max-side`` trade: frames per second and keyframe differences for several sizes, and the
  effect of ``--detect-every 1`` (stock MediaPipe detection).

Targets (issue B): the command costs at most 25% more than the floor, and reaches 50 frames/s at
960x540 on one core.

    .venv/bin/python benchmarks/keyframes_speed.py [--video V] [--repeats 5] [--core 0] [--json F]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
SAMPLE = (
    REPO.parent
    / "shared/longvilbench_sample/level2/level2_6_blockmanipulation_5/level2_6_blockmanipulation_5_clean.mp4"
)
# Published by the upstream LongVIL pipeline for the sample (keyframes before completion).
UPSTREAM = [0, 43, 75, 138, 169, 225, 255, 311]

OUR_FLOOR = """
import sys
from longvil.video.io import open_video
from longvil.video.mediapipe_tracker import MediaPipeTracker
with open_video(sys.argv[1]) as v:
    MediaPipeTracker().track(v)
"""

STOCK_FLOOR = """
import sys
import cv2
import mediapipe as mp
cap = cv2.VideoCapture(sys.argv[1])
hands = mp.solutions.hands.Hands(static_image_mode=False, max_num_hands=2, model_complexity=1,
                                 min_detection_confidence=0.2, min_tracking_confidence=0.2)
while True:
    ok, frame = cap.read()
    if not ok:
        break
    hands.process(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
"""


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def timed(fn: Any) -> tuple[float, Any]:
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def run_process(args: list[str]) -> float:
    t = time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True, check=False)
    dt = time.perf_counter() - t
    if proc.returncode != 0:
        raise SystemExit(f"benchmark: {' '.join(args[:4])} ... failed:\n{proc.stderr}")
    return dt


def offsets(keyframes: list[int], reference: list[int]) -> list[int]:
    """For each reference keyframe, the signed offset of the nearest keyframe."""
    return [min(keyframes, key=lambda k, r=r: abs(k - r)) - r for r in reference]


def compare(keyframes: list[int], reference: list[int], tol: int = 3) -> str:
    missed = [r for r in reference if min(abs(k - r) for k in keyframes) > tol]
    extra = [k for k in keyframes if min(abs(k - r) for r in reference) > tol]
    return f"offsets {offsets(keyframes, reference)}, missed {missed}, extra {extra}"


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--video", type=Path, default=SAMPLE)
    ap.add_argument(
        "--repeats", type=int, default=5, help="repeats of the main comparison (median)"
    )
    ap.add_argument("--side-repeats", type=int, default=2, help="repeats per --max-side value")
    ap.add_argument("--max-sides", default="640,480,320,256", help="--max-side values to try")
    ap.add_argument("--core", type=int, default=0, help="CPU core to pin to; -1 = no pinning")
    ap.add_argument("--json", type=Path, help="also write the numbers here")
    ap.add_argument(
        "--only", choices=("all", "main", "variants"), default="all", help="which part to run"
    )
    args = ap.parse_args()
    if not args.video.is_file():
        raise SystemExit(f"benchmark: no video at {args.video}")
    if args.core >= 0 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.core})
    pinned = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"

    from longvil.video.io import open_video
    from longvil.video.keyframes import KeyframeParams, extract_keyframes, write_keyframe_outputs
    from longvil.video.mediapipe_tracker import MediaPipeTracker

    with open_video(args.video) as v:
        n, size = v.frame_count, f"{v.width}x{v.height}"
    print(
        f"video {args.video.name}: {n} frames, {size}; CPU {cpu_name()}; pinned to cores {pinned}"
    )
    print(f"python {platform.python_version()}, {args.repeats} interleaved repeats, medians\n")

    params = KeyframeParams(completion="none")
    tmp = Path(tempfile.mkdtemp(prefix="kf-bench-"))

    def floor_inproc() -> Any:
        with open_video(args.video) as v:
            return MediaPipeTracker().track(v)

    def command_inproc() -> Any:
        with open_video(args.video) as v:
            res = extract_keyframes(v, "auto", params)
            write_keyframe_outputs(res, v, tmp / "inproc")
            return res

    report: dict[str, Any] = {
        "video": str(args.video),
        "frames": n,
        "size": size,
        "cpu": cpu_name(),
        "cores": pinned,
    }
    if args.only in ("all", "main"):
        timed(floor_inproc)  # warm the model files into the page cache
        py = sys.executable
        cmd = [
            py,
            "-m",
            "longvil.cli",
            "keyframes",
            str(args.video),
            "--out",
            str(tmp / "proc"),
            "--no-progress",
            "--no-completion",
        ]
        t: dict[str, list[float]] = {
            k: [] for k in ("floor", "command", "p_floor", "p_stock", "p_command")
        }
        result = None
        for r in range(args.repeats):
            t["floor"].append(timed(floor_inproc)[0])
            dt, result = timed(command_inproc)
            t["command"].append(dt)
            t["p_floor"].append(run_process([py, "-c", OUR_FLOOR, str(args.video)]))
            t["p_stock"].append(run_process([py, "-c", STOCK_FLOOR, str(args.video)]))
            t["p_command"].append(run_process(cmd))
            print(
                f"  repeat {r + 1}: " + ", ".join(f"{k} {v[-1]:.2f}s" for k, v in t.items()),
                flush=True,
            )
        med = {k: statistics.median(v) for k, v in t.items()}
        assert result is not None
        report["median_s"] = med
        report["ratio_inproc"] = med["command"] / med["floor"]
        report["ratio_process"] = med["p_command"] / med["p_floor"]
        report["ratio_process_vs_stock"] = med["p_command"] / med["p_stock"]
        report["fps_command_process"] = n / med["p_command"]
        report["fps_command_inproc"] = n / med["command"]
        report["keyframes"] = result.keyframes
        print()
        best = {k: min(v) for k, v in t.items()}
        report["best_s"] = best
        rows = [
            ("floor, in process", "floor"),
            ("longvil keyframes, in process", "command"),
            ("floor process (our tracker)", "p_floor"),
            ("floor process (stock mp.solutions)", "p_stock"),
            ("longvil keyframes process", "p_command"),
        ]
        print(f"{'':36s}{'median s':>9s}{'frames/s':>10s}{'best s':>9s}{'frames/s':>10s}")
        for label, key in rows:
            print(
                f"{label:36s}{med[key]:9.2f}{n / med[key]:10.1f}{best[key]:9.2f}{n / best[key]:10.1f}"
            )
        print()
        print(
            f"command / floor, in process:            {report['ratio_inproc']:.3f}  (target <= 1.25)"
        )
        print(
            f"command / floor, whole processes:       {report['ratio_process']:.3f}  (target <= 1.25)"
        )
        print(f"command / stock MediaPipe loop process: {report['ratio_process_vs_stock']:.3f}")
        print(
            f"command frames/s (whole process):       {report['fps_command_process']:.1f}  (target >= 50)"
        )
        print(
            f"  the same from the best runs:          ratio {best['p_command'] / best['p_floor']:.3f}, "
            f"{n / best['p_command']:.1f} frames/s"
        )
        print(
            f"keyframes {result.keyframes} vs upstream {UPSTREAM}: {compare(result.keyframes, UPSTREAM)}"
        )

    if args.only in ("all", "variants"):
        print(
            f"\n--max-side, --detect-every, --hands skin: in process, median of {args.side_repeats} runs"
        )
        print(
            f"{'variant':18s} {'frames/s':>8s}  {'hand frames':>11s}  keyframes; offsets vs full size; vs upstream (±3)"
        )
        variants: list[tuple[str, str, dict[str, Any]]] = [("full size", "mediapipe", {})]
        variants += [
            (f"--max-side {s}", "mediapipe", {"max_side": int(s)})
            for s in args.max_sides.split(",")
            if s.strip()
        ]
        variants.append(("--detect-every 1", "mediapipe", {"detect_every": 1}))
        variants.append(("--detect-every 2", "mediapipe", {"detect_every": 2}))
        variants.append(("--hands skin", "skin", {}))
        report["variants"] = {}
        runs: dict[str, list[float]] = {name: [] for name, _, _ in variants}
        results: dict[str, Any] = {}
        for _ in range(args.side_repeats):  # round-robin, so load drift hits every variant alike
            for name, hands, opts in variants:
                dt, results[name] = timed(
                    lambda h=hands, o=opts: extract_keyframes(
                        args.video, h, params, tracker_options=o, keep_thumbnails=False
                    )
                )
                runs[name].append(dt)
        base = results[variants[0][0]].keyframes
        for name, _, _ in variants:
            res = results[name]
            kf = res.keyframes
            fps = n / statistics.median(runs[name])
            report["variants"][name] = {
                "fps": fps,
                "keyframes": kf,
                "hand_frames": len(res.frames_with_hand),
            }
            print(
                f"{name:18s} {fps:8.1f}  {len(res.frames_with_hand):11d}  {kf}; {offsets(kf, base)}; {compare(kf, UPSTREAM)}"
            )
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
        print(f"\nwrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
