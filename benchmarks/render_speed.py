"""Render speed of synthetic demonstrations (frames/s), on one core.

Renders the longest level-3 task (18 atomic actions) under both conditions at 640×360, 30 fps,
H.264 included, pinned to one CPU (the ffmpeg encoder inherits the pinning), and prints frames/s
and wall time per video — the target is under two minutes for a level-3 video.  It also renders a
stretch of the same demonstration frame by frame in one full pass per frame (no cached
background) and prints the layered renderer's speed-up over that, measured side by side.

    .venv/bin/python benchmarks/render_speed.py [--seed 3] [--size 640x360] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--size", default="640x360")
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--repeats", type=int, default=3, help="renders per condition (median)")
    ap.add_argument(
        "--naive-frames", type=int, default=90, help="frames for the full-pass baseline"
    )
    ap.add_argument("--all-cores", action="store_true", help="do not pin to one CPU")
    args = ap.parse_args(argv)
    if not args.all_cores and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    w, h = (int(t) for t in args.size.split("x"))

    from longvil.bench.synth.sampler import sample_task
    from longvil.sim._pybullet import pb
    from longvil.sim.demonstrator import plan_demonstration
    from longvil.sim.hand import HandProxy
    from longvil.sim.render import FrameRenderer, clean_condition, complex_condition
    from longvil.sim.scene import build_scene
    from longvil.sim.video import render_video

    rng = np.random.default_rng(args.seed)
    task = sample_task(rng, 3, "tabletopcleanup", length=18)
    print(
        f"task: {task.horizon} atomic actions, {len(task.object_list)} objects "
        f"({', '.join(task.object_list)}); cores: {len(os.sched_getaffinity(0))}"
    )
    print(f"{'condition':<10}{'frames':>8}{'seconds':>10}{'frames/s':>10}{'bg renders':>12}")
    with tempfile.TemporaryDirectory() as tmp:
        for cond in ("clean", "complex"):
            secs: list[float] = []
            n = bg = 0
            for r in range(args.repeats):
                out = render_video(
                    task.object_list,
                    task.xy(),
                    task.drawer_open,
                    task.actions,
                    Path(tmp) / f"{cond}_{r}.mp4",
                    cond,
                    seed=100 + r,
                    size=(w, h),
                    fps=args.fps,
                )
                secs.append(out.seconds)
                n, bg = out.n_frames, out.background_renders
            med = statistics.median(secs)
            print(f"{cond:<10}{n:>8}{med:>10.1f}{n / med:>10.1f}{bg:>12}")

    # Side by side: layered (cached background) vs one full pass per frame, same frames.
    client = pb.connect(pb.DIRECT)
    demo = plan_demonstration(
        task.object_list,
        task.xy(),
        task.drawer_open,
        task.actions,
        np.random.default_rng(1),
        args.fps,
    )
    scene = build_scene(client, task.xy(), drawer_open=task.drawer_open)
    hand = HandProxy(client)
    for cond_name in ("clean", "complex"):
        cond = (
            clean_condition((w, h))
            if cond_name == "clean"
            else complex_condition(np.random.default_rng(2), (w, h))
        )
        mid = demo.n_frames // 2
        frames = demo.frames[mid : mid + args.naive_frames]
        rend = FrameRenderer(scene, hand, cond)
        t0 = time.perf_counter()
        n = demo.n_frames - 1
        for i, st in enumerate(frames):
            rend.compose(st, cond.camera_at((mid + i) / n))
        layered = time.perf_counter() - t0
        t0 = time.perf_counter()
        for i, st in enumerate(frames):
            rend.render_full(st, cond.camera_at((mid + i) / n))
        full = time.perf_counter() - t0
        rend.close()
        print(
            f"{cond_name}: layered {len(frames) / layered:.1f} frames/s, full pass "
            f"{len(frames) / full:.1f} frames/s -> {full / layered:.1f}x "
            f"({len(frames)} consecutive frames from mid-video, no encoding)"
        )
    pb.disconnect(client)
    return 0


if __name__ == "__main__":
    sys.exit(main())
