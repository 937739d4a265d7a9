"""``longvil synth``: a synthetic LongVILBench (tasks, ground truth, rendered videos)."""

from __future__ import annotations

import argparse
from pathlib import Path

from longvil import cli_types as num
from longvil.bench.executor_options import add_executor_options, executor_from_args
from longvil.cli.options import add_selection, add_video_options
from longvil.cli.parser import Subparsers
from longvil.outpaths import check_output_dir
from longvil.video_formats import DEMONSTRATION


def add_synth(sub: Subparsers) -> None:
    p = sub.add_parser(
        "synth",
        help="generate a synthetic LongVILBench (tasks, ground truth, rendered videos)",
        description=(
            "Sample valid, physically plausible tasks in the published LongVILBench layout "
            "(ROOT/level{L}/<id>/<id>.json) and render their demonstrations with a simulated "
            "hand under clean and complex conditions. Into a ROOT that holds part of the same "
            "benchmark (a run that was stopped), the videos already rendered with the same "
            "settings are kept and the rest are rendered."
        ),
    )
    p.add_argument(
        "--out", required=True, type=Path, metavar="ROOT", help="benchmark root to write"
    )
    p.add_argument(
        "--tasks", required=True, type=num.int_in(1, 100_000), metavar="N", help="number of tasks"
    )
    p.add_argument("--seed", required=True, type=num.seed, metavar="S", help="random seed")
    add_selection(
        p, levels_default=[1, 2, 3], levels_help="levels to sample tasks from (default 1,2,3)"
    )
    p.add_argument(
        "--max-actions",
        type=num.int_in(1, 200),
        default=18,
        metavar="N",
        help="longest task (default 18; more stretches level 3 for long-horizon studies)",
    )
    add_video_options(p, DEMONSTRATION, noun="frame", no_render="ground truth only, no videos")
    p.add_argument("--jobs", type=num.jobs, default=1, metavar="N", help="render processes (1)")
    add_executor_options(p)
    p.add_argument(
        "--photometric",
        action="store_true",
        help="complex videos also vary white balance (±20%% per channel), the lights' colour "
        "temperature, exposure (±30%%) and camera gamma (docs/synthetic.md); clean stays clean",
    )
    p.set_defaults(handler=_run_synth)


def _run_synth(args: argparse.Namespace) -> int:
    from longvil.bench.synth.generate import SynthOptions, generate
    from longvil.bench.synth.stats import distribution_table

    check_output_dir(args.out)
    options = SynthOptions(
        out=args.out,
        tasks=args.tasks,
        seed=args.seed,
        levels=tuple(args.levels),
        max_actions=args.max_actions,
        render=not args.no_render,
        conditions=tuple(args.condition),
        size=args.size,
        fps=args.fps,
        jobs=args.jobs,
        photometric=args.photometric,
    )
    result = generate(options, executor_from_args(args))
    print(f"Synthetic LongVILBench: {len(result.tasks)} tasks (seed {args.seed}) in {args.out}")
    print(distribution_table(result.tasks), end="")
    if result.videos:
        fps = result.frames / result.render_seconds if result.render_seconds > 0 else 0.0
        kept = (
            f"{len(result.kept)} kept from an earlier run with these settings, "
            if result.kept
            else ""
        )
        print(
            f"videos: {len(result.videos)} ({kept}{len(result.rendered)} rendered: "
            f"{result.frames} frames, {result.render_seconds:.1f} s of rendering, "
            f"{fps:.1f} frames/s per process)"
        )
    else:
        print("videos: none (--no-render)")
    return 0
