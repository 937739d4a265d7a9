"""The shape of the package, checked on its source with :mod:`ast` (nothing is imported).

Every ``import`` of a ``longvil`` module — at module level *and* inside functions, since a reader
meets both — is an edge of the graph.  The graph has no cycle, the simulator does not reach up
into the benchmark, the shared harness stays below the methods that use it, and no module or
class grows past the size a reader can hold.
"""

from __future__ import annotations

import ast
import importlib.util
import itertools
from collections.abc import Iterator
from pathlib import Path

_SPEC = importlib.util.find_spec("longvil")  # found, not imported
assert _SPEC is not None and _SPEC.origin is not None
PACKAGE = Path(_SPEC.origin).resolve().parent
MAX_MODULE_LINES = 800
MAX_CLASS_LINES = 400


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


MODULES = _modules()


def _resolve(name: str) -> str | None:
    """The module an imported name lives in: ``name`` itself, else its longest module prefix."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


def _type_checking_lines(tree: ast.Module) -> set[int]:
    """The lines of ``if TYPE_CHECKING:`` blocks (imports there are for annotations only)."""
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If):
            test = node.test
            name = test.id if isinstance(test, ast.Name) else getattr(test, "attr", None)
            if name == "TYPE_CHECKING":
                for stmt in node.body:
                    lines.update(range(stmt.lineno, (stmt.end_lineno or stmt.lineno) + 1))
    return lines


def _imports(module: str, path: Path, type_only: bool) -> Iterator[tuple[str, int]]:
    """``(imported longvil module, line)`` for every import statement anywhere in the file —
    with ``type_only=False``, leaving out those under ``if TYPE_CHECKING:``."""
    is_package = path.name == "__init__.py"
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    skip = set() if type_only else _type_checking_lines(tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom) and node.lineno in skip:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                target = _resolve(alias.name)
                if target is not None:
                    yield target, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                if not is_package:
                    base = base[:-1]
                base = base[: len(base) - (node.level - 1)]
                source = ".".join([*base, *([node.module] if node.module else [])])
            else:
                source = node.module or ""
            if source != "longvil" and not source.startswith("longvil."):
                continue
            for alias in node.names:
                # ``from longvil.agent import frames`` imports the submodule; else the package
                target = _resolve(f"{source}.{alias.name}") or _resolve(source)
                if target is not None:
                    yield target, node.lineno


def _graph(type_only: bool) -> dict[str, dict[str, int]]:
    """module → {imported module: first line}, self-imports left out."""
    graph: dict[str, dict[str, int]] = {}
    for module, path in MODULES.items():
        edges: dict[str, int] = {}
        for target, line in _imports(module, path, type_only):
            if target != module:
                edges.setdefault(target, line)
        graph[module] = edges
    return graph


#: the imports that run (module level and inside functions)
GRAPH = _graph(type_only=False)
#: ... and those for annotations only (``if TYPE_CHECKING:``): a reader meets them too
TYPED_GRAPH = _graph(type_only=True)


def _cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _a_cycle(component: list[str], graph: dict[str, dict[str, int]]) -> list[str]:
    """One concrete cycle through ``component``'s first module (breadth-first, shortest)."""
    members = set(component)
    start = component[0]
    paths: dict[str, list[str]] = {start: [start]}
    queue = [start]
    while queue:
        v = queue.pop(0)
        for w in sorted(graph[v]):
            if w == start:
                return [*paths[v], start]
            if w in members and w not in paths:
                paths[w] = [*paths[v], w]
                queue.append(w)
    return component


def _describe(cycle: list[str], graph: dict[str, dict[str, int]]) -> str:
    hops = [f"{a} (line {graph[a][b]})" for a, b in itertools.pairwise(cycle)]
    return " -> ".join([*hops, cycle[-1]])


def _edges_into(prefix_from: str, prefixes_to: tuple[str, ...]) -> list[str]:
    """Imports (annotation-only ones included) from ``prefix_from`` into ``prefixes_to``."""
    bad = []
    for module, edges in sorted(TYPED_GRAPH.items()):
        if not (module == prefix_from or module.startswith(prefix_from + ".")):
            continue
        for target, line in sorted(edges.items()):
            if any(target == p or target.startswith(p + ".") for p in prefixes_to):
                bad.append(f"{module} (line {line}) imports {target}")
    return bad


def test_the_graph_sees_known_edges() -> None:
    """The walker itself: module-level, function-level and relative imports are all edges;
    annotation-only ones are edges of the typed graph only."""
    assert "longvil.program.dsl" in GRAPH["longvil.program.compile"]
    assert "longvil.bench.dataset" in GRAPH["longvil.demo"]
    assert "longvil.api" in TYPED_GRAPH["longvil"] and "longvil.api" not in GRAPH["longvil"]
    assert len(GRAPH) > 100


def _report(component: list[str], graph: dict[str, dict[str, int]]) -> str:
    cycle = _a_cycle(component, graph)
    others = sorted(set(component) - set(cycle))
    more = f" (the same knot holds {', '.join(others)})" if others else ""
    return _describe(cycle, graph) + more


def test_no_import_cycle() -> None:
    cycles = [_report(c, GRAPH) for c in _cycles(GRAPH)]
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_no_import_cycle_counting_type_only_imports() -> None:
    cycles = [_report(c, TYPED_GRAPH) for c in _cycles(TYPED_GRAPH)]
    assert not cycles, "import cycles (with TYPE_CHECKING imports):\n" + "\n".join(cycles)


def test_a_cycle_is_found_and_printed() -> None:
    """The cycle finder on a made-up graph: a → b → c → a is reported with its lines."""
    graph = {"a": {"b": 3}, "b": {"c": 5}, "c": {"a": 7}, "d": {"a": 1}}
    (component,) = _cycles(graph)
    assert component == ["a", "b", "c"]
    assert _report(component, graph) == "a (line 3) -> b (line 5) -> c (line 7) -> a"
    graph["b"]["e"], graph["e"] = 2, {"b": 4}  # a second loop through b: one knot
    (component,) = _cycles(graph)
    assert _report(component, graph) == (
        "a (line 3) -> b (line 5) -> c (line 7) -> a (the same knot holds e)"
    )


def test_sim_does_not_import_bench() -> None:
    """The simulator reads tasks and predictions from :mod:`longvil.tasks` /
    :mod:`longvil.predictions`, never from the benchmark above it."""
    bad = _edges_into("longvil.sim", ("longvil.bench",))
    assert not bad, "\n".join(bad)


def test_harness_is_below_the_methods() -> None:
    bad = _edges_into(
        "longvil.harness", ("longvil.agent", "longvil.baselines", "longvil.perception")
    )
    assert not bad, "\n".join(bad)


def test_the_kernel_is_pure() -> None:
    """``domain``, ``program/``, ``world/`` and the object ``catalog`` import nothing of
    longvil's but each other and the error types."""
    pure = ("longvil.domain", "longvil.catalog", "longvil.program", "longvil.world")
    kernel = (*pure, "longvil.errors")
    bad = []
    for prefix in pure:
        for module, edges in TYPED_GRAPH.items():
            if module == prefix or module.startswith(prefix + "."):
                bad += [
                    f"{module} (line {line}) imports {t}"
                    for t, line in sorted(edges.items())
                    if not any(t == k or t.startswith(k + ".") for k in kernel)
                ]
    assert not bad, "\n".join(sorted(bad))


def _oversized() -> list[str]:
    found = []
    for module, path in MODULES.items():
        text = path.read_text(encoding="utf-8")
        lines = len(text.splitlines())
        if lines > MAX_MODULE_LINES:
            found.append(f"{module}: {lines} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ClassDef) and node.end_lineno is not None:
                size = node.end_lineno - node.lineno + 1
                if size > MAX_CLASS_LINES:
                    found.append(f"{module}.{node.name}: {size} lines")
    return sorted(found)


def test_no_module_or_class_too_big() -> None:
    found = _oversized()
    assert not found, (
        f"over {MAX_MODULE_LINES} lines per module / {MAX_CLASS_LINES} per class:\n"
        + "\n".join(found)
    )
