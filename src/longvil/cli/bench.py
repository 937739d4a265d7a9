"""``longvil bench run`` (and the registration of ``bench download`` / ``bench check``)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from longvil import cli_types as num
from longvil.bench.executor_options import (
    add_executor_options,
    config_cache_dir,
    executor_from_args,
)
from longvil.cli.options import DATA_HELP, add_pipeline_options, add_selection, config_from_args
from longvil.cli.parser import Parser, Subparsers
from longvil.errors import LongvilError
from longvil.extras import require

log = logging.getLogger("longvil")


def add_bench(sub: Subparsers) -> None:
    from longvil.cli.bench_data import add_check, add_download

    p = sub.add_parser("bench", help="LongVILBench: download, check, run a method over it")
    bsub = p.add_subparsers(dest="bench_command", metavar="SUBCOMMAND", parser_class=Parser)
    bsub.required = True
    r = bsub.add_parser(
        "run",
        help="one imitate per (sample, condition): parallel, resumable, crash-safe",
        description=(
            "Run a method on every video of a benchmark into PRED/<id>_<condition>/. Finished "
            "samples are skipped, so a killed run can simply be started again; a failing sample "
            "is recorded in its folder (failure.json) and the others go on. Ends with the scores."
        ),
    )
    r.add_argument("--data", required=True, metavar="ROOT", help=DATA_HELP)
    r.add_argument("--out", required=True, type=Path, metavar="PRED", help="prediction folder")
    add_selection(r)
    r.add_argument("--limit", type=num.positive_int, metavar="N", help="the first N tasks only")
    r.add_argument("--jobs", type=num.jobs, default=1, metavar="N", help="parallel processes")
    r.add_argument(
        "--retry-failed", action="store_true", help="run samples that failed before again"
    )
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_executor_options(r)
    r.add_argument(
        "--execute",
        action="store_true",
        help="then run each Result.json on the simulated arm: execution.json per sample and "
        "the execution success (ES) in the scores; resumed, it executes finished samples "
        "that have no execution.json",
    )
    r.add_argument(
        "--execute-video",
        action="store_true",
        help="with --execute, also record execution.mp4 per sample (slow: rendering)",
    )
    add_pipeline_options(r)
    r.set_defaults(handler=_run_bench)
    add_download(bsub)
    add_check(bsub)


def _run_bench(args: argparse.Namespace) -> int:
    from longvil.bench.dataset import load_benchmark
    from longvil.bench.hub import resolve_data
    from longvil.bench.pred_scores import score_finished
    from longvil.bench.report import counts_line, text_table
    from longvil.bench.runner import run_benchmark
    from longvil.bench.sample_types import SampleFn
    from longvil.execution_step import ExecutingSample
    from longvil.methods import MethodSample

    if args.keyframes:
        raise LongvilError(
            "--keyframes names one video's keyframes; it is for imitate, not bench run"
        )
    config = config_from_args(args)
    args.data = resolve_data(args.data)
    samples = load_benchmark(
        args.data, conditions=args.condition, levels=args.levels, limit=args.limit
    )
    runnable = [s for s in samples if s.has_video]
    if len(runnable) < len(samples):
        log.warning("%d sample(s) have no video file and are not run", len(samples) - len(runnable))
    if not runnable:
        raise LongvilError(f"{args.data}: no sample has its video (nothing to run)")
    if args.execute_video and not args.execute:
        raise LongvilError("--execute-video is for --execute")
    if args.execute:
        from longvil.execution_step import check_executable

        require("longvil bench run --execute", "longvil.sim._pybullet")
        check_executable(runnable)
    method_fn = MethodSample(config.method, config)
    fn: SampleFn = ExecutingSample(method_fn, args.execute_video) if args.execute else method_fn
    executor = executor_from_args(args, config_cache_dir(config))
    record = {
        "method": config.method,
        "method_details": method_fn.details,
        "data": str(args.data),
        "conditions": list(args.condition),
        "levels": args.levels,
        "limit": args.limit,
        "jobs": args.jobs,
        "executor": args.executor,
        **({"execute": True, "execute_video": args.execute_video} if args.execute else {}),
        "pipeline": config.describe(),
    }
    summary = run_benchmark(
        runnable,
        args.out,
        fn,
        jobs=args.jobs,
        retry_failed=args.retry_failed,
        progress=not args.no_progress,
        config=record,
        executor=executor,
    )
    print(
        f"{summary.total} video(s): {summary.done} run, {summary.skipped} already finished, "
        f"{summary.failed} failed; {summary.calls} model call(s), ${summary.cost_usd:.4f}, "
        f"{summary.seconds:.1f} s"
    )
    for o in summary.outcomes:
        if not o.ok:
            print(f"  failed: {o.key}: {o.error}")
    if summary.lost:
        print(f"  {summary.lost} video(s) lost with their Ray workers: the same command runs them")
    ev = score_finished(args.data, args.out, config.method)  # every finished sample in PRED
    if len(ev.samples) > summary.total:
        print(f"scores of all {len(ev.samples)} finished video(s) in {args.out}:")
    print(text_table([(ev.name, ev.summary)]), end="")
    print(counts_line(ev.counts, ev.mode))
    executed = ", execution.json" if args.execute else ""
    print(
        f"wrote {args.out}/<id>_<condition>/Result.json{executed}, {args.out}/run.json, "
        f"{args.out}/scores.json"
    )
    return 1 if summary.lost else 0
