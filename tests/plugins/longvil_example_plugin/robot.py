"""A robot (``longvil.robots``): a factory ``(TaskSample) -> context manager of a Robot`` — here
a ``@contextmanager`` function.  This robot is a kinematic stand-in (no physics, no arm): it
keeps each object's pose, puts a placed object 0.10 m from its reference along the relation's
axis (``top``/``into``: onto / into it) and reports the scene it believes in."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from longvil.bench.dataset import TaskSample
from longvil.domain import Relation
from longvil.robot import (
    NOTHING_AHEAD,
    Clock,
    DrawerReading,
    LookAhead,
    ObjectReading,
    PhysicalState,
    RobotFailure,
)

Target = tuple[str, Relation | None]
_OFFSET = {"left": (-0.10, 0.0), "right": (0.10, 0.0), "front": (0.0, 0.10), "behind": (0.0, -0.10)}
TRAVEL = 0.15


class KinematicRobot:
    def __init__(self, task: TaskSample) -> None:
        self.pose = {n: (p.x, p.y, p.z) for n, p in task.positions.items()}
        self.support: dict[str, tuple[str, str | None]] = {n: ("table", None) for n in self.pose}
        self.drawers = {
            n: (TRAVEL if task.drawer_open else 0.0) for n in self.pose if n == "drawer"
        }
        self.held: str | None = None
        self.at: Target | None = None
        self.ticks = 0
        self.closed = False

    def getpos(
        self, obj: str, rel: Relation | None = None, *, ahead: LookAhead = NOTHING_AHEAD
    ) -> Target:
        if obj not in self.pose:
            raise RobotFailure("no_target", f"no {obj} in the scene")
        return obj, rel

    def moveto(
        self, target: Target, *, label: str = "moveto", ahead: LookAhead = NOTHING_AHEAD
    ) -> None:
        self.ticks += 10
        self.at = target

    def pick(self, label: str = "pick") -> str:
        if self.at is None or self.at[1] is not None:
            raise RobotFailure("grasp", f"{label}: the hand is at no object")
        self.held = self.at[0]
        self.support[self.held] = ("held", None)
        return self.held

    def place(self, label: str = "place") -> str:
        if self.held is None or self.at is None or self.at[1] is None:
            raise RobotFailure("not_held", f"{label}: nothing held, or no place target")
        obj, (ref, rel) = self.held, self.at
        rx, ry, rz = self.pose[ref]
        if rel.value in _OFFSET:
            dx, dy = _OFFSET[rel.value]
            self.pose[obj] = (rx + dx, ry + dy, self.pose[obj][2])
            self.support[obj] = ("table", None)
        else:
            self.pose[obj] = (rx, ry, rz + 0.05)
            self.support[obj] = ("on" if rel is Relation.TOP else "in", ref)
        self.held = None
        return obj

    def open(self, label: str = "open") -> None:
        for d in self.drawers:
            self.drawers[d] = TRAVEL

    def close(self, label: str = "close") -> None:
        for d in self.drawers:
            self.drawers[d] = 0.0

    def retreat(self, label: str = "retreat") -> None:
        self.ticks += 1

    def read_back(self) -> PhysicalState:
        objects = {
            n: ObjectReading(n, self.support[n][0], self.support[n][1], self.pose[n], 0.0)  # type: ignore[arg-type]
            for n in self.pose
        }
        drawers = {n: DrawerReading(n, ext, TRAVEL) for n, ext in self.drawers.items()}
        return PhysicalState(objects, drawers, self.held)

    def clock(self) -> Clock:
        return Clock(self.ticks, 0.01)

    def notes(self) -> list[str]:
        return ["kinematic example robot: no physics"]


@contextmanager
def open_robot(task: TaskSample) -> Iterator[KinematicRobot]:
    robot = KinematicRobot(task)
    try:
        yield robot
    finally:
        robot.closed = True
