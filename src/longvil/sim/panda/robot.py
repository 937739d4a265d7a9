"""The simulated Panda as a :class:`~longvil.robot.Robot`: the robot language's verbs over the
:class:`~longvil.sim.panda.arm.Arm` (see :mod:`longvil.sim.panda` for what each one does)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from longvil.domain import Relation
from longvil.robot import NOTHING_AHEAD, Clock, LookAhead, PhysicalState, RobotFailure
from longvil.sim._pybullet import pb
from longvil.sim.kinematics import transform
from longvil.sim.panda.arm import FINGER_MAX, FINGER_STEPS, HAND_LINK, TIME_STEP, Arm, StepHook
from longvil.sim.panda.drawer import operate
from longvil.sim.panda.geometry import down_rotation
from longvil.sim.panda.grasping import close_on, grasp_plans
from longvil.sim.panda.motion import first_reachable, goal_choice, retreat, travel
from longvil.sim.panda.placement import DROP_SETTLE_STEPS, RELEASE_OPEN, locate, reachable_place
from longvil.sim.panda.values import Grasp, Target
from longvil.sim.readback import read_state
from longvil.sim.scene import Scene

RELEASE_STEPS = 60
SETTLE_OBJECT_STEPS = 60
#: most steps to let the scene come to rest before reading it back, and the speed (m/s) below
#: which a body is at rest
REST_STEPS = 240
REST_SPEED = 0.005


class Panda(Arm):
    """The simulated Franka Emika Panda on a scene: a :class:`~longvil.robot.Robot`.

    ``visual=False`` loads the arm without its (large) visual meshes, for runs that render nothing.
    ``on_step`` is called after every physics step (a video recorder hooks in here).
    """

    def __init__(
        self, scene: Scene, *, visual: bool = True, on_step: StepHook | None = None
    ) -> None:
        super().__init__(scene, visual=visual, on_step=on_step)
        #: the look-ahead :meth:`getpos` and :meth:`moveto` use when given none
        self.ahead = NOTHING_AHEAD
        self.release_open = RELEASE_OPEN

    def _ahead(self, ahead: LookAhead | None) -> LookAhead:
        return self.ahead if ahead is None else ahead

    # -- the robot language ---------------------------------------------------------------------

    def getpos(
        self, obj: str, rel: Relation | None = None, *, ahead: LookAhead | None = None
    ) -> Target:
        """Where ``obj`` is (``rel`` None) or where the held object goes relative to it."""
        return locate(self, obj, rel, self._ahead(ahead))

    def moveto(
        self, target: Target, *, label: str = "moveto", ahead: LookAhead | None = None
    ) -> None:
        """Hover, cross and descend to ``target`` (a grasp pose for a pick, a place pose else).

        ``ahead``: what the rest of the program does (default: :attr:`ahead`)."""
        ahead = self._ahead(ahead)
        self.step_label = label
        allow_down: set[tuple[int, int | None]] = set()
        self.release_open = RELEASE_OPEN
        drop = target.rel is Relation.INTO and self.held is not None
        if target.rel is None:
            if self.held is not None and target.obj == self.held.obj:
                raise RobotFailure("no_target", f"{label}: the {target.obj} is in the gripper")
            try:
                plans = grasp_plans(self, target.obj)
            except RobotFailure as exc:
                raise RobotFailure(exc.kind, f"{label}: {exc.reason}") from None
            goal, opening = first_reachable(self, plans, label)
            allow_down = {(self.scene.bodies[target.obj], None)}
        elif self.held is not None:
            goal, self.release_open, target = reachable_place(self, target, label, ahead)
            opening = -1.0
        else:
            p = target.position
            goal = transform(down_rotation((0.0, 1.0, 0.0)), (p[0], p[1], p[2] + 0.05))
            opening = -1.0
        if target.rel is not None:
            pivot = target.position if self.held is not None else None
            goal = goal_choice(self, goal, label, pivot)
        travel(self, goal, label, opening, allow_down, drop=drop)
        self.at = target

    def pick(self, label: str = "pick()") -> str:
        """Close the gripper on the object at the tool; constrain it once both fingers touch it."""
        self.step_label = label
        if self.held is not None:
            raise RobotFailure(
                "not_held", f"{label}: the gripper already holds the {self.held.obj}"
            )
        if self.at is None or self.at.rel is not None:
            raise RobotFailure("no_target", f"{label}: the arm was not moved to an object")
        obj = self.at.obj
        body = self.scene.bodies[obj]
        self.allowed = {(body, None)}
        try:
            close_on(self, body, None, f"the {obj}", label)
        finally:
            self.allowed = set()
        tool = self.tool_pose()
        hand = self.link_com(self.body, HAND_LINK)
        objp = self.object_pose(obj)
        below = [
            c
            for c in pb.getContactPoints(bodyA=body, physicsClientId=self.client)
            if int(c[2]) != self.body
        ]
        lowest = min((float(c[5][2]) for c in below), default=objp[2, 3] - self.spec(obj).half[2])
        cid = self.fix(HAND_LINK, hand, body, -1, objp)
        self.held = Grasp(
            obj, cid, np.linalg.inv(tool) @ objp, objp[:3, :3].copy(), float(objp[2, 3]) - lowest
        )
        # what it stood on or in may still touch it while it is lifted off
        self.released = {(int(c[2]), int(c[4])) for c in below}
        return obj

    def place(self, label: str = "place()") -> str:
        """Let go of the held object where the arm is."""
        self.step_label = label
        if self.held is None:
            raise RobotFailure("not_held", f"{label}: the gripper holds nothing")
        if self.at is None or self.at.rel is None:
            raise RobotFailure("no_target", f"{label}: the arm was not moved to a place target")
        obj = self.held.obj
        pb.removeConstraint(self.held.constraint, physicsClientId=self.client)
        body = self.scene.bodies[obj]
        self.held = None
        self.allowed = {(body, None)}
        now = self.fingers()
        opening = self.release_open
        self.finger_target = [min(now[0] + opening, FINGER_MAX), min(now[1] + opening, FINGER_MAX)]
        try:
            for _ in range(RELEASE_STEPS):
                self.step()
                a, b = self.fingers()
                if abs(a - self.finger_target[0]) < 5e-4 and abs(b - self.finger_target[1]) < 5e-4:
                    break
            self.wait(SETTLE_OBJECT_STEPS)
            if self.at.rel is Relation.INTO:
                # dropped in over the rim: wait for it to come to rest
                for _ in range(DROP_SETTLE_STEPS):
                    v, w = pb.getBaseVelocity(body, physicsClientId=self.client)
                    if max(abs(c) for c in (*v, *w)) < 0.01:
                        break
                    self.step()
            if not self.rests(body):
                # still hanging between the fingers (friction): open them all the way
                self.finger_target = [FINGER_MAX, FINGER_MAX]
                self.wait(FINGER_STEPS)
                self.wait(SETTLE_OBJECT_STEPS)
                if not self.rests(body):
                    raise RobotFailure(
                        "grasp", f"{label}: the {obj} did not come free of the fingers"
                    )
        finally:
            self.allowed = set()
        self.released = {(body, None)}
        return obj

    def open(self, label: str = "open()") -> None:
        """Pull the drawer open by its handle."""
        operate(self, True, label)

    def close(self, label: str = "close()") -> None:
        """Push the drawer shut by its handle."""
        operate(self, False, label)

    def drawer(self, to_open: bool, label: str | None = None) -> None:
        """``open()`` (``to_open``) or ``close()``."""
        operate(self, to_open, label)

    def retreat(self, label: str = "retreat") -> None:
        """Lift the hand clear of everything below it (the end of a program)."""
        retreat(self, label)

    # -- read-back ------------------------------------------------------------------------------

    def settle(self) -> None:
        """Step until every object is at rest (at most :data:`REST_STEPS` steps, and at least
        a few: contacts exist only once the engine has run).  No collision check: the arm is
        still."""
        bodies = list(self.scene.bodies.values())
        for _ in range(10):
            pb.stepSimulation(physicsClientId=self.client)
            self.motion.steps += 1
        for _ in range(REST_STEPS // 10):
            moving = False
            for b in bodies:
                v, _ = pb.getBaseVelocity(b, physicsClientId=self.client)
                if max(abs(c) for c in v) > REST_SPEED:
                    moving = True
                    break
            if not moving:
                return
            for _ in range(10):
                pb.stepSimulation(physicsClientId=self.client)
                self.motion.steps += 1
                if self.on_step is not None:
                    self.on_step(self)

    def read_back(self) -> PhysicalState:
        """Let the scene come to rest, then read it (:func:`~longvil.sim.readback.read_state`)."""
        self.settle()
        return self.reading()

    def reading(self) -> PhysicalState:
        """The scene as it is now (not settled)."""
        held = self.held.obj if self.held is not None else None
        return read_state(self.scene, held, self.body)

    def clock(self) -> Clock:
        """Simulated time: physics steps of :data:`TIME_STEP`."""
        return Clock(self.motion.steps, TIME_STEP)

    def notes(self) -> list[str]:
        return list(self.warnings)

    # -- the look-ahead field by field (scripts that set it by hand; the executor passes it) -------

    @property
    def pack(self) -> frozenset[str]:
        return self.ahead.pack

    @pack.setter
    def pack(self, value: set[str] | frozenset[str]) -> None:
        self.ahead = replace(self.ahead, pack=frozenset(value))

    @property
    def repick(self) -> bool:
        return self.ahead.repick

    @repick.setter
    def repick(self, value: bool) -> None:
        self.ahead = replace(self.ahead, repick=value)

    @property
    def picked_later(self) -> frozenset[str]:
        return self.ahead.picked_later

    @picked_later.setter
    def picked_later(self, value: set[str] | frozenset[str]) -> None:
        self.ahead = replace(self.ahead, picked_later=frozenset(value))

    @property
    def more_into(self) -> frozenset[str]:
        return self.ahead.more_into

    @more_into.setter
    def more_into(self, value: set[str] | frozenset[str]) -> None:
        self.ahead = replace(self.ahead, more_into=frozenset(value))

    @property
    def later_into(self) -> Mapping[str, tuple[str, ...]]:
        return self.ahead.later_into

    @later_into.setter
    def later_into(self, value: Mapping[str, Sequence[str]]) -> None:
        self.ahead = replace(self.ahead, later_into={k: tuple(v) for k, v in value.items()})
