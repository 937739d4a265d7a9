"""The static code checker: the first, free half of CodeVerify.

:func:`check_blocks` reads ``Result.json``-style code blocks (one per plan step) and reports every
problem it can prove without a model, each with its block, line and a precise message that
CorrectCode receives verbatim:

* **language** — the block parses in the robot language (whitelisted ``ast``; never executed);
* **relation** — every ``getpos`` relation is one of ``left right front behind top into``;
* **object** — every object name is spelled exactly as in the object list (a near miss names the
  intended object: ``'purple triangular prism' is not in the object list (did you mean
  'purple triangularprism'?)``);
* **order** — ``moveto`` before ``pick``/``place``, ``pick`` at an object's own position, ``place``
  at a relation, something picked before it is placed, nothing held at the end;
* **drawer** — the drawer is open before anything goes ``into`` it (and is not opened twice);
* **precondition** — the whole program is simulated in the strict world, built from the object list
  alone (positions unknown), so stacking, carrying and container rules hold too;
* **conformance** (when the plan is given) — block *i* performs exactly plan step *i*'s atomic
  actions.

The drawer's initial state is not known from a video.  Unless it is given, it is inferred from the
program: open at the start if the first drawer event is ``close()`` or a placement ``into`` it,
closed otherwise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

from longvil.domain import Action, ObjectKind, Op, Relation, object_kind, resolve_object
from longvil.errors import PreconditionError
from longvil.program.compile import LocatedAction, interpret_prefix
from longvil.program.dsl import GetPos, MoveTo, parse_prefix
from longvil.world.strict import StrictWorld


class IssueKind(StrEnum):
    LANGUAGE = "language"
    RELATION = "relation"
    OBJECT = "object"
    ORDER = "order"
    DRAWER = "drawer"
    PRECONDITION = "precondition"
    CONFORMANCE = "conformance"


@dataclass(frozen=True)
class CheckIssue:
    """One problem: ``block`` is 0-based, ``line`` 1-based within the block (``None``: whole block)."""

    block: int
    kind: IssueKind
    message: str
    line: int | None = None

    def __str__(self) -> str:
        where = f"block {self.block + 1}" + (f", line {self.line}" if self.line is not None else "")
        return f"{where}: {self.message}"


@dataclass
class BlockCheck:
    index: int
    text: str
    actions: list[Action] = field(default_factory=list)
    issues: list[CheckIssue] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.issues


@dataclass
class CheckReport:
    blocks: list[BlockCheck]
    drawer_open_at_start: bool = False

    @property
    def issues(self) -> list[CheckIssue]:
        return [i for b in self.blocks for i in b.issues]

    @property
    def ok(self) -> bool:
        return not self.issues

    def failing(self) -> list[int]:
        return [b.index for b in self.blocks if b.issues]

    def messages(self, block: int) -> list[str]:
        return [str(i) for i in self.blocks[block].issues]

    def summary(self) -> str:
        if self.ok:
            return f"{len(self.blocks)} block(s) pass the static check"
        return "; ".join(str(i) for i in self.issues)


def infer_drawer_open(actions: Sequence[Action], object_list: Sequence[str]) -> bool:
    """Open at the start iff the first drawer event is ``close()`` or a placement into a drawer."""
    drawers = {o for o in object_list if object_kind(o) is ObjectKind.DRAWER}
    for a in actions:
        if a.op is Op.OPEN:
            return False
        if a.op is Op.CLOSE:
            return True
        if a.op is Op.PLACE and a.rel is Relation.INTO and a.obj in drawers:
            return True
    return False


def _parse_kind(reason: str) -> IssueKind:
    return IssueKind.RELATION if "unknown relation" in reason.lower() else IssueKind.LANGUAGE


def _world_kind(reason: str) -> IssueKind:
    low = reason.lower()
    if "drawer" in low and ("closed" in low or "already" in low or "no drawer" in low):
        return IssueKind.DRAWER
    if "holds nothing" in low or "already holds" in low:
        return IssueKind.ORDER
    return IssueKind.PRECONDITION


def _check_names(index: int, text: str, object_list: Sequence[str]) -> list[CheckIssue]:
    program, _ = parse_prefix(text)
    names = set(object_list)
    issues: list[CheckIssue] = []
    for st in program.statements:
        obj = st.obj if isinstance(st, (GetPos, MoveTo)) else None
        if obj is None or obj in names:
            continue
        guess = resolve_object(obj, object_list)
        hint = f" (did you mean {guess!r}?)" if guess is not None else ""
        issues.append(
            CheckIssue(
                index,
                IssueKind.OBJECT,
                f"{obj!r} is not in the object list{hint}; valid names: {', '.join(object_list)}",
                st.line,
            )
        )
    return issues


def check_blocks(
    blocks: Sequence[str],
    object_list: Sequence[str],
    expected: Sequence[Sequence[Action]] | None = None,
    drawer_open: bool | None = None,
) -> CheckReport:
    """Check code blocks against the robot language, the object list, the strict world and
    (when ``expected`` is given) the plan steps they should implement."""
    checks: list[BlockCheck] = []
    located: list[list[LocatedAction]] = []
    for i, text in enumerate(blocks):
        bc = BlockCheck(i, str(text))
        program, parse_error = parse_prefix(bc.text)
        acts, interp_error = interpret_prefix(program)
        error = parse_error if parse_error is not None else interp_error
        # when the interpreter stops before the parser's error, report the earlier one
        if (
            interp_error is not None
            and parse_error is not None
            and (interp_error.line or 0) < (parse_error.line or 10**9)
        ):
            error = interp_error
        if error is not None:
            kind = IssueKind.ORDER if error is interp_error else _parse_kind(error.reason)
            bc.issues.append(CheckIssue(i, kind, error.reason, error.line))
        bc.issues.extend(_check_names(i, bc.text, object_list))
        bc.actions = [la.action for la in acts]
        if not bc.text.strip():
            bc.issues.append(CheckIssue(i, IssueKind.LANGUAGE, "the block is empty"))
        if expected is not None and i < len(expected):
            want = list(expected[i])
            if not bc.issues and bc.actions != want:
                got = ", ".join(str(a) for a in bc.actions) or "nothing"
                bc.issues.append(
                    CheckIssue(
                        i,
                        IssueKind.CONFORMANCE,
                        f"the block performs {got} but plan step {i + 1} is "
                        f"{', '.join(str(a) for a in want)}",
                    )
                )
        checks.append(bc)
        located.append(acts)
    if expected is not None:
        for j in range(len(blocks), len(expected)):
            checks.append(BlockCheck(j, ""))
            checks[-1].issues.append(
                CheckIssue(j, IssueKind.CONFORMANCE, f"no code block for plan step {j + 1}")
            )
            located.append([])
        if len(blocks) > len(expected):
            for bc in checks[len(expected) :]:
                bc.issues.append(
                    CheckIssue(
                        bc.index,
                        IssueKind.CONFORMANCE,
                        f"the plan has {len(expected)} steps; this block has no step",
                    )
                )

    # Simulate the blocks that are well-formed, in order.
    runnable = [(bc, acts) for bc, acts in zip(checks, located, strict=True) if bc.ok]
    all_actions = [la.action for _, acts in runnable for la in acts]
    start_open = (
        drawer_open if drawer_open is not None else infer_drawer_open(all_actions, object_list)
    )
    world = StrictWorld(object_list, {}, drawer_open=start_open)
    k = 0
    for bc, acts in runnable:
        for la in acts:
            try:
                world.apply(la.action, k, la.line)
            except PreconditionError as exc:
                bc.issues.append(CheckIssue(bc.index, _world_kind(exc.reason), exc.reason, la.line))
                break
            k += 1
        if bc.issues:
            break  # later blocks run on a world that no longer matches the program
    if world.held is not None and runnable and all(bc.ok for bc, _ in runnable):
        last = runnable[-1][0]
        last.issues.append(
            CheckIssue(
                last.index,
                IssueKind.ORDER,
                f"the program ends still holding {world.held!r} (pick without place)",
            )
        )
    return CheckReport(checks, start_open)
