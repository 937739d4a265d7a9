"""Between programs and atomic actions.

* :func:`interpret` / :func:`interpret_prefix`: program → atomic actions (variable names, spacing,
  quote style and block structure do not matter).  ``moveto`` sets the target; ``pick()`` picks the
  object at the target, ``place()`` places at the target's relation to its reference.
* :func:`compile_actions` / :func:`compile_steps`: atomic actions → program with the published
  variable naming (``green_cuboid_pos``, ``blue_hexagonalprism_front``), one code block per step.
"""

from __future__ import annotations

import ast
from collections.abc import Sequence
from dataclasses import dataclass

from longvil.domain import Action, Op, Relation, group_into_steps, variable_stem
from longvil.errors import ProgramError
from longvil.program.dsl import (
    Call,
    GetPos,
    MoveTo,
    Program,
    Statement,
    parse_prefix,
    render_program,
)


@dataclass(frozen=True, slots=True)
class LocatedAction:
    """An atomic action and the program line that performs it."""

    action: Action
    line: int


def interpret_prefix(program: Program) -> tuple[list[LocatedAction], ProgramError | None]:
    """Atomic actions of the longest valid prefix, and the first error (or ``None``)."""
    env: dict[str, tuple[str, Relation | None]] = {}
    target: tuple[str, Relation | None] | None = None
    out: list[LocatedAction] = []
    for st in program.statements:
        if isinstance(st, GetPos):
            env[st.var] = (st.obj, st.rel)
        elif isinstance(st, MoveTo):
            if st.var is None:
                assert st.obj is not None
                target = (st.obj, st.rel)
            elif st.var in env:
                target = env[st.var]
            else:
                return out, ProgramError(f"moveto of undefined variable {st.var!r}", st.line)
        elif st.name in ("pick", "place"):
            if target is None:
                return out, ProgramError(f"{st.name}() before any moveto(...)", st.line)
            obj, rel = target
            if st.name == "pick":
                if rel is not None:
                    return out, ProgramError(
                        f"pick() at a position {rel.value!r} of {obj!r}; "
                        "pick needs the object's own position getpos(obj)",
                        st.line,
                    )
                out.append(LocatedAction(Action.pick(obj), st.line))
            else:
                if rel is None:
                    return out, ProgramError(
                        f"place() at the position of {obj!r} itself; "
                        "place needs a relation, getpos(ref, rel)",
                        st.line,
                    )
                out.append(LocatedAction(Action.place(obj, rel), st.line))
        else:
            op = Op.OPEN if st.name == "open" else Op.CLOSE
            out.append(LocatedAction(Action(op), st.line))
    return out, None


def interpret(program: Program) -> list[Action]:
    """Atomic actions of a whole program; raises :class:`ProgramError` on the first problem."""
    located, error = interpret_prefix(program)
    if error is not None:
        raise error
    return [la.action for la in located]


def actions_of_text(text: str) -> tuple[list[LocatedAction], ProgramError | None]:
    """Parse and interpret; the valid prefix's actions and the first error of either stage."""
    program, parse_error = parse_prefix(text)
    located, error = interpret_prefix(program)
    return located, error if error is not None else parse_error


def action_statements(action: Action) -> list[Statement]:
    """The published code for one atomic action."""
    if action.op is Op.PICK:
        assert action.obj is not None
        var = f"{variable_stem(action.obj)}_pos"
        return [GetPos(var, action.obj), MoveTo(var), Call("pick")]
    if action.op is Op.PLACE:
        assert action.obj is not None and action.rel is not None
        var = f"{variable_stem(action.obj)}_{action.rel.value}"
        return [GetPos(var, action.obj, action.rel), MoveTo(var), Call("place")]
    return [Call(action.op.value)]


def compile_actions(actions: Sequence[Action]) -> Program:
    """Atomic actions → one program."""
    return Program(tuple(st for a in actions for st in action_statements(a)))


def compile_steps(steps: Sequence[Sequence[Action]]) -> list[str]:
    """Plan steps → ``Result.json`` code blocks, one per step, lines joined with ``\\n``."""
    return [render_program(compile_actions(step)) for step in steps]


def compile_blocks(actions: Sequence[Action]) -> list[str]:
    """Atomic actions → code blocks, each pick grouped with the place that follows it."""
    return compile_steps(group_into_steps(actions))


def parse_atomic_action(text: str) -> Action:
    """Parse one dataset atomic action: ``pick('x')``, ``place('ref','rel')``, ``open()``, ``close()``."""
    try:
        node = ast.parse(text.strip(), mode="eval").body
    except SyntaxError as exc:
        raise ProgramError(f"not an atomic action: {text!r} ({exc.msg})") from None
    if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Name) or node.keywords:
        raise ProgramError(f"not an atomic action: {text!r}")
    args: list[str] = []
    for a in node.args:
        if not (isinstance(a, ast.Constant) and isinstance(a.value, str)):
            raise ProgramError(f"atomic action arguments must be string literals: {text!r}")
        args.append(a.value)
    name = node.func.id
    if name == "pick" and len(args) == 1:
        return Action.pick(args[0])
    if name == "place" and len(args) == 2:
        try:
            return Action.place(args[0], Relation(args[1]))
        except ValueError:
            raise ProgramError(f"unknown relation {args[1]!r} in {text!r}") from None
    if name in ("open", "close") and not args:
        return Action(Op(name))
    raise ProgramError(f"not an atomic action: {text!r}")
