"""The robot language: parse (over Python's ``ast``, whitelisted) and render.

A program is a sequence of statements, one of::

    green_cuboid_pos=getpos('green cuboid')                       # GetPos
    blue_hexagonalprism_front=getpos('blue hexagonalprism','front')
    moveto(green_cuboid_pos)                                      # MoveTo
    pick() / place() / open() / close()                           # Call

Nothing is ever executed: the text goes through :func:`ast.parse` and every node is checked against
a whitelist (assignments of ``getpos`` to a single name, calls of the six functions with their exact
arities, string literals and names; comments are dropped by the tokenizer).  Anything else raises
:class:`~longvil.errors.ProgramError` naming the line and the reason.
"""

from __future__ import annotations

import ast
from collections.abc import Sequence
from dataclasses import dataclass, field

from longvil.domain import Relation
from longvil.errors import ProgramError

#: The six functions of the robot language and their arities.
FUNCTIONS: dict[str, tuple[int, ...]] = {
    "getpos": (1, 2),
    "moveto": (1,),
    "pick": (0,),
    "place": (0,),
    "open": (0,),
    "close": (0,),
}

#: Programs longer than this are rejected before parsing (a reply, not a program).
MAX_PROGRAM_CHARS = 200_000


@dataclass(frozen=True, slots=True)
class GetPos:
    """``var=getpos(obj)`` or ``var=getpos(obj, rel)``."""

    var: str
    obj: str
    rel: Relation | None = None
    line: int = field(default=0, compare=False)


@dataclass(frozen=True, slots=True)
class MoveTo:
    """``moveto(var)``; or, written inline, ``moveto(getpos(obj[, rel]))`` (``var`` is ``None``)."""

    var: str | None
    obj: str | None = None
    rel: Relation | None = None
    line: int = field(default=0, compare=False)


@dataclass(frozen=True, slots=True)
class Call:
    """``pick()``, ``place()``, ``open()`` or ``close()``."""

    name: str
    line: int = field(default=0, compare=False)


Statement = GetPos | MoveTo | Call


@dataclass(frozen=True, slots=True)
class Program:
    statements: tuple[Statement, ...] = ()

    def __len__(self) -> int:
        return len(self.statements)


# --------------------------------------------------------------------------------------------
# Parsing


def _string_arg(node: ast.expr, what: str) -> str:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    raise ProgramError(f"{what} must be a string literal", node.lineno)


def _relation_arg(node: ast.expr) -> Relation:
    text = _string_arg(node, "the relation of getpos")
    try:
        return Relation(text)
    except ValueError:
        raise ProgramError(
            f"unknown relation {text!r} (expected one of {', '.join(r.value for r in Relation)})",
            node.lineno,
        ) from None


def _call_name(node: ast.Call) -> str:
    if not isinstance(node.func, ast.Name):
        raise ProgramError(
            "only calls of the six robot functions are allowed "
            f"({', '.join(FUNCTIONS)}), not {ast.unparse(node.func)!r}",
            node.lineno,
        )
    name = node.func.id
    if name not in FUNCTIONS:
        raise ProgramError(f"unknown function {name!r}", node.lineno)
    if node.keywords:
        raise ProgramError(f"{name}() takes no keyword arguments", node.lineno)
    if any(isinstance(a, ast.Starred) for a in node.args):
        raise ProgramError(f"{name}() takes no starred arguments", node.lineno)
    if len(node.args) not in FUNCTIONS[name]:
        want = " or ".join(str(n) for n in FUNCTIONS[name])
        raise ProgramError(
            f"{name}() takes {want} argument(s), {len(node.args)} given", node.lineno
        )
    return name


def _getpos_args(node: ast.Call) -> tuple[str, Relation | None]:
    obj = _string_arg(node.args[0], "the object of getpos")
    if not obj.strip():
        raise ProgramError("getpos() needs a non-empty object name", node.lineno)
    rel = _relation_arg(node.args[1]) if len(node.args) == 2 else None
    return obj, rel


def _statement(node: ast.stmt) -> Statement:
    line = node.lineno
    if isinstance(node, ast.Assign):
        if len(node.targets) != 1 or not isinstance(node.targets[0], ast.Name):
            raise ProgramError("assign getpos(...) to a single variable name", line)
        var = node.targets[0].id
        if var in FUNCTIONS:
            raise ProgramError(f"cannot assign to the robot function name {var!r}", line)
        value = node.value
        if not isinstance(value, ast.Call) or _call_name(value) != "getpos":
            raise ProgramError("only getpos(...) may be assigned to a variable", line)
        obj, rel = _getpos_args(value)
        return GetPos(var, obj, rel, line)
    if isinstance(node, ast.Expr) and isinstance(node.value, ast.Call):
        call = node.value
        name = _call_name(call)
        if name == "getpos":
            raise ProgramError("getpos(...) must be assigned to a variable", line)
        if name == "moveto":
            arg = call.args[0]
            if isinstance(arg, ast.Name):
                return MoveTo(arg.id, line=line)
            if isinstance(arg, ast.Call) and _call_name(arg) == "getpos":
                obj, rel = _getpos_args(arg)
                return MoveTo(None, obj, rel, line)
            raise ProgramError("moveto() takes a variable bound by getpos", line)
        return Call(name, line)
    kind = type(node).__name__
    raise ProgramError(
        f"{kind} statements are not allowed (only getpos assignments and calls of "
        "getpos, moveto, pick, place, open, close)",
        line,
    )


def _strip_fences(text: str) -> str:
    """Drop Markdown code-fence lines (```python ... ```), keeping line numbers."""
    lines = text.split("\n")
    return "\n".join("" if ln.strip().startswith("```") else ln for ln in lines)


def _parse_module(text: str) -> ast.Module:
    if len(text) > MAX_PROGRAM_CHARS:
        raise ProgramError(f"program too long ({len(text)} characters)")
    try:
        return ast.parse(text, mode="exec")
    except SyntaxError as exc:
        raise ProgramError(f"syntax error: {exc.msg}", exc.lineno) from None
    except (ValueError, RecursionError, MemoryError) as exc:  # null bytes, absurd nesting
        raise ProgramError(f"not a program: {type(exc).__name__}") from None


def parse_program(text: str) -> Program:
    """Parse a whole program, raising :class:`ProgramError` on the first problem."""
    program, error = parse_prefix(text)
    if error is not None:
        raise error
    return program


def parse_prefix(text: str) -> tuple[Program, ProgramError | None]:
    """The longest valid prefix of statements, and the first error (``None`` if there is none).

    A syntax error at line *L* keeps the statements of the lines before *L* that parse.
    """
    # Python's tokenizer ends lines at \r\n, \r and \n; make our line numbers agree with ast's.
    text = _strip_fences(text.replace("\r\n", "\n").replace("\r", "\n"))
    first_error: ProgramError | None = None
    lines = text.split("\n")
    while True:
        try:
            module = _parse_module("\n".join(lines))
            break
        except ProgramError as exc:
            first_error = first_error or exc
            keep = min(exc.line or 1, len(lines)) - 1
            if keep <= 0:
                return Program(), first_error
            lines = lines[:keep]
    statements: list[Statement] = []
    for node in module.body:
        try:
            statements.append(_statement(node))
        except ProgramError as exc:
            return Program(tuple(statements)), exc  # earlier than any syntax error
    return Program(tuple(statements)), first_error


def join_blocks(blocks: Sequence[str]) -> str:
    """Join ``Result.json``'s code blocks into one program text."""
    return "\n".join(str(b) for b in blocks)


# --------------------------------------------------------------------------------------------
# Rendering


def escape_comment(text: str) -> str:
    """``text`` fit for one comment line: every character that is not printable (newlines,
    carriage returns, form feeds, line separators, escapes, ...) written as its Python escape,
    so nothing quoted in a comment can end the comment and start a statement."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def comment(text: str) -> str:
    """One comment line, ``# text``, with :func:`escape_comment` applied."""
    return f"# {escape_comment(text)}"


def string_literal(value: str) -> str:
    """A Python string literal, single-quoted as the published programs are."""
    if value.isprintable() and "'" not in value and "\\" not in value:
        return f"'{value}'"
    return repr(value)


def _getpos_expr(obj: str, rel: Relation | None) -> str:
    if rel is None:
        return f"getpos({string_literal(obj)})"
    return f"getpos({string_literal(obj)},{string_literal(rel.value)})"


def render_statement(st: Statement) -> str:
    if isinstance(st, GetPos):
        return f"{st.var}={_getpos_expr(st.obj, st.rel)}"
    if isinstance(st, MoveTo):
        if st.var is not None:
            return f"moveto({st.var})"
        assert st.obj is not None
        return f"moveto({_getpos_expr(st.obj, st.rel)})"
    return f"{st.name}()"


def render_lines(program: Program) -> list[str]:
    return [render_statement(st) for st in program.statements]


def render_program(program: Program) -> str:
    """Canonical text: one statement per line, published spacing (``a=getpos('x','top')``)."""
    return "\n".join(render_lines(program))
