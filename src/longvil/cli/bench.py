"""``longvil bench run`` (and the registration of ``bench download`` / ``bench check``)."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from longvil import cli_types as num
from longvil.cli.options import DATA_HELP, add_pipeline_options, add_selection, config_from_args
from longvil.cli.parser import Parser, Subparsers
from longvil.errors import LongvilError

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
    fn = MethodSample(config.method, config)
    record = {
        "method": config.method,
        "method_details": fn.details,
        "data": str(args.data),
        "conditions": list(args.condition),
        "levels": args.levels,
        "limit": args.limit,
        "jobs": args.jobs,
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
    )
    print(
        f"{summary.total} video(s): {summary.done} run, {summary.skipped} already finished, "
        f"{summary.failed} failed; {summary.calls} model call(s), ${summary.cost_usd:.4f}, "
        f"{summary.seconds:.1f} s"
    )
    for o in summary.outcomes:
        if not o.ok:
            print(f"  failed: {o.key}: {o.error}")
    ev = score_finished(args.data, args.out, config.method)  # every finished sample in PRED
    if len(ev.samples) > summary.total:
        print(f"scores of all {len(ev.samples)} finished video(s) in {args.out}:")
    print(text_table([(ev.name, ev.summary)]), end="")
    print(counts_line(ev.counts, ev.mode))
    print(
        f"wrote {args.out}/<id>_<condition>/Result.json, {args.out}/run.json, {args.out}/scores.json"
    )
    return 0
