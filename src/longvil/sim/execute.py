"""Execute a robot program on a robot (the simulated Panda by default) and compare the outcome
with the strict world.

:func:`execute_program` builds the scene of a task from its ``positions`` (PyBullet ``DIRECT``,
no window), puts the :class:`~longvil.sim.panda.Panda` at the table — or takes any
:class:`~longvil.robot.Robot` given as ``robot`` — and walks the program's statements — parsed by
:func:`~longvil.program.dsl.parse_prefix`, never executed as Python:

* ``v=getpos(obj[, rel])`` binds ``v``; ``moveto(v)`` evaluates the target against the scene as it
  is *then* (what is held decides heights and room) and moves the arm;
* before the arm moves for an action, the strict world checks the action's preconditions (placing
  with an empty hand, ``into`` something that is not a container, ...): such a step is reported
  with its line and nothing moves;
* each move is told what the rest of the program does (:func:`~longvil.robot.look_ahead`);
* an action the arm cannot carry out (:class:`~longvil.robot.RobotFailure`: unreachable,
  failed grasp, collision, drawer stuck, no room) ends the run with that error.

Then the arm backs off, the scene settles, and the robot reads the final state back (the Panda:
:func:`~longvil.sim.readback.read_state`, from poses and contacts).  ``matches_symbolic`` says whether it equals the strict
world's prediction for the program (same support for every object, table positions within
:data:`~longvil.world.strict.POSITION_TOLERANCE` — the benchmark's own final-state tolerance, half
the relation distance, while the arm's placements land within millimetres — and the drawer in the
same state; when both end holding the same object, the rest is compared).  ``ok`` says whether
the program ran to its end without an error.  A program that never ran — empty, or invalid
before its first action — is ``ok=false`` with ``matches_symbolic`` ``None`` and the reason:
there is nothing to compare.

:func:`load_execution_task` reads the task strictly (:mod:`longvil.jsonio`: no NaN or infinite
position) and refuses an impossible scene — two objects whose footprints overlap on the table,
which the physics would scatter before the first action.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from longvil.domain import Action, Op, check_object_names
from longvil.errors import (
    ConfigError,
    DatasetError,
    LongvilError,
    PreconditionError,
    ProgramError,
)
from longvil.predictions import PredictionUnreadable, prediction_blocks
from longvil.program.compile import interpret_prefix
from longvil.program.dsl import Call, GetPos, MoveTo, join_blocks, parse_prefix
from longvil.robot import (
    DEFAULT_ROBOT,
    PhysicalState,
    Robot,
    RobotFailure,
    look_ahead,
    open_robot,
    robot_problems,
)
from longvil.tasks import TaskSample, check_positions, read_task_json, validate_task
from longvil.video_formats import EXECUTION
from longvil.world.strict import (
    POSITION_TOLERANCE,
    StrictWorld,
    Support,
    WorldState,
    state_differences,
)

if TYPE_CHECKING:
    from longvil.sim.panda import Touch


@dataclass(frozen=True)
class Issue:
    """An error of a run: what went wrong, at which action (0-based) and program line."""

    kind: str
    message: str
    index: int | None = None
    line: int | None = None
    action: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "message": self.message,
            "index": self.index,
            "line": self.line,
            "action": self.action,
        }


@dataclass
class StepRecord:
    """One atomic action as the arm ran it."""

    index: int
    line: int
    action: str
    ok: bool
    sim_seconds: float
    wall_seconds: float

    def to_json(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "line": self.line,
            "action": self.action,
            "ok": self.ok,
            "sim_seconds": round(self.sim_seconds, 3),
            "wall_seconds": round(self.wall_seconds, 3),
        }


def _finite(value: Any) -> Any:
    """``value`` with every non-finite float replaced by ``None`` (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


@dataclass
class Execution:
    task: str
    ok: bool
    #: ``None`` when the program never ran (``reason`` says why): nothing to compare
    matches_symbolic: bool | None
    physical: PhysicalState
    symbolic: WorldState
    differences: list[str]
    errors: list[Issue]
    steps: list[StepRecord]
    planned_actions: int
    touches: list[Touch] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    video: str | None = None
    #: why ``matches_symbolic`` is ``None``
    reason: str | None = None

    def to_json(self) -> dict[str, Any]:
        """The result as JSON values (finite numbers only: a non-finite one is ``null``)."""
        out: dict[str, Any] = _finite(self._json())
        return out

    def _json(self) -> dict[str, Any]:
        return {
            "task": self.task,
            "ok": self.ok,
            "matches_symbolic": self.matches_symbolic,
            "reason": self.reason,
            "errors": [e.to_json() for e in self.errors],
            "differences": self.differences,
            "physical": self.physical.to_json(),
            "symbolic": self.symbolic.to_json(),
            "position_tolerance": POSITION_TOLERANCE,
            "actions": {"planned": self.planned_actions, "executed": sum(s.ok for s in self.steps)},
            "steps": [s.to_json() for s in self.steps],
            "touches": [t.to_json() for t in self.touches],
            "warnings": self.warnings,
            "sim_seconds": round(self.sim_seconds, 3),
            "wall_seconds": round(self.wall_seconds, 3),
            "video": self.video,
        }


def symbolic_prediction(task: TaskSample, actions: list[Action]) -> tuple[WorldState, Issue | None]:
    """The strict world's final state for ``actions`` (up to the first violated precondition)."""
    world = StrictWorld(task.object_list, task.xy(), drawer_open=task.drawer_open)
    for i, a in enumerate(actions):
        try:
            world.apply(a, i)
        except PreconditionError as exc:
            return world.state(), Issue("precondition", exc.reason, i, None, str(a))
    return world.state(), None


def _clone(world: StrictWorld) -> StrictWorld:
    new = StrictWorld.__new__(StrictWorld)
    new.kinds = world.kinds
    new.supports = dict(world.supports)
    new.held = world.held
    new.drawers = dict(world.drawers)
    return new


#: Footprints may touch and overlap this much (m, along both axes) — published positions are
#: rounded to the centimetre; more is two objects in one place.
OVERLAP_TOLERANCE = 0.01


def scene_problem(task: TaskSample) -> str | None:
    """Why the task's scene cannot be built, or ``None``: two objects whose footprints on the
    table overlap by more than :data:`OVERLAP_TOLERANCE` along both axes stand in one place.

    Objects are sorted along x, so each is compared only with those whose footprints reach it
    along x: near-linear for a spread-out scene.
    """
    from longvil.sim.catalog import spec_of

    boxes: list[tuple[float, float, float, float, str]] = []
    for name, p in task.positions.items():
        try:
            hx, hy = spec_of(name).footprint
        except LongvilError:  # an object without a model: build_scene names it
            continue
        boxes.append((p.x - hx, p.x + hx, p.y - hy, p.y + hy, name))
    boxes.sort()
    for i, (ax0, ax1, ay0, ay1, a) in enumerate(boxes):
        for bx0, bx1, by0, by1, b in boxes[i + 1 :]:
            if bx0 > ax1 - OVERLAP_TOLERANCE:
                break
            over_x = min(ax1, bx1) - max(ax0, bx0)
            over_y = min(ay1, by1) - max(ay0, by0)
            if over_x > OVERLAP_TOLERANCE and over_y > OVERLAP_TOLERANCE:
                pa, pb_ = task.positions[a], task.positions[b]
                return (
                    f"the scene is impossible: {a!r} at ({pa.x:g}, {pa.y:g}) and {b!r} at "
                    f"({pb_.x:g}, {pb_.y:g}) overlap by {100 * over_x:.1f} x {100 * over_y:.1f} cm"
                )
    return None


def load_execution_task(path: str | Path) -> TaskSample:
    """A task file for :func:`execute_program`, read strictly: valid JSON with finite numbers
    only, object names without control characters, a position for every object, and a scene
    that can exist (:func:`scene_problem`).  Raises :class:`DatasetError` naming the file."""
    path = Path(path)
    data = read_task_json(path)
    names = data.get("object_list")
    if isinstance(names, list) and all(isinstance(n, str) for n in names):
        try:  # first: a name with a newline is the problem, not its missing position
            check_object_names(names)
        except ValueError as exc:
            raise DatasetError(path, str(exc), "object_list") from None
    task = validate_task(data, path)
    check_positions(task, path)
    problem = scene_problem(task)
    if problem is not None:
        raise DatasetError(path, problem, "positions")
    return task


def execution_differences(physical: WorldState, symbolic: WorldState) -> list[str]:
    """How the physical end state differs from the strict world's prediction.

    Unlike the benchmark's final-state criterion (where holding anything at the end fails),
    ending with an object in the hand is a state like any other: it matches when both hold
    the same object and everything else matches.
    """
    diffs: list[str] = []
    if physical.held != symbolic.held:
        diffs.append(
            f"the arm holds {physical.held or 'nothing'}, "
            f"the strict world {symbolic.held or 'nothing'}"
        )
    held = {physical.held, symbolic.held} - {None}
    supports_p: dict[str, Support] = dict(physical.supports)
    supports_s: dict[str, Support] = dict(symbolic.supports)
    for name in held:
        supports_p.pop(str(name), None)
        supports_s.pop(str(name), None)
    diffs += state_differences(
        WorldState(supports_p, None, physical.drawers),
        WorldState(supports_s, None, symbolic.drawers),
    )
    return diffs


StepCallback = Callable[[int, int], None]


def execute_program(
    task: TaskSample,
    program: str,
    *,
    video: str | Path | None = None,
    size: tuple[int, int] = EXECUTION.size,
    fps: float = EXECUTION.fps,
    on_action: StepCallback | None = None,
    robot: Robot[Any] | str | None = None,
) -> Execution:
    """Run ``program`` on the task's scene; ``video``: also write an MP4 of the run.

    ``robot``: any :class:`~longvil.robot.Robot` already standing at the task's scene (a real
    arm's driver, another simulator), or the name of a registered one
    (:data:`~longvil.robot.ROBOTS`: opened on the task's scene and closed after the run); by
    default (``None`` or ``"panda-sim"``) the simulated Panda on a PyBullet scene built from the
    task's ``positions``.  A video is recorded only of the simulated Panda.
    """
    check_positions(task)
    t0 = time.perf_counter()
    if isinstance(robot, str) and robot != DEFAULT_ROBOT:
        if video is not None:
            raise ConfigError(f"a video is recorded only of the simulated Panda, not {robot!r}")
        with open_robot(robot, task) as opened:
            return execute_program(task, program, on_action=on_action, robot=opened)
    if robot is not None and not isinstance(robot, str):
        problems = robot_problems(robot)
        if problems:
            raise TypeError(f"{type(robot).__name__} is not a Robot: {'; '.join(problems)}")
        if video is not None:
            raise ConfigError("a video is recorded only of the simulated Panda (robot=None)")
        return _walk(task, program, robot, _touches_of(robot), on_action, t0)
    from longvil.sim.panda_scene import panda_scene  # PyBullet: only for the simulated Panda

    with panda_scene(task, video, size, fps) as (panda, recorder):
        if recorder is not None:
            recorder.still(panda, 0.6)
        result = _walk(task, program, panda, panda.touches, on_action, t0)
        if recorder is not None:
            recorder.still(panda, 1.0)
    result.video = str(video) if video is not None else None
    result.wall_seconds = time.perf_counter() - t0
    return result


def _touches_of(robot: Robot[Any]) -> list[Touch]:
    """The simulated Panda's record of what its fingers touched; nothing for any other robot (a
    robot given by the caller is a Panda only if the Panda's module was ever imported)."""
    panda = sys.modules.get("longvil.sim.panda")
    return list(robot.touches) if panda is not None and isinstance(robot, panda.Panda) else []


def _walk(
    task: TaskSample,
    program: str,
    robot: Robot[Any],
    touches: list[Touch],
    on_action: StepCallback | None,
    t0: float,
) -> Execution:
    """Walk ``program`` on ``robot``: strict-world checks before each action, the look-ahead
    before each move, then back off, read the scene back and compare."""
    parsed, parse_error = parse_prefix(program)
    located, interp_error = interpret_prefix(parsed)
    program_error: ProgramError | None = interp_error if interp_error is not None else parse_error
    symbolic, _ = symbolic_prediction(task, [la.action for la in located])
    errors: list[Issue] = []
    steps: list[StepRecord] = []
    live = StrictWorld(task.object_list, task.xy(), drawer_open=task.drawer_open)
    env: dict[str, tuple[str, Any]] = {}
    k = 0  # the next atomic action
    start = robot.clock()
    t_action, c_action = time.perf_counter(), start
    stopped = False
    for st in parsed.statements:
        if k >= len(located) and not isinstance(st, GetPos):
            break  # the statement the interpreter stopped at: program_error says why
        la = located[k] if k < len(located) else None
        try:
            if isinstance(st, GetPos):
                env[st.var] = (st.obj, st.rel)
                continue
            if isinstance(st, MoveTo):
                obj, rel = env[st.var] if st.var is not None else (st.obj, st.rel)
                assert la is not None
                _clone(live).apply(la.action, k, la.line)  # nothing moves for an impossible step
                ahead = look_ahead(located, k)
                assert obj is not None  # the interpreter resolved the target
                target = robot.getpos(obj, rel, ahead=ahead)
                robot.moveto(target, label=f"line {st.line}: moveto", ahead=ahead)
                continue
            assert isinstance(st, Call) and la is not None
            live.apply(la.action, k, la.line)
            label = f"line {st.line}: {st.name}()"
            if la.action.op is Op.PICK:
                robot.pick(label)
            elif la.action.op is Op.PLACE:
                robot.place(label)
            elif la.action.op is Op.OPEN:
                robot.open(label)
            else:
                robot.close(label)
        except PreconditionError as exc:
            kind = "precondition"
            if la is not None and any(
                o is not None and o not in task.object_list for o in (la.action.obj,)
            ):
                kind = "unknown_object"
            errors.append(Issue(kind, exc.reason, k, exc.line, str(la.action) if la else None))
            stopped = True
        except RobotFailure as exc:
            errors.append(Issue(exc.kind, exc.reason, k, st.line, str(la.action) if la else None))
            stopped = True
        if stopped or isinstance(st, Call):
            assert la is not None
            now, c_now = time.perf_counter(), robot.clock()
            steps.append(
                StepRecord(
                    k, la.line, str(la.action), not stopped,
                    c_now.seconds_since(c_action), now - t_action,
                )
            )  # fmt: skip
            t_action, c_action = now, c_now
            k += 1
            if on_action is not None:
                on_action(k, len(located))
        if stopped:
            break
    if program_error is not None and not stopped:
        errors.append(
            Issue("program", program_error.reason, len(located), program_error.line, None)
        )
    if not errors:
        try:
            robot.retreat("the end: back off")
        except RobotFailure as exc:
            errors.append(Issue(exc.kind, exc.reason, None, None, None))
    physical = robot.read_back()
    differences = execution_differences(physical.world_state(), symbolic)
    differences += [n for n in physical.notes() if "ajar" in n]
    warnings = robot.notes() + [n for n in physical.notes() if "ajar" not in n]
    reason = None
    if not located:  # nothing ran: there is nothing to compare
        if program_error is not None:
            where = f"line {program_error.line}: " if program_error.line is not None else ""
            reason = f"the program never ran ({where}{program_error.reason})"
        else:
            reason = "the program is empty: no action to run"
            errors.append(Issue("empty", reason, None, None, None))
    return Execution(
        task.id,
        ok=not errors,
        matches_symbolic=None if reason is not None else not differences,
        reason=reason,
        physical=physical,
        symbolic=symbolic,
        differences=differences,
        errors=errors,
        steps=steps,
        planned_actions=len(located),
        touches=list(touches),
        warnings=warnings,
        sim_seconds=robot.clock().seconds,
        wall_seconds=time.perf_counter() - t0,
    )


def read_program(path: str | Path) -> str:
    """The program of a ``Result.json`` (its code blocks joined), or of a plain program file.

    Unreadable files and ``Result.json`` files without usable ``code`` raise
    :class:`~longvil.errors.DatasetError`; a program that does not parse is *not* an error here
    (the run reports it).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DatasetError(path, "no such file") from None
    except UnicodeDecodeError:
        raise DatasetError(path, "not UTF-8 text") from None
    except OSError as exc:
        raise DatasetError(path, f"cannot read ({exc.strerror or exc})") from None
    if path.suffix.lower() != ".json":
        return text
    from longvil.jsonio import JsonInputError, parse_json

    try:
        data = parse_json(text)
    except JsonInputError as exc:
        raise DatasetError(path, exc.reason) from None
    try:
        return join_blocks(prediction_blocks(data))
    except PredictionUnreadable as exc:
        raise DatasetError(path, str(exc), "code") from None


def ground_truth_program(task: TaskSample) -> str:
    """The task's own program (its ``code``), or one compiled from its ``action_sequences``."""
    if task.code:
        return join_blocks(task.code)
    from longvil.program.compile import compile_actions, parse_atomic_action
    from longvil.program.dsl import render_program

    return render_program(compile_actions([parse_atomic_action(a) for a in task.action_sequences]))
