"""``longvil imitate``: one demonstration video to a robot program, by any method."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from longvil.cli.execute import (
    add_imitate_execute,
    check_imitate_execute,
    imitate_execute,
    print_execution_files,
)
from longvil.cli.options import add_pipeline_options, config_from_args
from longvil.cli.parser import Subparsers
from longvil.errors import LongvilError
from longvil.extras import require
from longvil.outpaths import check_output_dir

if TYPE_CHECKING:
    from longvil.agent.outputs import ImitationResult
    from longvil.methods import MethodRun


def _objects(text: str) -> list[str]:
    from longvil.domain import check_object_names

    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError("--objects takes a comma-separated list of names")
    try:
        return check_object_names(names)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_imitate(sub: Subparsers) -> None:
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
    add_pipeline_options(p)
    add_imitate_execute(p)
    p.set_defaults(handler=_run_imitate)


def _run_imitate(args: argparse.Namespace) -> int:
    from longvil.agent.frames import read_keyframes_arg
    from longvil.agent.pipeline import read_object_list
    from longvil.methods import GivenKeyframes, LongvilMethod, get_method
    from longvil.run_folder import staged_run

    check_imitate_execute(args)
    check_output_dir(args.out)
    require("longvil imitate", "cv2", "matplotlib")
    objects = args.objects if args.objects is not None else read_object_list(args.task)
    config = config_from_args(args)
    if "openai" in {config.backend, *config.roles.values()}:
        require("longvil imitate", "openai", "httpx")
    method = get_method(config.method, config)  # as bench run does: fails before any work
    given: GivenKeyframes | None = None
    if args.keyframes:
        if not isinstance(method, LongvilMethod):
            raise LongvilError(f"--keyframes is for LongVIL; {method.name} selects its own frames")
        given = GivenKeyframes(*read_keyframes_arg(args.keyframes))
    progress = not args.no_progress
    with staged_run(args.out) as stage:  # OUT appears whole, or marked failed (failure.json)
        try:
            if given is not None and isinstance(method, LongvilMethod):
                run = method.imitate(args.video, objects, stage, progress, keyframes=given)
            else:
                run = method.imitate(args.video, objects, stage, progress=progress)
            if args.execute:
                imitate_execute(stage, args.task, progress)
        finally:
            report = _write_run_report(stage, args.task, args.out)
    if run.result is not None:  # LongVIL: the plan, the calls and the budget
        _print_imitation(run.result)
    else:
        _print_method_run(method.name, run)
    if args.execute:
        print_execution_files(args.out)
    written = "plan.json, program.py, trace.json, " if run.result is not None else ""
    print(f"wrote {args.out / 'Result.json'}, {written}{report.name}")
    return 0


def _print_method_run(name: str, run: MethodRun) -> None:
    print(f"{name}: {len(run.action_sequences)} step(s)")
    for sentence in run.action_sequences:
        print(f"  {sentence}")
    for note in run.notes:
        print(f"  note: {note}")
    print(f"model calls: {run.calls}, cost ${run.cost_usd:.4f}")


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
