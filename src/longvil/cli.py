"""The ``longvil`` command line.  Thin: parse arguments, call the library, print.

Exit codes: 0 success, 2 bad input (one clear line on stderr, no traceback), 1 internal error.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from longvil import __version__
from longvil import cli_types as num
from longvil.errors import LongvilError
from longvil.extras import missing_extra, require
from longvil.outpaths import check_output_dir, check_output_file, error_of, writing

if TYPE_CHECKING:
    from longvil.agent.outputs import ImitationResult
    from longvil.config import PipelineConfig
    from longvil.sim.execute import Execution

log = logging.getLogger("longvil")

Handler = Callable[[argparse.Namespace], int]

DATA_HELP = "benchmark root, or hf://owner/name[@REV] (fetched from the Hub on first use)"


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors exit with code 2 and one line (argparse's own convention)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


_levels = num.levels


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
    p.add_argument(
        "--condition",
        type=_conditions,
        default=("clean", "complex"),
        metavar="clean|complex|all",
        help="which videos of each task (default all: clean and complex)",
    )
    p.add_argument(
        "--levels",
        type=_levels,
        default=None,
        metavar="1,2,3",
        help="these levels only (default all)",
    )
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
    p.add_argument(
        "--condition",
        type=_conditions,
        default=("clean", "complex"),
        metavar="clean|complex|all",
        help="which videos of each task (default all: clean and complex)",
    )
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


# --------------------------------------------------------------------------------------------
# imitate


def _objects(text: str) -> list[str]:
    from longvil.domain import check_object_names

    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError("--objects takes a comma-separated list of names")
    try:
        return check_object_names(names)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _price(text: str) -> tuple[float, float]:
    parts = text.split(",")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(
            f"price must look like IN,OUT (USD per million tokens), not {text[:40]!r}"
        )
    usd = num.float_in(0.0, 10_000.0)
    return usd(parts[0]), usd(parts[1])


def _add_pipeline_options(p: argparse.ArgumentParser) -> None:
    """The method and pipeline options ``imitate`` and ``bench run`` share."""
    p.add_argument(
        "--method", default="longvil", help="longvil (default), or a baseline: seedo, gpt4v"
    )
    p.add_argument(
        "--method-option",
        action="append",
        metavar="KEY=VALUE",
        help="a baseline's own option (e.g. hand=right, planner_temperature=0); see docs/baselines.md",
    )
    p.add_argument(
        "--backend",
        help=(
            "backend of the visual roles: vision (offline, no model; the default), openai (any "
            "OpenAI-compatible server; the default with --preset/--model/--base-url and for the "
            "baselines), replay (the default with --replay), scripted (with --script)"
        ),
    )
    p.add_argument(
        "--role", action="append", metavar="ROLE=BACKEND", help="answer one role by another backend"
    )
    p.add_argument("--model", help="model name (default: the preset's)")
    p.add_argument("--base-url", metavar="URL", help="any OpenAI-compatible endpoint")
    p.add_argument("--preset", help="gpt-4o, qwen-vl-max, gemini, vllm, ollama, lmstudio")
    p.add_argument("--api-key-env", metavar="VAR", help="environment variable holding the key")
    p.add_argument(
        "--ablation",
        choices=("A", "B", "C", "D"),
        default="D",
        help="the paper's ablation: A plan only, B + keyframe completion, C + plan reflection, "
        "D + code reflection (default D: all of LongVIL)",
    )
    p.add_argument("--batched", action="store_true", help="verify all steps in one call per check")
    p.add_argument(
        "--codegen",
        choices=("compiler", "vlm"),
        default="compiler",
        help="GenerateCode by the deterministic compiler (default) or by the model",
    )
    p.add_argument(
        "--code-verify",
        choices=("static", "vlm"),
        default="static",
        help="static checker only, or static checker then the model",
    )
    p.add_argument(
        "--temperature",
        type=num.temperature,
        default=0.0,
        help="sampling temperature of the model calls (default 0; above 0 calls are not cached)",
    )
    p.add_argument(
        "--max-side",
        type=num.int_in(64, 4096),
        default=768,
        metavar="N",
        help="longest image side sent",
    )
    p.add_argument(
        "--max-tokens",
        type=num.int_in(1, 131072),
        default=2048,
        metavar="N",
        help="longest model reply (2048)",
    )
    p.add_argument(
        "--max-calls",
        type=num.int_in(1, 10000),
        metavar="N",
        help="model calls per video (default 2T+4, 5 batched)",
    )
    p.add_argument(
        "--timeout", type=num.timeout_s, default=120.0, metavar="S", help="per-call timeout"
    )
    p.add_argument(
        "--retries",
        type=num.int_in(0, 20),
        default=4,
        metavar="N",
        help="retries after the first attempt",
    )
    p.add_argument(
        "--backoff", type=num.backoff_s, default=0.5, metavar="S", help="first retry delay"
    )
    p.add_argument(
        "--max-retry-after",
        type=num.float_in(0.0, 3600.0, open_low=True),
        default=60.0,
        metavar="S",
        help="longest Retry-After honoured; a longer one is cut to it (60)",
    )
    p.add_argument(
        "--max-reply-mb",
        type=num.float_in(0.001, 1024.0),
        default=2.0,
        metavar="MB",
        help="reply size cap (2)",
    )
    p.add_argument(
        "--price", type=_price, metavar="IN,OUT", help="USD per million input,output tokens"
    )
    p.add_argument(
        "--concurrency",
        type=num.int_in(1, 32),
        default=4,
        metavar="N",
        help="model calls in flight at once during plan reflection (default 4)",
    )
    p.add_argument("--replay", type=Path, metavar="FILE", help="transcript for --backend replay")
    p.add_argument("--script", type=Path, metavar="FILE", help="replies for --backend scripted")
    p.add_argument(
        "--keyframes",
        type=num.keyframes_arg,
        metavar="LIST|FILE",
        help="use these keyframes (0,43,75 or keyframes.json)",
    )
    p.add_argument(
        "--hands", default="auto", help="hand detector for keyframes (auto, mediapipe, skin)"
    )
    p.add_argument(
        "--keyframes-from",
        choices=("auto", "backend", "hands"),
        default="auto",
        help=(
            "auto: the backend's own keyframes where it has them (vision: its hand track, one "
            "decode, no MediaPipe), else hand speed; hands: always hand speed (--hands); "
            "backend: always the backend's (docs/keyframes.md)"
        ),
    )
    p.add_argument(
        "--vision-config",
        type=Path,
        metavar="FILE.json",
        help="the vision backend's thresholds: any subset of VisionConfig's fields (docs/vision.md)",
    )
    p.add_argument(
        "--delta-frames",
        type=num.int_in(1, 1_000_000),
        metavar="N",
        help="keyframe-completion gap threshold",
    )
    p.add_argument(
        "--cache-dir",
        type=Path,
        metavar="DIR",
        help="default $LONGVIL_CACHE_DIR or ~/.cache/longvil",
    )
    p.add_argument("--no-cache", action="store_true", help="do not read or write the request cache")
    p.add_argument(
        "--force-cache", action="store_true", help="cache calls even with temperature > 0"
    )


def _add_imitate(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "imitate",
        help="turn a demonstration video into a robot program (LongVIL)",
        description=(
            "Keyframes -> GetPlan -> plan reflection -> code generation -> code reflection. "
            "Writes Result.json, plan.json, program.py, trace.json, keyframes/ and report.html "
            "(the run as one HTML page) into --out; with --execute also execution.json and "
            "execution.mp4. Progress goes to stderr: a bar on a terminal, a line every "
            "LONGVIL_PROGRESS_INTERVAL seconds (10) otherwise."
        ),
    )
    p.add_argument("video", type=Path, metavar="VIDEO", help="the demonstration video (.mp4)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--objects", type=_objects, metavar='"a,b,c"', help="the objects in the scene")
    src.add_argument(
        "--task", type=Path, metavar="SAMPLE.json", help="take object_list (only) from a sample"
    )
    p.add_argument(
        "--out",
        required=True,
        type=Path,
        metavar="DIR",
        help="output folder, published whole when the run ends (a failed run: failure.json)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar or lines")
    _add_pipeline_options(p)
    _add_imitate_execute(p)
    p.set_defaults(handler=_run_imitate)


def _backend_of(args: argparse.Namespace) -> str:
    """``--backend``, else what the other options imply: a transcript replays, a script is
    scripted, a model or a baseline asks an OpenAI-compatible server, and nothing at all runs
    the offline vision backend."""
    if args.backend:
        return str(args.backend)
    if args.replay is not None:
        return "replay"
    if args.script is not None:
        return "scripted"
    if (
        args.preset
        or args.model
        or args.base_url
        or getattr(args, "method", "longvil") != "longvil"
    ):
        return "openai"
    return "vision"


def _pipeline_config(args: argparse.Namespace) -> PipelineConfig:
    from pydantic import ValidationError

    from longvil.config import (
        PipelineConfig,
        VLMOptions,
        parse_method_options,
        parse_role_overrides,
    )
    from longvil.errors import ConfigError
    from longvil.perception.config import VisionConfig, load_vision_config

    vision_file = getattr(args, "vision_config", None)
    vision = VisionConfig() if vision_file is None else load_vision_config(vision_file)
    try:
        config = PipelineConfig(
            backend=_backend_of(args),
            vision=vision,
            roles=parse_role_overrides(args.role),
            ablation=args.ablation,
            batched=args.batched,
            codegen=args.codegen,
            code_verify=args.code_verify,
            temperature=args.temperature,
            max_side=args.max_side,
            max_tokens=args.max_tokens,
            max_calls=args.max_calls,
            concurrency=args.concurrency,
            cache=not args.no_cache,
            cache_dir=args.cache_dir,
            force_cache=args.force_cache,
            hands=args.hands,
            keyframes_from=args.keyframes_from,
            delta_frames=args.delta_frames,
            method_options=parse_method_options(args.method_option),
            vlm=VLMOptions(
                preset=args.preset,
                model=args.model,
                base_url=args.base_url,
                api_key_env=args.api_key_env,
                timeout_s=args.timeout,
                attempts=args.retries + 1,
                backoff_s=args.backoff,
                max_retry_after_s=args.max_retry_after,
                max_reply_bytes=round(args.max_reply_mb * 1e6),
                price=args.price,
                replay=args.replay,
                script=args.script,
            ),
        )
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(x) for x in err["loc"])
        raise ConfigError(f"{where}: {err['msg']}") from None
    return config


def _run_imitate(args: argparse.Namespace) -> int:
    from longvil.agent.frames import read_keyframes_arg
    from longvil.agent.pipeline import Pipeline, imitate, read_object_list
    from longvil.run_folder import staged_run

    _check_imitate_execute(args)
    check_output_dir(args.out)
    require("longvil imitate", "cv2", "matplotlib")
    objects = args.objects if args.objects is not None else read_object_list(args.task)
    config = _pipeline_config(args)
    if "openai" in {config.backend, *config.roles.values()}:
        require("longvil imitate", "openai", "httpx")
    if args.method != "longvil":
        if args.keyframes:
            raise LongvilError(f"--keyframes is for LongVIL; {args.method} selects its own frames")
        return _run_method(
            args.method, config, args.video, objects, args.out, args.task,
            execute=args.execute, progress=not args.no_progress,
        )  # fmt: skip
    if config.method_options:
        raise LongvilError("--method-option is for the baselines (seedo, gpt4v), not longvil")
    given = final = None
    if args.keyframes:
        given, final = read_keyframes_arg(args.keyframes)
    pipeline = Pipeline(config, progress=not args.no_progress)
    with staged_run(args.out) as stage:  # OUT appears whole, or marked failed (failure.json)
        try:
            res = imitate(
                args.video, objects, stage, pipeline=pipeline, keyframes=given,
                keyframes_final=final,
            )  # fmt: skip
            if args.execute:
                _imitate_execute(stage, args.task, not args.no_progress)
        finally:
            report = _write_run_report(stage, args.task, args.out)
    _print_imitation(res)
    if args.execute:
        _print_execution_files(args.out)
    print(f"wrote {args.out / 'Result.json'}, plan.json, program.py, trace.json, {report.name}")
    return 0


def _print_imitation(res: ImitationResult) -> None:
    u = res.trace.usage
    print(f"{len(res.plan.final)} step(s), {len(res.plan.action_sequences)} atomic action(s)")
    for sentence in res.result["action_sequences"]:
        print(f"  {sentence}")
    print(
        f"model calls: {u.calls} ({u.cached_calls} from cache, {u.http_attempts} HTTP attempts), "
        f"tokens {u.prompt_tokens}+{u.completion_tokens}, cost ${u.cost_usd:.4f}; "
        f"budget {res.trace.budget.used}/{res.trace.budget.max_calls}"
    )
    if res.plan.code_issues:
        print(f"unresolved code issues: {'; '.join(res.plan.code_issues)}")
    from longvil.agent.plan_warnings import empty_plan_warning

    warning = empty_plan_warning(res.plan, res.trace)
    if warning is not None:
        print(f"longvil: warning: {warning}", file=sys.stderr)


def _write_run_report(out: Path, task_path: Path | None, location: Path | None = None) -> Path:
    """The run's report.html; with --task, after the run, it also shows the ground-truth diff."""
    from longvil.bench.dataset import load_task
    from longvil.bench.run_report import write_run_report
    from longvil.errors import DatasetError

    task = None
    if task_path is not None:
        try:
            task = load_task(task_path)
        except DatasetError:  # a sample reduced to its object list: no ground truth to show
            task = None
    return write_run_report(out, task, location=location)


def _run_method(
    name: str,
    config: PipelineConfig,
    video: Path,
    objects: list[str],
    out: Path,
    task: Path | None = None,
    *,
    execute: bool = False,
    progress: bool = True,
) -> int:
    from longvil.methods import get_method
    from longvil.run_folder import staged_run

    method = get_method(name, config)
    with staged_run(out) as stage:  # OUT appears whole, or marked failed (failure.json)
        try:
            run = method.imitate(video, objects, stage, progress=progress)
            if execute:
                assert task is not None  # checked before the run
                _imitate_execute(stage, task, progress)
        finally:
            report = _write_run_report(stage, task, out)
    print(f"{name}: {len(run.action_sequences)} step(s)")
    for sentence in run.action_sequences:
        print(f"  {sentence}")
    for note in run.notes:
        print(f"  note: {note}")
    print(f"model calls: {run.calls}, cost ${run.cost_usd:.4f}")
    if execute:
        _print_execution_files(out)
    print(f"wrote {out / 'Result.json'}, {report.name}")
    return 0


# --------------------------------------------------------------------------------------------
# bench run


def _add_bench(sub: argparse._SubParsersAction[_Parser]) -> None:
    from longvil.bench.commands import add_check, add_download

    p = sub.add_parser("bench", help="LongVILBench: download, check, run a method over it")
    bsub = p.add_subparsers(dest="bench_command", metavar="SUBCOMMAND", parser_class=_Parser)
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
    r.add_argument(
        "--condition",
        type=_conditions,
        default=("clean", "complex"),
        metavar="clean|complex|all",
        help="which videos of each task (default all: clean and complex)",
    )
    r.add_argument(
        "--levels",
        type=_levels,
        default=None,
        metavar="1,2,3",
        help="these levels only (default all)",
    )
    r.add_argument("--limit", type=num.positive_int, metavar="N", help="the first N tasks only")
    r.add_argument("--jobs", type=num.jobs, default=1, metavar="N", help="parallel processes")
    r.add_argument(
        "--retry-failed", action="store_true", help="run samples that failed before again"
    )
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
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
    _add_pipeline_options(r)
    r.set_defaults(handler=_run_bench)
    add_download(bsub)
    add_check(bsub)


def _run_bench(args: argparse.Namespace) -> int:
    from longvil.bench.dataset import load_benchmark
    from longvil.bench.hub import resolve_data
    from longvil.bench.pred_scores import score_finished
    from longvil.bench.report import counts_line, text_table
    from longvil.bench.runner import SampleFn, run_benchmark
    from longvil.execution_step import ExecutingSample
    from longvil.methods import MethodSample

    if args.keyframes:
        raise LongvilError(
            "--keyframes names one video's keyframes; it is for imitate, not bench run"
        )
    config = _pipeline_config(args)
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
    method_fn = MethodSample(args.method, config)
    fn: SampleFn = ExecutingSample(method_fn, args.execute_video) if args.execute else method_fn
    record = {
        "method": args.method,
        "method_details": method_fn.details,
        "data": str(args.data),
        "conditions": list(args.condition),
        "levels": args.levels,
        "limit": args.limit,
        "jobs": args.jobs,
        **({"execute": True, "execute_video": args.execute_video} if args.execute else {}),
        "pipeline": config.model_dump(mode="json"),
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
    ev = score_finished(args.data, args.out, args.method)  # every finished sample in PRED
    if len(ev.samples) > summary.total:
        print(f"scores of all {len(ev.samples)} finished video(s) in {args.out}:")
    print(text_table([(ev.name, ev.summary)]), end="")
    print(counts_line(ev.counts, ev.mode))
    executed = ", execution.json" if args.execute else ""
    print(
        f"wrote {args.out}/<id>_<condition>/Result.json{executed}, {args.out}/run.json, "
        f"{args.out}/scores.json"
    )
    return 0


# --------------------------------------------------------------------------------------------
# demo


def _add_demo(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "demo",
        help="the whole job offline: real + synthetic videos -> programs -> scores -> report",
        description=(
            "Runs LongVIL with the offline vision backend (no network, no API key) on the real "
            "LongVILBench sample and one synthetic task (clean and complex), scores the programs "
            "and writes an HTML report."
        ),
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("demo_out"),
        metavar="DIR",
        help="output folder (default demo_out): benchmark/, predictions/, report.html",
    )
    p.add_argument(
        "--jobs", type=num.jobs, default=1, metavar="N", help="videos run in parallel (1)"
    )
    p.add_argument(
        "--fresh",
        action="store_true",
        help="run every video again (by default the predictions of an earlier demo are reused)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar or lines")
    p.set_defaults(handler=_run_demo)


def _run_demo(args: argparse.Namespace) -> int:
    from longvil.bench.report import text_table
    from longvil.demo import run_demo

    check_output_dir(args.out)
    require("longvil demo", "cv2", "matplotlib", "longvil.sim._pybullet", "imageio_ffmpeg")

    def say(text: str) -> None:
        print(f"longvil demo: {text}", flush=True)

    res = run_demo(
        args.out, progress=not args.no_progress, jobs=args.jobs, fresh=args.fresh, notify=say
    )
    m = res.methods[0]
    absent = res.no_video
    print(
        f"longvil demo: {len(res.runnable)} video(s) in {res.data}"
        + (
            f" ({len(absent)} sample(s) without a video, not run: "
            f"{', '.join(s.key for s in absent)})"
            if absent
            else ""
        )
    )
    if res.reused:
        print(f"  {len(res.reused)} of them reused from an earlier demo (--fresh redoes them)")
    for s in m.strict.samples:
        print(
            f"  {s.id}_{s.condition}: EMA {s.EMA:.0f}  FSA {s.FSA:.0f}  SMS {s.SMS:.3f}  ({s.status})"
        )
    print("strict metrics:")
    print(text_table([(m.name, m.strict.summary)]), end="")
    print("official metrics (published evaluate.py):")
    print(text_table([(m.name, m.official.summary)], 3), end="")
    if res.run.failed:
        print(f"{res.run.failed} video(s) failed; see {res.predictions}/*/failure.json")
    print(f"report: {res.report.resolve()}")
    print(f"per-video reports: {res.predictions.resolve()}/<id>_<condition>/report.html")
    return 0


# --------------------------------------------------------------------------------------------
# synth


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
    p.add_argument(
        "--tasks", required=True, type=num.int_in(1, 100_000), metavar="N", help="number of tasks"
    )
    p.add_argument("--seed", required=True, type=num.seed, metavar="S", help="random seed")
    p.add_argument(
        "--levels",
        type=_levels,
        default=[1, 2, 3],
        metavar="1,2,3",
        help="levels to sample tasks from (default 1,2,3)",
    )
    p.add_argument(
        "--max-actions",
        type=num.int_in(1, 200),
        default=18,
        metavar="N",
        help="longest task (default 18; more stretches level 3 for long-horizon studies)",
    )
    p.add_argument("--no-render", action="store_true", help="ground truth only, no videos")
    p.add_argument(
        "--condition",
        type=_conditions,
        default=("clean", "complex"),
        metavar="clean|complex|all",
        help="which videos of each task (default all: clean and complex)",
    )
    p.add_argument(
        "--size",
        type=num.frame_size,
        default=(640, 360),
        metavar="WxH",
        help="frame size (640x360)",
    )
    p.add_argument("--fps", type=num.fps, default=30.0, metavar="F", help="frame rate (30)")
    p.add_argument("--jobs", type=num.jobs, default=1, metavar="N", help="render processes (1)")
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
# keyframes


def _add_keyframes(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "keyframes",
        help="keyframes of a demonstration video from its hand motion",
        description=(
            "Track the hands through VIDEO (a video file or a folder of numbered frames), take the "
            "minima of their smoothed speed as keyframes, complete long gaps, and write "
            "keyframes.json, keyframelist.json, frames_with_hand.json, speed_plot.png and "
            "contact_sheet.png into DIR."
        ),
    )
    p.add_argument(
        "video", type=Path, metavar="VIDEO", help="a video file or a folder of numbered frames"
    )
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    p.add_argument(
        "--hands",
        choices=("auto", "mediapipe", "skin"),
        default="auto",
        help="hand tracker (default auto)",
    )
    delta = p.add_mutually_exclusive_group()
    delta.add_argument(
        "--delta", type=num.delta_s, metavar="SECONDS", help="completion gap Δ in seconds"
    )
    delta.add_argument(
        "--delta-frames",
        type=num.int_in(1, 1_000_000),
        metavar="N",
        help="completion gap Δ in frames",
    )
    p.add_argument(
        "--no-completion", action="store_true", help="keyframes from the speed minima only"
    )
    p.add_argument(
        "--condition",
        choices=("clean", "complex"),
        default="clean",
        help="default Δ: 100 frames at 30 fps for clean, 50 for complex",
    )
    p.add_argument(
        "--completion",
        choices=("paper", "upstream"),
        default="paper",
        help="completion rule (default paper)",
    )
    p.add_argument(
        "--max-side",
        type=num.int_in(16, 8192),
        metavar="N",
        help="downscale frames to this longest side before tracking",
    )
    p.add_argument(
        "--detect-every",
        type=num.int_in(1, 1000),
        metavar="K",
        help="MediaPipe: look for new hands every K frames (default 3; 1 = stock MediaPipe)",
    )
    p.add_argument("--fps", type=num.fps, help="frame rate of a folder of frames (default 30)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=_run_keyframes)


def _run_keyframes(args: argparse.Namespace) -> int:
    try:
        from longvil.video.io import open_video
        from longvil.video.keyframes import (
            KeyframeParams,
            extract_keyframes,
            write_keyframe_outputs,
        )
    except ImportError as exc:
        missing = exc.name or "a video package"
        raise LongvilError(
            f"longvil keyframes needs {missing}: pip install 'longvil[video]'"
        ) from None

    check_output_dir(args.out)
    params = KeyframeParams(
        completion="none" if args.no_completion else args.completion,
        delta_s=args.delta,
        delta_frames=args.delta_frames,
        condition=args.condition,
    )
    options = {"max_side": args.max_side, "detect_every": args.detect_every}
    if args.hands == "skin":
        options.pop("detect_every")
    with open_video(args.video, fps=args.fps) as video:
        try:  # before the minutes of tracking, not after
            args.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise LongvilError(
                f"{args.out}: cannot create the output folder ({exc.strerror or exc})"
            ) from None
        result = extract_keyframes(
            video, args.hands, params, progress=not args.no_progress, tracker_options=options
        )
        paths = write_keyframe_outputs(result, video, args.out)
    rng = result.tracks.hand_frame_range
    seen = f"frames {rng[0]}..{rng[1]}" if rng else "no frame"
    print(
        f"{args.video}: {result.frame_count} frames at {result.fps:g} fps; "
        f"tracker {result.tracks.tracker}: hand on {len(result.frames_with_hand)} frames ({seen})"
    )
    print(f"keyframes ({len(result.keyframes)}): {result.keyframes}")
    if params.completion != "none":
        print(
            f"completion ({params.completion}, Δ = {result.delta_frames} frames) added: {result.added}"
        )
        print(f"final ({len(result.final)}): {result.final}")
    for name in ("keyframes", "keyframelist", "frames_with_hand", "speed_plot", "contact_sheet"):
        print(f"wrote {paths[name]}")
    return 0


# --------------------------------------------------------------------------------------------
# execute


def _add_execute(sub: argparse._SubParsersAction[_Parser]) -> None:
    p = sub.add_parser(
        "execute",
        help="run a robot program on a simulated Franka Panda (PyBullet) and check the result",
        description=(
            "Build the task's scene from its positions, run the program (a Result.json, or a "
            "program file) on a simulated Panda arm, read the final state back from the physics "
            "and compare it with the strict world's prediction. Exit code 0 whenever it ran "
            "(ok may be false: an impossible or unreachable step), 2 for bad input (unreadable "
            "files, no positions, an unknown object, not a program of the robot language)."
        ),
    )
    p.add_argument(
        "--task",
        required=True,
        type=Path,
        metavar="SAMPLE.json",
        help="the LongVILBench sample: its objects' positions build the scene",
    )
    p.add_argument(
        "--program", required=True, type=Path, metavar="Result.json", help="or a program file"
    )
    p.add_argument("--video", type=Path, metavar="OUT.mp4", help="write a video of the run")
    p.add_argument("--json", type=Path, metavar="FILE", help="write the result as JSON")
    p.add_argument("--no-render", action="store_true", help="render nothing (no video)")
    p.add_argument(
        "--size",
        type=num.frame_size,
        default=(480, 270),
        metavar="WxH",
        help="video size (480x270)",
    )
    p.add_argument("--fps", type=num.fps, default=24.0, metavar="F", help="video frame rate (24)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or lines")
    p.set_defaults(handler=_run_execute)


def _execute_to(
    task_path: Path, program: Path, video: Path | None, json_path: Path | None,
    size: tuple[int, int], fps: float, progress: bool = True,
) -> Execution:  # fmt: skip
    from longvil.execution_step import execute_file, write_execution
    from longvil.sim.execute import load_execution_task

    task = load_execution_task(task_path)
    result = execute_file(task, program, video=video, size=size, fps=fps, progress=progress)
    if json_path is not None:
        with writing(json_path):
            write_execution(json_path, task, result)
    return result


def _run_execute(args: argparse.Namespace) -> int:
    video = None if args.no_render else args.video
    for option, path in (("--video", video), ("--json", args.json)):
        if path is not None:
            check_output_file(path, option)
    require(
        "longvil execute",
        "longvil.sim._pybullet",
        *(("imageio_ffmpeg",) if video is not None else ()),
    )
    from longvil.execution_step import print_execution

    result = _execute_to(
        args.task, args.program, video, args.json, args.size, args.fps, not args.no_progress
    )
    print_execution(result)
    if video is not None:
        print(f"wrote {video}")
    if args.json is not None:
        print(f"wrote {args.json}")
    bad = [e for e in result.errors if e.kind in BAD_PROGRAM_KINDS]
    if bad:  # the program does not fit the task: bad input (the JSON above still says why)
        where = f"line {bad[0].line}: " if bad[0].line is not None else ""
        raise LongvilError(f"{args.program}: {where}{bad[0].message}")
    return 0


#: errors that make ``execute`` exit 2: the program names an object the scene lacks, or is no
#: program of the robot language; a step the arm or the world refuses is a result (exit 0).
BAD_PROGRAM_KINDS = ("unknown_object", "program")


def _add_imitate_execute(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--execute",
        action="store_true",
        help="then run Result.json on the simulated arm (needs --task for the positions); "
        "writes execution.json and execution.mp4",
    )


def _check_imitate_execute(args: argparse.Namespace) -> None:
    from longvil.execution_step import check_imitate_execute

    check_imitate_execute(getattr(args, "execute", False), args.task)


def _imitate_execute(out: Path, task: Path, progress: bool) -> None:
    from longvil.execution_step import imitate_execute

    imitate_execute(out, task, progress)


def _print_execution_files(out: Path) -> None:
    print(f"wrote {out / 'execution.json'}, {out / 'execution.mp4'}")


# --------------------------------------------------------------------------------------------


COMMANDS: list[Callable[[argparse._SubParsersAction[_Parser]], None]] = [
    _add_keyframes,
    _add_imitate,
    _add_eval,
    _add_report,
    _add_synth,
    _add_bench,
    _add_demo,
    _add_execute,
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
    for noisy in ("httpx", "httpcore", "httpx2", "httpcore2", "openai"):
        logging.getLogger(noisy).setLevel(logging.DEBUG if verbose else logging.WARNING)
    from longvil.redact import install_log_filter

    install_log_filter()  # no log line carries a key, a password or a URL's credentials


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error already printed in one line
        return exc.code if isinstance(exc.code, int) else 2
    _setup_logging(args.verbose)
    handler: Handler = args.handler
    try:
        return handler(args)
    except LongvilError as exc:
        from longvil.redact import redact_text

        print(f"longvil: error: {redact_text(str(exc))}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:  # Ctrl-C: 130; SIGTERM (bench run): 143
        print("longvil: interrupted", file=sys.stderr)
        return int(getattr(exc, "exit_code", 130))
    except ImportError as exc:  # an optional package missing where no check caught it earlier
        err = missing_extra(exc, f"longvil {args.command}")
        if err is None:
            raise
        print(f"longvil: error: {err}", file=sys.stderr)
        return err.exit_code
    except BrokenPipeError:
        return 0
    except OSError as exc:  # a write that failed mid-run (disk full, ...): one line, exit 1/2
        out = error_of(exc, str(exc.filename) if exc.filename else "an output file")
        print(f"longvil: error: {out}", file=sys.stderr)
        return out.exit_code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
