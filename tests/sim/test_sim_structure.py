"""The shape of ``longvil.sim`` and the robot protocol: no import cycle among their modules
(imports inside functions and under ``TYPE_CHECKING`` count), no module over 800 lines, no
class over 400."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"
MAX_MODULE_LINES = 800
MAX_CLASS_LINES = 400


def _modules(src: Path) -> dict[str, Path]:
    """``longvil.sim.*`` and ``longvil.robot``: dotted name → file."""
    files = [*sorted((src / "longvil" / "sim").rglob("*.py")), src / "longvil" / "robot.py"]
    files = [f for f in files if f.exists()]
    out = {}
    for f in files:
        parts = list(f.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    return out


def _imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The modules of ``known`` that ``path`` imports anywhere (``from a import b``: ``a``,
    and ``a.b`` where that is a module; relative imports resolved)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            out.add(base)
            out |= {f"{base}.{a.name}" for a in node.names}
    return (out & known) - {name}


def import_graph(src: Path = SRC) -> dict[str, set[str]]:
    mods = _modules(src)
    return {m: _imports(m, p, set(mods)) for m, p in mods.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a path (first node repeated at the end), or ``None``."""
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (cycle := visit(nxt)) is not None:
                return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)) is not None:
            return cycle
    return None


def test_find_cycle_finds_a_cycle_through_a_lazy_import() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}
    assert find_cycle(graph) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_the_sim_package_and_the_robot_protocol_have_no_import_cycle() -> None:
    graph = import_graph()
    assert "longvil.sim.panda.arm" in graph and "longvil.robot" in graph
    assert "longvil.sim.readback" in graph["longvil.sim.panda.arm"]  # the graph sees imports
    assert find_cycle(graph) is None, " → ".join(find_cycle(graph) or [])


def test_the_robot_protocol_imports_nothing_of_the_simulator() -> None:
    graph = import_graph()
    assert graph["longvil.robot"] == set()


def test_no_sim_module_over_800_lines_and_no_class_over_400() -> None:
    too_long = []
    for name, path in _modules(SRC).items():
        text = path.read_text(encoding="utf-8")
        if text.count("\n") > MAX_MODULE_LINES:
            too_long.append(f"{name}: {text.count(chr(10))} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ClassDef) and node.end_lineno is not None:
                n = node.end_lineno - node.lineno + 1
                if n > MAX_CLASS_LINES:
                    too_long.append(f"{name}.{node.name}: {n} lines")
    assert not too_long, too_long
