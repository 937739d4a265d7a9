"""``longvil eval`` and ``longvil report``: scores and the HTML report of benchmark runs."""

from __future__ import annotations

import argparse
from pathlib import Path

from longvil.cli.options import DATA_HELP, add_selection
from longvil.cli.parser import Subparsers
from longvil.errors import LongvilError
from longvil.extras import require
from longvil.outpaths import check_output_file, writing


def add_eval(sub: Subparsers) -> None:
    p = sub.add_parser(
        "eval",
        help="score predictions against LongVILBench (EMA / FSA / SMS)",
        description=(
            "Score PRED/<id>_<condition>/Result.json against the samples under ROOT. A PRED "
            "holding a Result.json itself (an imitate --out folder) is one sample: the one its "
            "video (trace.json) or its folder name names."
        ),
    )
    p.add_argument("--data", required=True, metavar="ROOT", help=DATA_HELP)
    p.add_argument(
        "--pred",
        required=True,
        type=Path,
        action="append",
        metavar="PRED",
        help="prediction folder of bench run, or one imitate --out folder; repeat for several "
        "methods (one table row each)",
    )
    p.add_argument(
        "--name", action="append", help="row name for each --pred (default: folder name)"
    )
    p.add_argument(
        "--mode",
        choices=("strict", "official"),
        default="strict",
        help="strict (default: programs interpreted, no sample dropped) or official (the "
        "published evaluate.py to the digit, dropping the samples it drops)",
    )
    add_selection(p)
    p.add_argument("--json", type=Path, metavar="FILE", help="write per-sample scores and summary")
    p.add_argument("--markdown", type=Path, metavar="FILE", help="write the paper-style table")
    p.set_defaults(handler=_run_eval)


def _run_eval(args: argparse.Namespace) -> int:
    from longvil.bench.dataset import load_benchmark
    from longvil.bench.hub import resolve_data
    from longvil.bench.metrics import evaluate
    from longvil.bench.report import counts_line, markdown_table, text_table
    from longvil.bench.single_run import evaluate_run, is_run_folder
    from longvil.io_utils import atomic_write_json, atomic_write_text

    names: list[str] = args.name or []
    if len(names) > len(args.pred):
        raise LongvilError("more --name than --pred options")
    args.data = resolve_data(args.data)
    for option, path in (("--json", args.json), ("--markdown", args.markdown)):
        if path is not None:
            check_output_file(path, option)
    samples = load_benchmark(args.data, conditions=args.condition, levels=args.levels)
    evals = [
        (evaluate_run if is_run_folder(pred) else evaluate)(
            samples, pred, args.mode, names[i] if i < len(names) else None
        )
        for i, pred in enumerate(args.pred)
    ]
    digits = 3 if args.mode == "official" else 4
    rows = [(e.name, e.summary) for e in evals]
    scored = len(samples) if len(evals) > 1 or not is_run_folder(args.pred[0]) else 1
    print(f"LongVILBench ({args.mode} metrics) — {scored} sample(s) from {args.data}")
    print(text_table(rows, digits), end="")
    for e in evals:
        print(f"{e.name}: {counts_line(e.counts, e.mode)}")
    if args.json:
        if len(evals) == 1:
            payload = evals[0].to_json()
        else:
            payload = {"mode": args.mode, "runs": [e.to_json() for e in evals]}
        with writing(args.json):
            atomic_write_json(args.json, payload)
        print(f"wrote {args.json}")
    if args.markdown:
        with writing(args.markdown):
            atomic_write_text(args.markdown, markdown_table(rows, digits))
        print(f"wrote {args.markdown}")
    return 0


def add_report(sub: Subparsers) -> None:
    p = sub.add_parser(
        "report",
        help="HTML report of one or more benchmark runs",
        description="Paper-style tables, scores against horizon and the worst samples, as one HTML page.",
    )
    p.add_argument(
        "pred", nargs="+", type=Path, metavar="PRED", help="prediction folder(s) of bench run"
    )
    p.add_argument("--data", required=True, metavar="ROOT", help=DATA_HELP)
    p.add_argument("--out", type=Path, metavar="FILE.html", help="the HTML page to write")
    p.add_argument("--latex", type=Path, metavar="F.tex", help="the paper's main table in LaTeX")
    p.add_argument(
        "--with-paper", action="store_true", help="the paper's published rows beside yours"
    )
    p.add_argument(
        "--name",
        action="append",
        help="row name for each PRED (default: the method of its run.json, else the folder name)",
    )
    add_selection(p, levels=False)
    p.set_defaults(handler=_run_report)


def _run_report(args: argparse.Namespace) -> int:
    from longvil.bench.bench_report import default_run_names, write_benchmark_report
    from longvil.bench.dataset import load_benchmark
    from longvil.bench.hub import resolve_data
    from longvil.bench.latex import write_latex_report
    from longvil.bench.metrics import evaluate
    from longvil.bench.paper import paper_text_table
    from longvil.bench.report import text_table

    names: list[str] = args.name or []
    if len(names) > len(args.pred):
        raise LongvilError("more --name than PRED folders")
    if args.out is None and args.latex is None:
        raise LongvilError("report needs --out FILE.html and/or --latex F.tex")
    if args.out is not None:
        check_output_file(args.out, "--out")
    if args.latex is not None:
        check_output_file(args.latex, "--latex")
    require("longvil report", "matplotlib")
    defaults = default_run_names(args.pred)
    preds = [(names[i] if i < len(names) else defaults[i], p) for i, p in enumerate(args.pred)]
    args.data = resolve_data(args.data)
    samples = load_benchmark(args.data, conditions=args.condition)
    if args.out is not None:
        with writing(args.out):
            methods = write_benchmark_report(samples, preds, args.data, args.out)
        rows = [(m.name, m.strict.summary) for m in methods]
    else:
        rows = [(n, evaluate(samples, p, "strict", n).summary) for n, p in preds]
    print(text_table(rows), end="")
    if args.with_paper:
        print(paper_text_table(), end="")
    if args.out is not None:
        print(f"wrote {args.out}")
    if args.latex is not None:
        with writing(args.latex):
            print(write_latex_report(args.latex, rows, args.with_paper))
    return 0
