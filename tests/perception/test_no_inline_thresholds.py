"""No tuned number is written inline in the scene modules of perception/: each is a field of
:class:`~longvil.perception.config.scene.SceneConfig` (documented in docs/vision.md)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.perception.literals import inline_numbers

PERCEPTION = Path(__file__).resolve().parents[2] / "src" / "longvil" / "perception"
SCENE_MODULES = (
    "analysis.py", "assignment.py", "backend.py", "detect.py", "events.py", "objects.py",
    "relations.py", "table.py",
)  # fmt: skip
#: named guards against division by zero or a ray at the horizon (numerics, not tuning)
GUARDS = frozenset({"_EPS", "_EPS_WIDTH", "_TINY", "_MIN_RAY", "_PARALLEL"})


@pytest.mark.parametrize("module", SCENE_MODULES)
def test_no_inline_threshold(module: str) -> None:
    found = inline_numbers(PERCEPTION / module, GUARDS)
    assert not found, "numbers to move into SceneConfig:\n" + "\n".join(map(str, found))


def test_the_scan_sees_an_inline_threshold(tmp_path: Path) -> None:
    src = tmp_path / "m.py"
    src.write_text(
        "_EPS = 1e-6\n"
        "def f(x, a):\n"
        "    y = a[3] + round(x, 3) + 0.5 * x + 255 - _EPS\n"
        "    return y > 0.075\n",
        encoding="utf-8",
    )
    found = inline_numbers(src, frozenset({"_EPS"}))
    assert [(f.line, f.value) for f in found] == [(4, 0.075)]
