"""``longvil execute``: a program on the simulated Panda; also what ``imitate --execute`` runs."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from longvil.cli.options import add_video_options
from longvil.cli.parser import Subparsers
from longvil.errors import LongvilError
from longvil.extras import require
from longvil.outpaths import check_output_file, writing
from longvil.video_formats import EXECUTION

if TYPE_CHECKING:
    from longvil.sim.execute import Execution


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
    p.add_argument(
        "--robot",
        default="panda-sim",
        metavar="NAME",
        help="the robot: panda-sim (default, the simulated Panda) or a plug-in's (docs/extending.md)",
    )
    add_video_options(p, EXECUTION, noun="video", no_render="render nothing (no video)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar or lines")
    p.set_defaults(handler=run_execute)


def _execute_to(
    task_path: Path, program: Path, video: Path | None, json_path: Path | None,
    size: tuple[int, int], fps: float, progress: bool = True, robot: str = "panda-sim",
) -> Execution:  # fmt: skip
    from longvil.execution_step import execute_file, write_execution
    from longvil.sim.execute import load_execution_task

    task = load_execution_task(task_path)
    result = execute_file(
        task, program, video=video, size=size, fps=fps, progress=progress, robot=robot
    )
    if json_path is not None:
        with writing(json_path):
            write_execution(json_path, task, result)
    return result


def run_execute(args: argparse.Namespace) -> int:
    video = None if args.no_render else args.video
    for option, path in (("--video", video), ("--json", args.json)):
        if path is not None:
            check_output_file(path, option)
    from longvil.robot import DEFAULT_ROBOT

    require(  # PyBullet only for the simulated Panda: another robot brings its own driver
        "longvil execute",
        *(("longvil.sim._pybullet",) if args.robot == DEFAULT_ROBOT else ()),
        *(("imageio_ffmpeg",) if video is not None else ()),
    )
    from longvil.execution_step import print_execution

    result = _execute_to(
        args.task, args.program, video, args.json, args.size, args.fps, not args.no_progress,
        args.robot,
    )  # fmt: skip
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


def add_imitate_execute(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--execute",
        action="store_true",
        help="then run Result.json on the simulated arm (needs --task for the positions); "
        "writes execution.json and execution.mp4",
    )


def check_imitate_execute(args: argparse.Namespace) -> None:
    """Before the pipeline runs: ``--execute`` needs a sample with the objects' positions."""
    from longvil.execution_step import check_imitate_execute as check

    check(getattr(args, "execute", False), args.task)


def imitate_execute(out: Path, task: Path, progress: bool) -> None:
    """After ``imitate``: run the produced Result.json on the simulated arm (``--execute``)."""
    from longvil.execution_step import imitate_execute as execute

    execute(out, task, progress)


def print_execution_files(out: Path) -> None:
    print(f"wrote {out / 'execution.json'}, {out / 'execution.mp4'}")
