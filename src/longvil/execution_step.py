"""imitate → execute: run a run folder's ``Result.json`` on the robot and record the outcome.

The one path that ``longvil imitate --execute``, ``longvil execute`` and ``longvil bench run
--execute`` share: :func:`execute_file` runs a program file on the simulated Panda
(:func:`longvil.sim.execute.execute_program`) and writes ``execution.json``; :func:`execute_run`
does it for a run folder (its ``Result.json``, into the folder, before its report is written, so
the report shows it) and adds the **goal** check the execution-success metric reads
(:func:`goal_check`): whether the state the robot read back is the task's ground-truth final
state (the strict FSA criterion, on the physical state).  :class:`ExecutingSample` wraps a
``bench run`` sample function so that each sample is executed after its imitate — or, on resume,
when its folder has a ``Result.json`` but no ``execution.json``.

Nothing here runs before the method's outputs are written: the ground truth (positions, goal)
enters only after the prediction exists, as with the run report.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from longvil.bench.scorers import EXECUTION_FILE
from longvil.errors import DatasetError, LongvilError
from longvil.io_utils import atomic_write_text
from longvil.video_formats import EXECUTION

if TYPE_CHECKING:
    from longvil.bench.dataset import BenchSample, TaskSample
    from longvil.bench.sample_types import SampleFn
    from longvil.sim.execute import Execution

EXECUTION_VIDEO = "execution.mp4"
RESULT_FILE = "Result.json"

#: the run report's execution video: small, so that ``--execute`` costs seconds, not minutes
RUN_VIDEO_SIZE = (320, 180)
RUN_VIDEO_FPS = 15.0


def has_ground_truth(task: TaskSample) -> bool:
    return bool(task.code or task.action_sequences)


def goal_check(task: TaskSample, result: Execution) -> dict[str, Any]:
    """``{"reached", "differences"}``: whether the program ran to its end and the physical
    final state is the task's goal (``reached`` ``None`` with a ``reason`` when the task has no
    usable ground truth)."""
    from longvil.bench.metrics import reference_of
    from longvil.world.strict import state_differences

    if not has_ground_truth(task):
        return {"reached": None, "differences": [], "reason": "the task has no ground truth"}
    ref = reference_of(task)
    if ref.final is None:
        return {"reached": None, "differences": [], "reason": ref.error}
    diffs = state_differences(result.physical.world_state(), ref.final)
    if not result.ok:
        diffs = ["the program did not run to its end", *diffs]
    return {"reached": not diffs, "differences": diffs}


def execution_record(task: TaskSample, result: Execution, goal: bool) -> dict[str, Any]:
    """``execution.json``: the execution's own record, with the goal check when asked."""
    record = result.to_json()
    if goal:
        record["goal"] = goal_check(task, result)
    return record


def execute_file(
    task: TaskSample,
    program: Path,
    *,
    video: Path | None = None,
    size: tuple[int, int] = EXECUTION.size,
    fps: float = EXECUTION.fps,
    progress: bool = True,
    robot: str = "panda-sim",
) -> Execution:
    """Run ``program`` (a ``Result.json`` or a program file) on the task's scene, with a video
    of the run into ``video`` when given; ``robot``: a registered robot's name
    (:data:`longvil.robot.ROBOTS`)."""
    from longvil.progress import progress_bar
    from longvil.sim.execute import execute_program, read_program

    text = read_program(program)
    with progress_bar(desc="executing", unit="action", enabled=progress) as bar:

        def on_action(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        return execute_program(
            task, text, video=video, size=size, fps=fps, on_action=on_action, robot=robot
        )


def write_execution(path: Path, task: TaskSample, result: Execution, goal: bool = False) -> None:
    """Write ``execution.json`` (published by rename; finite numbers only)."""
    record = execution_record(task, result, goal)
    text = json.dumps(record, indent=2, ensure_ascii=False, allow_nan=False)
    atomic_write_text(path, text + "\n")


def execute_run(
    folder: Path, task: TaskSample, *, video: bool = True, progress: bool = True
) -> Execution:
    """Execute a run folder's ``Result.json``: ``execution.json`` (with the goal check when the
    task has a ground truth) and, with ``video``, ``execution.mp4`` into ``folder``."""
    result = execute_file(
        task,
        folder / RESULT_FILE,
        video=folder / EXECUTION_VIDEO if video else None,
        size=RUN_VIDEO_SIZE,
        fps=RUN_VIDEO_FPS,
        progress=progress,
    )
    write_execution(folder / EXECUTION_FILE, task, result, goal=has_ground_truth(task))
    return result


def check_imitate_execute(execute: bool, task: Path | None) -> None:
    """Before ``imitate`` runs: ``--execute`` needs a sample with the objects' positions."""
    if not execute:
        return
    from longvil.errors import ConfigError
    from longvil.sim.execute import load_execution_task

    if task is None:
        raise ConfigError(
            "--execute needs --task SAMPLE.json: the simulated scene is built from the sample's "
            "positions (the pipeline itself still sees only its object_list)"
        )
    load_execution_task(task)  # positions for every object, a scene that can exist


def imitate_execute(folder: Path, task_path: Path, progress: bool = True) -> Execution:
    """After ``imitate --execute``: run the produced Result.json on the simulated arm, write
    execution.json and execution.mp4 into the run folder (before its report is written, so the
    report shows them) and print the outcome."""
    from longvil.sim.execute import load_execution_task

    result = execute_run(folder, load_execution_task(task_path), video=True, progress=progress)
    print_execution(result)
    return result


def print_execution(result: Execution) -> None:
    """The execution's one-line summary and its errors and differences, for a terminal."""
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
    sys.stdout.flush()


# --------------------------------------------------------------------------------------------
# Before any work: can these tasks be executed at all?


def execution_problem(task: TaskSample) -> str | None:
    """Why the task's scene cannot be built for execution (no position for an object, two
    objects in one place), or ``None``."""
    from longvil.sim.execute import scene_problem

    missing = [o for o in task.object_list if o not in task.positions]
    if missing:
        return f"no position for {', '.join(missing)}"
    return scene_problem(task)


def check_executable(samples: Sequence[BenchSample]) -> None:
    """``bench run --execute`` refuses, before any work, a benchmark whose scenes cannot be
    built: a :class:`~longvil.errors.DatasetError` naming the first such task and the count."""
    bad: dict[str, str] = {}
    for s in samples:
        if s.id not in bad:
            problem = execution_problem(s.task)
            if problem is not None:
                bad[s.id] = problem
    if bad:
        first, why = next(iter(bad.items()))
        more = f" ({len(bad) - 1} other task(s) too)" if len(bad) > 1 else ""
        raise DatasetError(first, f"cannot be executed (--execute): {why}{more}", "positions")


# --------------------------------------------------------------------------------------------
# bench run --execute


class ExecutingSample:
    """A picklable ``bench run`` sample function: ``fn``'s imitate, then the execution of its
    ``Result.json`` (``execution.json``, ``execution.mp4`` with ``video``), then the run report
    again so that it shows the execution.

    :meth:`unfinished` and :meth:`finish` let the runner complete, on resume, a sample that has
    its ``Result.json`` but no ``execution.json`` (a run without ``--execute`` before).
    """

    def __init__(self, fn: SampleFn, video: bool = False) -> None:
        self.fn = fn
        self.video = video

    def __call__(self, sample: BenchSample, out_dir: Path) -> tuple[int, float]:
        calls, cost = self.fn(sample, out_dir)
        if (out_dir / RESULT_FILE).is_file():
            self.finish(sample, out_dir)
        return calls, cost

    def unfinished(self, folder: Path) -> bool:
        """A finished sample still to execute: a ``Result.json`` without ``execution.json``."""
        return (folder / RESULT_FILE).is_file() and not (folder / EXECUTION_FILE).is_file()

    def finish(self, sample: BenchSample, out_dir: Path) -> None:
        """Execute the sample's ``Result.json`` in ``out_dir`` and rewrite its run report."""
        from longvil.bench.runner import published_folder
        from longvil.harness.report import write_report

        try:
            execute_run(out_dir, sample.task, video=self.video, progress=False)
        except LongvilError as exc:
            raise LongvilError(f"execution: {exc}") from exc
        write_report(out_dir, sample.task, title=sample.key, location=published_folder(out_dir))


__all__ = [
    "EXECUTION_FILE",
    "EXECUTION_VIDEO",
    "ExecutingSample",
    "check_executable",
    "check_imitate_execute",
    "execute_file",
    "execute_run",
    "execution_problem",
    "execution_record",
    "goal_check",
    "imitate_execute",
    "print_execution",
    "write_execution",
]
