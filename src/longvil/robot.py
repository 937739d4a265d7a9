"""The robot a program runs on: the robot language's six verbs and a read-back of the scene.

:func:`~longvil.sim.execute.execute_program` walks a parsed program and drives any :class:`Robot`:
the simulated Panda (:class:`longvil.sim.panda.Panda`, the default) or a driver of your own — a
real arm, another simulator, a dry run.  A robot implements

* ``getpos(obj, rel=None, *, ahead)`` → a target of the robot's own type (``T``): where ``obj``
  is, or where the held object goes relative to it.  The executor calls it when the program's
  ``moveto`` uses the variable, so the target is computed from the scene as it is *then*;
* ``moveto(target, *, label, ahead)`` — move the hand there (a grasp pose for a pick target,
  a release pose for a place target);
* ``pick(label)`` / ``place(label)`` — close on the object at the hand / let go of the held one;
  both return the object's name;
* ``open(label)`` / ``close(label)`` — the scene's drawer;
* ``retreat(label)`` — back off at the end of a program;
* ``read_back()`` — the scene as it is now, once it has come to rest (:class:`PhysicalState`:
  what each object rests on, the drawers, what is held), compared with the strict world's
  prediction;
* ``clock()`` — the robot's own time (:class:`Clock`: simulated steps, or a real clock);
* ``notes()`` — what the robot did differently from the plain plan (a placement nudged to stay
  in reach, a hand that leant), reported as warnings.

A step the robot cannot carry out raises :class:`RobotFailure` (a kind and a reason): that is a
result of the program, reported with its line, not a crash.  ``label`` names the program line
in those reasons.  ``ahead`` (:class:`LookAhead`) is what the rest of the program will do; the
executor computes it before every move (:func:`look_ahead`), and a robot may use it — the Panda
packs a container that more objects go into and leaves room for the fingers where an object is
picked up again — or ignore it.

:func:`robot_problems` checks an object against this protocol by its methods' *signatures*
(``isinstance(x, Robot)`` only checks that the names exist).

Robots by name: :data:`ROBOTS` (``longvil execute --robot NAME``, ``execute_program(...,
robot=NAME)``) holds factories ``(task) -> context manager of a Robot`` — ``panda-sim`` built in,
others from the ``longvil.robots`` entry-point group (docs/extending.md); :func:`open_robot`
opens one at a task's scene, checks it, and closes it when the run ends.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, NamedTuple, Protocol, TypeVar, runtime_checkable

from longvil.domain import Op, Relation
from longvil.errors import ConfigError
from longvil.registry import Registry, callable_entry
from longvil.signatures import protocol_problems
from longvil.world.strict import Support, WorldState

if TYPE_CHECKING:
    from longvil.bench.dataset import TaskSample
    from longvil.program.compile import LocatedAction

FailureKind = Literal[
    "unreachable", "grasp", "collision", "drawer", "no_target", "not_held", "no_room", "timeout"
]
SupportTag = Literal["table", "on", "in", "held", "floor", "nothing"]
Vec3 = tuple[float, float, float]

#: the drawer counts as open (closed) within this distance of fully open (closed)
DRAWER_STATE_TOLERANCE = 0.02
#: an object whose up axis leans more than this is reported as toppled
TOPPLED_DEG = 30.0


class RobotFailure(Exception):
    """A step the arm could not carry out (a result of the program, not a crash)."""

    def __init__(self, kind: FailureKind, reason: str) -> None:
        self.kind = kind
        self.reason = reason
        super().__init__(reason)


@dataclass(frozen=True)
class LookAhead:
    """What the rest of the program does, as seen before a move (see :func:`look_ahead`).

    ``pack``: containers that an ``into`` after this action fills further (packed tightly,
    leaving room) — empty when the object put in now is picked up again; ``repick``: the object
    held now is picked up again later; ``picked_later``: objects picked up after this action;
    ``more_into``: containers that an ``into`` later in the program fills; ``later_into``:
    container → the objects later ``into`` actions put there, in program order.
    """

    pack: frozenset[str] = frozenset()
    repick: bool = False
    picked_later: frozenset[str] = frozenset()
    more_into: frozenset[str] = frozenset()
    later_into: Mapping[str, tuple[str, ...]] = field(default_factory=dict)


#: the look-ahead of a move with nothing after it
NOTHING_AHEAD = LookAhead()


def _held_at(located: Sequence[LocatedAction], k: int) -> str | None:
    """The object the last pick up to action ``k`` took (what is held during it)."""
    return next(
        (la.action.obj for la in reversed(located[: k + 1]) if la.action.op is Op.PICK), None
    )


def look_ahead(located: Sequence[LocatedAction], k: int) -> LookAhead:
    """The :class:`LookAhead` of action ``k`` of a program's atomic actions ``located``."""
    rest = located[k + 1 :]
    held = _held_at(located, k)
    repick = any(la.action.op is Op.PICK and la.action.obj == held for la in rest)
    into = [
        la.action.obj
        for la in rest
        if la.action.op is Op.PLACE and la.action.rel is Relation.INTO and la.action.obj
    ]
    later_into: dict[str, list[str]] = {}
    for i, la in enumerate(located):
        a = la.action
        if i > k and a.op is Op.PLACE and a.rel is Relation.INTO and a.obj:
            put = _held_at(located, i - 1)
            if put is not None:
                later_into.setdefault(a.obj, []).append(put)
    return LookAhead(
        pack=frozenset() if repick else frozenset(into),
        repick=repick,
        picked_later=frozenset(
            la.action.obj for la in rest if la.action.op is Op.PICK and la.action.obj
        ),
        more_into=frozenset(into),
        later_into={c: tuple(objs) for c, objs in later_into.items()},
    )


class Clock(NamedTuple):
    """A robot's time: ``ticks`` (an integer count) of ``tick`` seconds each.

    A simulator counts its physics steps; a real arm may return ``Clock(time.monotonic_ns(),
    1e-9)``.  Durations are ``(later.ticks - earlier.ticks) * tick``, exact in the ticks.
    """

    ticks: int
    tick: float

    def seconds_since(self, earlier: Clock) -> float:
        return (self.ticks - earlier.ticks) * self.tick

    @property
    def seconds(self) -> float:
        return self.ticks * self.tick


@dataclass(frozen=True)
class ObjectReading:
    """What an object rests on (``ref``: the object under or around it), where and how tilted."""

    name: str
    support: SupportTag
    ref: str | None
    position: Vec3
    tilt_deg: float

    @property
    def toppled(self) -> bool:
        return self.tilt_deg > TOPPLED_DEG

    def to_json(self) -> dict[str, object]:
        out: dict[str, object] = {"support": self.support}
        if self.ref is not None:
            out["ref"] = self.ref
        out["position"] = [round(v, 4) for v in self.position]
        if self.toppled:
            out["toppled"] = True
        return out


@dataclass(frozen=True)
class DrawerReading:
    name: str
    extension: float
    travel: float

    @property
    def state(self) -> Literal["open", "closed", "ajar"]:
        if self.extension >= self.travel - DRAWER_STATE_TOLERANCE:
            return "open"
        if self.extension <= DRAWER_STATE_TOLERANCE:
            return "closed"
        return "ajar"


@dataclass(frozen=True)
class PhysicalState:
    """A scene read back from the robot's world (poses and contacts, or a perception stack)."""

    objects: dict[str, ObjectReading]
    drawers: dict[str, DrawerReading]
    held: str | None

    def world_state(self) -> WorldState:
        """As a strict-world state (what :func:`state_differences` compares)."""
        supports: dict[str, Support] = {}
        for name, r in self.objects.items():
            if r.support == "table":
                supports[name] = Support("table", None, r.position[0], r.position[1])
            elif r.support in ("on", "in"):
                supports[name] = Support("on" if r.support == "on" else "in", r.ref)
            elif r.support == "held":
                supports[name] = Support("on", "the gripper")
            elif r.support == "floor":
                supports[name] = Support("on", "the floor")
            else:
                supports[name] = Support("on", "nothing")
        for name in self.drawers:
            supports[name] = Support("table", None, *self.objects[name].position[:2])
        # a drawer that is ajar is neither open nor closed: report it as the opposite of closed
        drawers = {n: d.state != "closed" for n, d in self.drawers.items()}
        return WorldState(supports, self.held, drawers)

    def notes(self) -> list[str]:
        out = []
        for d in self.drawers.values():
            if d.state == "ajar":
                out.append(f"{d.name} is ajar ({d.extension:.3f} m of {d.travel:.3f} m out)")
        for r in self.objects.values():
            if r.toppled and r.name not in self.drawers:
                out.append(f"{r.name} toppled over ({r.tilt_deg:.0f}° from upright)")
        return out

    def to_json(self) -> dict[str, object]:
        return {
            "objects": {n: r.to_json() for n, r in self.objects.items()},
            "held": self.held,
            "drawers": {
                n: {"state": d.state, "extension": round(d.extension, 4)}
                for n, d in self.drawers.items()
            },
        }


T = TypeVar("T")


@runtime_checkable
class Robot(Protocol[T]):
    """A robot that runs the robot language (see the module docstring)."""

    def getpos(self, obj: str, rel: Relation | None = None, *, ahead: LookAhead = ...) -> T:
        """Where ``obj`` is (``rel`` None), or where the held object goes relative to it."""
        ...

    def moveto(self, target: T, *, label: str = ..., ahead: LookAhead = ...) -> None:
        """Move the hand to ``target`` (what :meth:`getpos` returned)."""
        ...

    def pick(self, label: str = ...) -> str:
        """Grasp the object at the hand; its name."""
        ...

    def place(self, label: str = ...) -> str:
        """Let go of the held object where the hand is; its name."""
        ...

    def open(self, label: str = ...) -> None:
        """Pull the scene's drawer open."""
        ...

    def close(self, label: str = ...) -> None:
        """Push the scene's drawer shut."""
        ...

    def retreat(self, label: str = ...) -> None:
        """Back the hand off what it last touched (the end of a program)."""
        ...

    def read_back(self) -> PhysicalState:
        """The scene once it has come to rest."""
        ...

    def clock(self) -> Clock:
        """The robot's time now."""
        ...

    def notes(self) -> list[str]:
        """What the robot did differently from the plain plan, so far."""
        ...


ROBOT_METHODS = (
    "getpos",
    "moveto",
    "pick",
    "place",
    "open",
    "close",
    "retreat",
    "read_back",
    "clock",
    "notes",
)


def robot_problems(robot: object) -> list[str]:
    """What keeps ``robot`` (an instance, or a class) from being a :class:`Robot`: missing
    methods, or methods that cannot be called the way the executor calls them (by their
    signatures; empty: none)."""
    return protocol_problems(robot, Robot, ROBOT_METHODS, types_too=False)


def is_robot(robot: object) -> bool:
    """Does ``robot`` implement :class:`Robot`, signatures included?"""
    return not robot_problems(robot)


# --------------------------------------------------------------------------------------------
# Robots by name (``longvil execute --robot NAME``)

#: opens a robot at a task's scene: ``with factory(task) as robot: ...`` (closed after the run)
RobotFactory = Callable[["TaskSample"], AbstractContextManager[Robot[Any]]]

#: the robot a program runs on unless told otherwise
DEFAULT_ROBOT = "panda-sim"

#: the robots by name; packages add theirs through the ``longvil.robots`` entry-point group —
#: the target is a :data:`RobotFactory`, e.g. a ``@contextmanager`` function of the task
#: (docs/extending.md)
ROBOTS: Registry[RobotFactory] = Registry("robot", "longvil.robots", check=callable_entry("robot"))
ROBOTS.register(DEFAULT_ROBOT, "longvil.sim.panda_scene:open_panda")


@contextmanager
def open_robot(name: str, task: TaskSample) -> Iterator[Robot[Any]]:
    """The robot registered as ``name``, standing at ``task``'s scene, checked against
    :class:`Robot` by its signatures; closed (its context left) when the block ends."""
    opened = ROBOTS.get(name)(task)
    if not isinstance(opened, AbstractContextManager):
        raise ConfigError(
            f"robot {name!r}: its factory returned a {type(opened).__name__}, not a context "
            "manager (write it as a @contextmanager function that yields the robot)"
        )
    with opened as robot:
        problems = robot_problems(robot)
        if problems:
            raise ConfigError(f"robot {name!r} is not a Robot: {'; '.join(problems)}")
        yield robot
