"""The simulated Panda standing at a task's scene: the ``panda-sim`` robot.

The one part of :mod:`longvil.sim.execute` that needs PyBullet, kept here so that executing a
program on another registered robot (a real arm's driver) does not need the ``sim`` extra.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from longvil.errors import SimulationError
from longvil.sim._pybullet import pb
from longvil.sim.panda import Panda
from longvil.sim.scene import build_scene
from longvil.tasks import TaskSample, check_positions
from longvil.video_formats import EXECUTION

if TYPE_CHECKING:
    from longvil.sim.execution_video import ExecutionVideo


@contextmanager
def panda_scene(
    task: TaskSample,
    video: str | Path | None = None,
    size: tuple[int, int] = EXECUTION.size,
    fps: float = EXECUTION.fps,
) -> Iterator[tuple[Panda, ExecutionVideo | None]]:
    """The simulated Panda at the task's scene (settled), and the recorder of its video."""
    from longvil.sim.execution_video import ExecutionVideo

    client = pb.connect(pb.DIRECT)
    if client < 0:  # pragma: no cover - PyBullet failure
        raise SimulationError("cannot start a PyBullet client")
    recorder: ExecutionVideo | None = None
    try:
        scene = build_scene(client, task)
        if video is not None:
            recorder = ExecutionVideo(Path(video), client, size, fps)
        panda = Panda(scene, visual=recorder is not None, on_step=recorder)
        panda.settle()
        yield panda, recorder
    finally:
        if recorder is not None:
            recorder.close()
        pb.disconnect(client)


@contextmanager
def open_panda(task: TaskSample) -> Iterator[Panda]:
    """``panda-sim``: the simulated Franka Panda at the task's scene (PyBullet, no window)."""
    check_positions(task)
    with panda_scene(task) as (panda, _):
        yield panda


__all__ = ["open_panda", "panda_scene"]
