"""``longvil execute``: a program on the simulated Panda; also what ``imitate --execute`` runs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from longvil import cli_types as num
from longvil.cli.parser import Subparsers
from longvil.errors import LongvilError
from longvil.extras import require
from longvil.outpaths import check_output_file, writing


def add_execute(sub: Subparsers) -> None:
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
    p.set_defaults(handler=run_execute)


def _print_execution(result: object) -> None:
    from longvil.sim.execute import Execution

    assert isinstance(result, Execution)
    n_done = sum(s.ok for s in result.steps)
    matches = "null" if result.matches_symbolic is None else str(result.matches_symbolic).lower()
    print(
        f"{result.task}: ok={str(result.ok).lower()} matches_symbolic={matches} "
        f"({n_done}/{result.planned_actions} actions, {result.sim_seconds:.1f} s simulated, "
        f"{result.wall_seconds:.1f} s wall)"
    )
    for e in result.errors:
        where = f"line {e.line}: " if e.line is not None else ""
        print(f"  error ({e.kind}): {where}{e.message}")
    if result.reason is not None:
        print(f"  not compared with the strict world: {result.reason}")
    for d in result.differences:
        print(f"  differs from the strict world: {d}")


def _execute_to(
    task_path: Path, program: Path, video: Path | None, json_path: Path | None,
    size: tuple[int, int], fps: float, progress: bool = True,
) -> object:  # fmt: skip
    from longvil.io_utils import atomic_write_text
    from longvil.progress import progress_bar
    from longvil.sim.execute import execute_program, load_execution_task, read_program

    task = load_execution_task(task_path)
    text = read_program(program)
    with progress_bar(desc="executing", unit="action", enabled=progress) as bar:

        def on_action(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        result = execute_program(task, text, video=video, size=size, fps=fps, on_action=on_action)
    if json_path is not None:
        text = json.dumps(result.to_json(), indent=2, ensure_ascii=False, allow_nan=False)
        with writing(json_path):
            atomic_write_text(json_path, text + "\n")
    return result


def run_execute(args: argparse.Namespace) -> int:
    video = None if args.no_render else args.video
    for option, path in (("--video", video), ("--json", args.json)):
        if path is not None:
            check_output_file(path, option)
    require(
        "longvil execute",
        "longvil.sim._pybullet",
        *(("imageio_ffmpeg",) if video is not None else ()),
    )
    result = _execute_to(
        args.task, args.program, video, args.json, args.size, args.fps, not args.no_progress
    )
    _print_execution(result)
    if video is not None:
        print(f"wrote {video}")
    if args.json is not None:
        print(f"wrote {args.json}")
    from longvil.sim.execute import Execution

    assert isinstance(result, Execution)
    bad = [e for e in result.errors if e.kind in BAD_PROGRAM_KINDS]
    if bad:  # the program does not fit the task: bad input (the JSON above still says why)
        where = f"line {bad[0].line}: " if bad[0].line is not None else ""
        raise LongvilError(f"{args.program}: {where}{bad[0].message}")
    return 0


#: errors that make ``execute`` exit 2: the program names an object the scene lacks, or is no
#: program of the robot language; a step the arm or the world refuses is a result (exit 0).
BAD_PROGRAM_KINDS = ("unknown_object", "program")


def add_imitate_execute(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--execute",
        action="store_true",
        help="then run Result.json on the simulated arm (needs --task for the positions); "
        "writes execution.json and execution.mp4",
    )


def check_imitate_execute(args: argparse.Namespace) -> None:
    """Before the pipeline runs: ``--execute`` needs a sample with the objects' positions."""
    if not getattr(args, "execute", False):
        return
    from longvil.errors import ConfigError

    if args.task is None:
        raise ConfigError(
            "--execute needs --task SAMPLE.json: the simulated scene is built from the sample's "
            "positions (the pipeline itself still sees only its object_list)"
        )
    from longvil.sim.execute import load_execution_task

    load_execution_task(args.task)  # positions for every object, a scene that can exist


#: the run report's execution video: small, so that ``--execute`` costs seconds, not minutes
IMITATE_VIDEO_SIZE = (320, 180)
IMITATE_VIDEO_FPS = 15.0


def imitate_execute(out: Path, task: Path, progress: bool) -> None:
    """After ``imitate``: run the produced Result.json on the simulated arm (``--execute``).

    Writes execution.json and execution.mp4 into the run folder, before its report is written,
    so the report shows them.
    """
    result = _execute_to(
        task, out / "Result.json", out / "execution.mp4", out / "execution.json",
        IMITATE_VIDEO_SIZE, IMITATE_VIDEO_FPS, progress,
    )  # fmt: skip
    _print_execution(result)


def print_execution_files(out: Path) -> None:
    print(f"wrote {out / 'execution.json'}, {out / 'execution.mp4'}")
