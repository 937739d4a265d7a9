"""Any :class:`longvil.robot.Robot` runs a program through ``execute_program(robot=...)``: a
user-written robot (a dry run over the strict world that records its calls, no physics), the
protocol's signature check, the look-ahead the executor passes, and the simulated Panda passed
in by hand giving the same run as the default."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from longvil.domain import Action, Relation
from longvil.errors import ConfigError
from longvil.program.compile import interpret_prefix
from longvil.program.dsl import parse_prefix
from longvil.robot import (
    NOTHING_AHEAD,
    Clock,
    DrawerReading,
    LookAhead,
    ObjectReading,
    PhysicalState,
    Robot,
    RobotFailure,
    is_robot,
    look_ahead,
    robot_problems,
)
from longvil.sim.execute import execute_program, ground_truth_program
from longvil.world.strict import StrictWorld
from tests.sim.support import BLOCKS, blocks_and_box_task, blocks_task

DRAWER_TRAVEL = 0.15


class DryRunRobot:
    """A robot a user might write: no arm, just the strict world, and a log of every call."""

    def __init__(self, world: StrictWorld, fail_on: str | None = None) -> None:
        self.world = world
        self.fail_on = fail_on
        self.calls: list[tuple[object, ...]] = []
        self.aheads: list[LookAhead] = []
        self.target: tuple[str, Relation | None] | None = None
        self.ticks = 0

    def getpos(
        self, obj: str, rel: Relation | None = None, *, ahead: LookAhead = NOTHING_AHEAD
    ) -> tuple[str, Relation | None]:
        self.calls.append(("getpos", obj, rel))
        return obj, rel

    def moveto(
        self,
        target: tuple[str, Relation | None],
        *,
        label: str = "moveto",
        ahead: LookAhead = NOTHING_AHEAD,
    ) -> None:
        self.calls.append(("moveto", target, label))
        self.aheads.append(ahead)
        self.target = target
        self.ticks += 3

    def pick(self, label: str = "pick()") -> str:
        assert self.target is not None and self.target[1] is None
        obj = self.target[0]
        if obj == self.fail_on:
            raise RobotFailure("grasp", f"{label}: the {obj} slipped")
        self.world.apply(Action.pick(obj))
        self.calls.append(("pick", label))
        self.ticks += 1
        return obj

    def place(self, label: str = "place()") -> str:
        assert self.target is not None and self.target[1] is not None
        held = self.world.held
        assert held is not None
        self.world.apply(Action.place(*self.target))
        self.calls.append(("place", label))
        self.ticks += 1
        return held

    def open(self, label: str = "open()") -> None:
        self.world.apply(Action.open())
        self.calls.append(("open", label))

    def close(self, label: str = "close()") -> None:
        self.world.apply(Action.close())
        self.calls.append(("close", label))

    def retreat(self, label: str = "retreat") -> None:
        self.calls.append(("retreat", label))

    def read_back(self) -> PhysicalState:
        state = self.world.state()
        objects = {}
        for name, s in state.supports.items():
            xy = (s.x, s.y) if s.kind == "table" else (0.0, 0.0)
            objects[name] = ObjectReading(name, s.kind, s.ref, (*xy, 0.0), 0.0)
        drawers = {
            n: DrawerReading(n, DRAWER_TRAVEL if is_open else 0.0, DRAWER_TRAVEL)
            for n, is_open in state.drawers.items()
        }
        return PhysicalState(objects, drawers, state.held)

    def clock(self) -> Clock:
        return Clock(self.ticks, 0.5)

    def notes(self) -> list[str]:
        return ["a dry run: nothing moved"]


def test_a_user_written_robot_runs_the_ground_truth_program(tmp_path: Path) -> None:
    task = blocks_task(tmp_path)
    robot = DryRunRobot(StrictWorld(task.object_list, task.xy()))
    assert isinstance(robot, Robot) and is_robot(robot)
    res = execute_program(task, ground_truth_program(task), robot=robot)
    assert res.ok and res.matches_symbolic, (res.errors, res.differences)
    assert res.planned_actions == 4 and [s.action for s in res.steps] == BLOCKS["action_sequences"]
    assert robot.calls[:4] == [
        ("getpos", "orange cube", None),
        ("moveto", ("orange cube", None), "line 2: moveto"),
        ("pick", "line 3: pick()"),
        ("getpos", "red cylinder", Relation.TOP),
    ]
    assert robot.calls[-1] == ("retreat", "the end: back off")
    # the robot's own clock: 3 ticks a move, 1 a pick or place, half a second each
    assert [s.sim_seconds for s in res.steps] == [2.0, 2.0, 2.0, 2.0]
    assert res.sim_seconds == 8.0
    assert res.warnings == ["a dry run: nothing moved"]
    assert res.to_json()["physical"]["objects"]["orange cube"] == {
        "support": "on",
        "ref": "red cylinder",
        "position": [0.0, 0.0, 0.0],
    }


def test_a_robot_failure_ends_the_run_at_its_line_and_an_impossible_step_moves_nothing(
    tmp_path: Path,
) -> None:
    task = blocks_task(tmp_path)
    robot = DryRunRobot(StrictWorld(task.object_list, task.xy()), fail_on="green cuboid")
    res = execute_program(task, ground_truth_program(task), robot=robot)
    assert not res.ok
    assert [(e.kind, e.index, e.line) for e in res.errors] == [("grasp", 2, 9)]
    assert "slipped" in res.errors[0].message
    assert [s.ok for s in res.steps] == [True, True, False]
    assert ("retreat", "the end: back off") not in robot.calls  # no back-off after an error
    # placing with an empty hand: the strict world stops it before the robot is asked to move
    robot = DryRunRobot(StrictWorld(task.object_list, task.xy()))
    res = execute_program(
        task, "p=getpos('red cylinder','left')\nmoveto(p)\nplace()\n", robot=robot
    )
    assert [(e.kind, e.line) for e in res.errors] == [("precondition", 3)]
    assert robot.calls == []


def test_the_look_ahead_is_passed_to_every_move(tmp_path: Path) -> None:
    """Into the box twice, the first object picked out again: what each move is told."""
    task = blocks_and_box_task(tmp_path)
    program = (
        "a=getpos('orange cube')\nmoveto(a)\npick()\n"
        "b=getpos('blue box','into')\nmoveto(b)\nplace()\n"
        "c=getpos('green cuboid')\nmoveto(c)\npick()\n"
        "d=getpos('blue box','into')\nmoveto(d)\nplace()\n"
        "e=getpos('orange cube')\nmoveto(e)\npick()\n"
        "f=getpos('red cylinder','left')\nmoveto(f)\nplace()\n"
    )
    robot = DryRunRobot(StrictWorld(task.object_list, task.xy()))
    res = execute_program(task, program, robot=robot)
    assert res.ok and res.matches_symbolic, (res.errors, res.differences)
    first_into = robot.aheads[1]
    assert first_into.repick  # the orange cube comes out again
    assert first_into.pack == frozenset()  # ... so it is given room, not packed in
    assert first_into.more_into == {"blue box"}
    assert first_into.picked_later == {"green cuboid", "orange cube"}
    assert first_into.later_into == {"blue box": ("green cuboid",)}
    second_into = robot.aheads[3]
    assert not second_into.repick and second_into.pack == frozenset()
    assert second_into.picked_later == {"orange cube"}
    assert robot.aheads[-1] == LookAhead()
    # the executor's look-ahead is the function of the program it documents
    located, _ = interpret_prefix(parse_prefix(program)[0])
    assert [look_ahead(located, k) for k in (1, 3, 5)] == robot.aheads[1:6:2]


class _NoKeywords:
    """Every name of the protocol, but ``moveto`` takes no ``label``/``ahead`` and ``pick``
    needs an argument the executor does not pass."""

    def getpos(
        self, obj: str, rel: Relation | None = None, *, ahead: LookAhead = NOTHING_AHEAD
    ) -> str:
        return obj

    def moveto(self, target: str) -> None:
        pass

    def pick(self, label: str, force: float) -> str:
        return ""

    def place(self, label: str = "") -> str:
        return ""

    def open(self, label: str = "") -> None:
        pass

    def close(self, label: str = "") -> None:
        pass

    def retreat(self, label: str = "") -> None:
        pass

    def read_back(self) -> PhysicalState:
        return PhysicalState({}, {}, None)

    def clock(self) -> Clock:
        return Clock(0, 1.0)

    notes = None


def test_the_protocol_is_checked_by_signatures_not_names(tmp_path: Path) -> None:
    bad = _NoKeywords()
    problems = robot_problems(bad)
    assert problems == [
        "moveto(): takes no keyword 'label'",
        "pick(): 'label' needs a default",
        "no method notes()",
    ]
    assert not is_robot(bad)
    with pytest.raises(TypeError, match=r"_NoKeywords is not a Robot: moveto\(\): takes no"):
        execute_program(blocks_task(tmp_path), "open()\n", robot=bad)
    from longvil.sim.panda import Panda

    assert robot_problems(Panda) == [] and robot_problems(DryRunRobot) == []


def test_a_video_needs_the_simulated_panda(tmp_path: Path) -> None:
    task = blocks_task(tmp_path)
    robot = DryRunRobot(StrictWorld(task.object_list, task.xy()))
    with pytest.raises(ConfigError, match="only of the simulated Panda"):
        execute_program(task, "open()\n", robot=robot, video=tmp_path / "run.mp4")


@pytest.mark.slow
def test_the_panda_passed_in_runs_as_the_default_one(tmp_path: Path) -> None:
    """Building the Panda yourself (on your own PyBullet client) and passing it gives the
    default run, to the digit."""
    from longvil.sim._pybullet import pb
    from longvil.sim.panda import Panda
    from longvil.sim.scene import build_scene

    task = blocks_task(tmp_path)
    program = ground_truth_program(task)
    default = execute_program(task, program)
    client = pb.connect(pb.DIRECT)
    try:
        panda = Panda(build_scene(client, task), visual=False)
        panda.settle()
        mine = execute_program(task, program, robot=panda)
    finally:
        pb.disconnect(client)
    a, b = default.to_json(), mine.to_json()
    for out in (a, b):
        out.pop("wall_seconds")
        for s in out["steps"]:
            s.pop("wall_seconds")
    assert a == b
    for name, r in default.physical.objects.items():
        p = mine.physical.objects[name].position
        assert all(math.isclose(u, v, abs_tol=1e-9) for u, v in zip(r.position, p, strict=True))


def test_a_robot_registered_by_name_is_opened_run_and_closed(tmp_path: Path) -> None:
    from collections.abc import Iterator
    from contextlib import contextmanager

    from longvil.robot import ROBOTS
    from longvil.world.strict import StrictWorld as World

    task = blocks_task(tmp_path)
    opened: list[DryRunRobot] = []
    closed: list[bool] = []

    @contextmanager
    def open_dry_run(t: object) -> Iterator[DryRunRobot]:
        assert t is task
        robot = DryRunRobot(World(task.object_list, task.xy()))
        opened.append(robot)
        try:
            yield robot
        finally:
            closed.append(True)

    ROBOTS.register("dry-run", open_dry_run)
    ROBOTS.register("not-a-context", lambda t: DryRunRobot(World(task.object_list, task.xy())))
    ROBOTS.register("bad-robot", "tests.sim.test_robot_protocol:_bad_robot")
    try:
        by_name = execute_program(task, ground_truth_program(task), robot="dry-run")
        by_hand = execute_program(
            task, ground_truth_program(task), robot=DryRunRobot(World(task.object_list, task.xy()))
        )
        assert by_name.ok and by_name.matches_symbolic and closed == [True]
        assert [s.action for s in by_name.steps] == [s.action for s in by_hand.steps]
        assert opened[0].calls[-1] == ("retreat", "the end: back off")
        with pytest.raises(ConfigError, match="only of the simulated Panda, not 'dry-run'"):
            execute_program(task, "open()\n", robot="dry-run", video=tmp_path / "run.mp4")
        with pytest.raises(ConfigError, match=r"not a context manager \(write it as a"):
            execute_program(task, "open()\n", robot="not-a-context")
        with pytest.raises(ConfigError, match=r"robot 'bad-robot' is not a Robot: moveto\(\)"):
            execute_program(task, "open()\n", robot="bad-robot")
        with pytest.raises(ConfigError, match=r"unknown robot 'ur5' \(valid: .*panda-sim"):
            execute_program(task, "open()\n", robot="ur5")
    finally:
        for name in ("dry-run", "not-a-context", "bad-robot"):
            ROBOTS.unregister(name)


def _bad_robot(task: object) -> Any:
    from contextlib import nullcontext

    return nullcontext(_NoKeywords())
