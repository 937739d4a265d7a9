"""The ``longvil`` command line.  Thin: parse arguments, call the library, print.

Exit codes: 0 success, 2 bad input (one clear line on stderr, no traceback), 1 internal error.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from longvil import __version__
from longvil.errors import LongvilError

log = logging.getLogger("longvil")

Handler = Callable[[argparse.Namespace], int]


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors exit with code 2 and one line (argparse's own convention)."""


def _levels(text: str) -> list[int]:
    try:
        levels = [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"levels must look like 1,2,3, not {text!r}") from None
    if not levels or any(lvl < 1 for lvl in levels):
        raise argparse.ArgumentTypeError(f"levels must look like 1,2,3, not {text!r}")
    return levels


def _conditions(text: str) -> tuple[str, ...]:
    if text == "all":
        return ("clean", "complex")
    if text in ("clean", "complex"):
        return (text,)
    raise argparse.ArgumentTypeError(f"condition must be clean, complex or all, not {text!r}")


# --------------------------------------------------------------------------------------------
# eval


def _add_eval(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "eval",
        help="score predictions against LongVILBench (EMA / FSA / SMS)",
        description="Score PRED/<id>_<condition>/Result.json against the samples under ROOT.",
    )
    p.add_argument("--data", required=True, type=Path, metavar="ROOT", help="benchmark root")
    p.add_argument(
        "--pred",
        required=True,
        type=Path,
        action="append",
        metavar="PRED",
        help="prediction folder; repeat for several methods (one table row each)",
    )
    p.add_argument(
        "--name", action="append", help="row name for each --pred (default: folder name)"
    )
    p.add_argument("--mode", choices=("strict", "official"), default="strict")
    p.add_argument(
        "--condition", type=_conditions, default=("clean", "complex"), metavar="clean|complex|all"
    )
    p.add_argument("--levels", type=_levels, default=None, metavar="1,2,3")
    p.add_argument("--json", type=Path, metavar="FILE", help="write per-sample scores and summary")
    p.add_argument("--markdown", type=Path, metavar="FILE", help="write the paper-style table")
    p.set_defaults(handler=_run_eval)


def _run_eval(args: argparse.Namespace) -> int:
    from longvil.bench.dataset import load_benchmark
    from longvil.bench.metrics import evaluate
    from longvil.bench.report import counts_line, markdown_table, text_table
    from longvil.io_utils import atomic_write_json, atomic_write_text

    names: list[str] = args.name or []
    if len(names) > len(args.pred):
        raise LongvilError("more --name than --pred options")
    samples = load_benchmark(args.data, conditions=args.condition, levels=args.levels)
    evals = [
        evaluate(samples, pred, args.mode, names[i] if i < len(names) else None)
        for i, pred in enumerate(args.pred)
    ]
    digits = 3 if args.mode == "official" else 4
    rows = [(e.name, e.summary) for e in evals]
    print(f"LongVILBench ({args.mode} metrics) — {len(samples)} samples from {args.data}")
    print(text_table(rows, digits), end="")
    for e in evals:
        print(f"{e.name}: {counts_line(e.counts, e.mode)}")
    if args.json:
        if len(evals) == 1:
            payload = evals[0].to_json()
        else:
            payload = {"mode": args.mode, "runs": [e.to_json() for e in evals]}
        atomic_write_json(args.json, payload)
        print(f"wrote {args.json}")
    if args.markdown:
        atomic_write_text(args.markdown, markdown_table(rows, digits))
        print(f"wrote {args.markdown}")
    return 0


# --------------------------------------------------------------------------------------------
# report


def _add_report(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "report",
        help="HTML report of one or more benchmark runs",
        description="Paper-style tables, scores against horizon and the worst samples, as one HTML page.",
    )
    p.add_argument(
        "pred", nargs="+", type=Path, metavar="PRED", help="prediction folder(s) of bench run"
    )
    p.add_argument("--data", required=True, type=Path, metavar="ROOT", help="benchmark root")
    p.add_argument("--out", required=True, type=Path, metavar="FILE.html")
    p.add_argument("--name", action="append", help="row name for each PRED (default: folder name)")
    p.add_argument(
        "--condition", type=_conditions, default=("clean", "complex"), metavar="clean|complex|all"
    )
    p.set_defaults(handler=_run_report)


def _run_report(args: argparse.Namespace) -> int:
    from longvil.bench.bench_report import write_benchmark_report
    from longvil.bench.dataset import load_benchmark
    from longvil.bench.report import text_table

    names: list[str] = args.name or []
    if len(names) > len(args.pred):
        raise LongvilError("more --name than PRED folders")
    preds = [(names[i] if i < len(names) else p.name, p) for i, p in enumerate(args.pred)]
    samples = load_benchmark(args.data, conditions=args.condition)
    methods = write_benchmark_report(samples, preds, args.data, args.out)
    print(text_table([(m.name, m.strict.summary) for m in methods]), end="")
    print(f"wrote {args.out}")
    return 0


# --------------------------------------------------------------------------------------------
# synth


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(t) for t in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 640x360, not {text!r}") from None
    return w, h


def _add_synth(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "synth",
        help="generate a synthetic LongVILBench (tasks, ground truth, rendered videos)",
        description=(
            "Sample valid, physically plausible tasks in the published LongVILBench layout "
            "(ROOT/level{L}/<id>/<id>.json) and render their demonstrations with a simulated "
            "hand under clean and complex conditions."
        ),
    )
    p.add_argument(
        "--out", required=True, type=Path, metavar="ROOT", help="benchmark root to write"
    )
    p.add_argument("--tasks", required=True, type=int, metavar="N", help="number of tasks")
    p.add_argument("--seed", required=True, type=int, metavar="S", help="random seed")
    p.add_argument("--levels", type=_levels, default=[1, 2, 3], metavar="1,2,3")
    p.add_argument(
        "--max-actions",
        type=int,
        default=18,
        metavar="N",
        help="longest task (default 18; more stretches level 3 for long-horizon studies)",
    )
    p.add_argument("--no-render", action="store_true", help="ground truth only, no videos")
    p.add_argument(
        "--condition", type=_conditions, default=("clean", "complex"), metavar="clean|complex|all"
    )
    p.add_argument(
        "--size", type=_size, default=(640, 360), metavar="WxH", help="frame size (640x360)"
    )
    p.add_argument("--fps", type=float, default=30.0, metavar="F", help="frame rate (30)")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="render processes (1)")
    p.set_defaults(handler=_run_synth)


def _run_synth(args: argparse.Namespace) -> int:
    from longvil.bench.synth.generate import SynthOptions, generate
    from longvil.bench.synth.stats import distribution_table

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
    )
    result = generate(options)
    print(f"Synthetic LongVILBench: {len(result.tasks)} tasks (seed {args.seed}) in {args.out}")
    print(distribution_table(result.tasks), end="")
    if result.videos:
        fps = result.frames / result.render_seconds if result.render_seconds > 0 else 0.0
        print(
            f"videos: {len(result.videos)} ({result.frames} frames, "
            f"{result.render_seconds:.1f} s of rendering, {fps:.1f} frames/s per process)"
        )
    else:
        print("videos: none (--no-render)")
    return 0


# --------------------------------------------------------------------------------------------


COMMANDS: list[Callable[[argparse._SubParsersAction[_Parser]], None]] = [
    _add_eval,
    _add_report,
    _add_synth,
]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="longvil",
        description="Long-horizon visual imitation learning: video in, robot program out.",
    )
    parser.add_argument("--version", action="version", version=f"longvil {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for add in COMMANDS:
        add(sub)
    return parser


def _setup_logging(verbose: bool) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="longvil: %(levelname)s: %(message)s",
        stream=sys.stderr,
    )
    logging.getLogger("longvil").setLevel(logging.DEBUG if verbose else logging.WARNING)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _setup_logging(args.verbose)
    handler: Handler = args.handler
    try:
        return handler(args)
    except LongvilError as exc:
        print(f"longvil: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("longvil: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
