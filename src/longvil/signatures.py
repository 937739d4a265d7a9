"""Does an object implement a protocol — judged by its methods' *signatures*, not their names.

``isinstance(x, SomeProtocol)`` with a ``runtime_checkable`` protocol only checks that the method
names exist: every role with a ``verify`` method passes for every other.  :func:`protocol_problems`
also checks that each method can be called the way the protocol's callers call it — the same
parameters by position and by keyword, defaults where the protocol has them, no extra required
parameter — and, where both sides annotate them and the annotations resolve, that the parameter
types accept what callers pass (a ``verify`` taking ``Sequence[SpatialItem]`` is no
``verify(scene, items: Sequence[TemporalItem])``) and the return type is what callers expect.
Annotations that do not resolve (names imported only for type checking) are not judged.
"""

from __future__ import annotations

import inspect
import types
import typing
from collections.abc import Callable, Iterable, Sequence
from typing import Any

_POSITIONAL = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
_VARIADIC = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)


def call_problem(impl: inspect.Signature, proto: inspect.Signature) -> str | None:
    """Why ``impl`` cannot be called the ways ``proto`` allows (``None``: it can)."""
    params = list(impl.parameters.values())
    var_pos = any(p.kind is inspect.Parameter.VAR_POSITIONAL for p in params)
    var_kw = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params)
    positional = [p for p in params if p.kind in _POSITIONAL]
    wanted = [p for p in proto.parameters.values() if p.name != "self"]
    for i, want in enumerate(wanted):
        have = impl.parameters.get(want.name)
        if want.kind in _POSITIONAL:
            if i < len(positional):
                have = positional[i]
                if have.name != want.name and not var_kw:
                    return f"parameter {i + 1} is {have.name!r}, not {want.name!r}"
            elif not var_pos:
                return f"takes no parameter {want.name!r} by position"
        elif have is None or have.kind not in (*_POSITIONAL, inspect.Parameter.KEYWORD_ONLY):
            if not var_kw:
                return f"takes no keyword {want.name!r}"
            continue
        if (
            have is not None
            and want.default is not inspect.Parameter.empty
            and have.default is inspect.Parameter.empty
            and have.kind not in _VARIADIC
        ):
            return f"{want.name!r} needs a default"
    names = {p.name for p in wanted}
    extra = [
        p.name
        for p in params
        if p.name not in names and p.default is inspect.Parameter.empty and p.kind not in _VARIADIC
    ]
    if extra:
        return f"needs {', '.join(map(repr, extra))}, which its callers do not pass"
    return None


def _hints(func: Callable[..., Any]) -> dict[str, Any] | None:
    try:
        return typing.get_type_hints(func)
    except Exception:  # names imported only for type checking, or none at all
        return None


def _is_union(t: Any) -> bool:
    return typing.get_origin(t) in (typing.Union, types.UnionType)


def accepts_type(wanted: Any, given: Any) -> bool:
    """Can a value of type ``given`` go where ``wanted`` is declared?  Lenient: anything this
    cannot judge (type variables, protocols, literals, forward references) is accepted; classes
    must be subclasses, containers are compared by their element types."""
    if wanted in (Any, object) or given is Any:
        return True
    if _is_union(given):
        return all(accepts_type(wanted, g) for g in typing.get_args(given))
    if _is_union(wanted):
        return any(accepts_type(w, given) for w in typing.get_args(wanted))
    w_cls, g_cls = typing.get_origin(wanted) or wanted, typing.get_origin(given) or given
    if not (inspect.isclass(w_cls) and inspect.isclass(g_cls)):
        return True
    try:
        if not issubclass(g_cls, w_cls):
            both_iterable = issubclass(g_cls, Iterable) and issubclass(w_cls, Iterable)
            if not both_iterable or issubclass(g_cls, str | bytes) != issubclass(
                w_cls, str | bytes
            ):
                return False
    except TypeError:  # a non-runtime protocol or a special form
        return True
    w_args, g_args = typing.get_args(wanted), typing.get_args(given)
    if w_args and g_args and len(w_args) == len(g_args):
        return all(accepts_type(w, g) for w, g in zip(w_args, g_args, strict=True))
    return True


def _type_name(t: Any) -> str:
    """``Sequence[SpatialItem]``, ``PlanStep | None``: short names, as written in code."""
    if t is type(None):
        return "None"
    args = typing.get_args(t)
    if _is_union(t):
        return " | ".join(_type_name(a) for a in args)
    origin = typing.get_origin(t)
    if origin is None or not args:
        return t.__name__ if inspect.isclass(t) else str(t).replace("typing.", "")
    name = getattr(origin, "__name__", str(origin).replace("typing.", ""))
    return f"{name}[{', '.join('...' if a is Ellipsis else _type_name(a) for a in args)}]"


def _type_problem(impl: Callable[..., Any], proto: Callable[..., Any]) -> str | None:
    have, want = _hints(impl), _hints(proto)
    if have is None or want is None:
        return None
    for name, given in want.items():
        if name == "return":
            continue
        if name in have and not accepts_type(have[name], given):
            return (
                f"parameter {name!r} is {_type_name(have[name])}, but its callers pass "
                f"{_type_name(given)}"
            )
    if "return" in have and "return" in want and not accepts_type(want["return"], have["return"]):
        return (
            f"returns {_type_name(have['return'])}, but its callers expect "
            f"{_type_name(want['return'])}"
        )
    return None


def protocol_methods(proto: type) -> tuple[str, ...]:
    """The methods a protocol class declares (its own and its bases', no dunders)."""
    names: list[str] = []
    for cls in reversed(proto.__mro__):
        if cls is object or cls.__name__ in ("Protocol", "Generic"):
            continue
        for name, value in vars(cls).items():
            if not name.startswith("_") and inspect.isfunction(value) and name not in names:
                names.append(name)
    return tuple(names)


def protocol_problems(
    obj: object, proto: type, methods: Sequence[str] | None = None, *, types_too: bool = True
) -> list[str]:
    """What keeps ``obj`` (an instance, or a class) from implementing ``proto``: missing methods,
    or methods that cannot be called the way ``proto`` is called (empty: none)."""
    problems = []
    for name in methods if methods is not None else protocol_methods(proto):
        method = getattr(obj, name, None)
        if method is None or not callable(method):
            problems.append(f"no method {name}()")
            continue
        try:
            impl = inspect.signature(method)
        except (TypeError, ValueError):  # pragma: no cover - builtins without a signature
            continue
        if isinstance(obj, type) and inspect.isfunction(method):
            impl = impl.replace(parameters=list(impl.parameters.values())[1:])  # self
        declared = getattr(proto, name)
        why = call_problem(impl, inspect.signature(declared))
        if why is None and types_too:
            why = _type_problem(method, declared)
        if why is not None:
            problems.append(f"{name}(): {why}")
    return problems


__all__ = ["accepts_type", "call_problem", "protocol_methods", "protocol_problems"]
