"""docs/vision.md lists every VisionConfig field: its tables are the generated ones, exactly."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from pydantic import BaseModel

from longvil.perception.config import VisionConfig
from longvil.perception.config.markdown import markdown_tables, unit_of, write_tables

PAGE = Path(__file__).resolve().parents[2] / "docs" / "vision.md"


def test_docs_vision_holds_the_generated_tables() -> None:
    assert markdown_tables() in PAGE.read_text(encoding="utf-8"), (
        "docs/vision.md is out of date with VisionConfig: run `make vision-docs`"
    )


def _leaves(model: type[BaseModel], prefix: str = "") -> list[tuple[str, str | None]]:
    out: list[tuple[str, str | None]] = []
    for name, info in model.model_fields.items():
        sub = info.annotation
        if isinstance(sub, type) and issubclass(sub, BaseModel):
            out.extend(_leaves(sub, f"{prefix}{name}."))
        else:
            out.append((f"{prefix}{name}", info.description))
    return out


def test_every_field_says_what_it_decides() -> None:
    leaves = _leaves(VisionConfig)
    assert len(leaves) >= 100
    assert [name for name, doc in leaves if not doc or len(doc) < 8] == []


def test_the_command_line_prints_the_same_tables() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "longvil.perception.config", "--markdown"],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    assert out == markdown_tables()


def test_write_replaces_only_the_tables(tmp_path: Path) -> None:
    from longvil.perception.config.markdown import BEGIN, END

    page = tmp_path / "p.md"
    page.write_text(f"# intro\n\n{BEGIN}\nstale\n{END}\n\nafter\n", encoding="utf-8")
    assert write_tables(page)
    text = page.read_text(encoding="utf-8")
    assert text.startswith("# intro\n\n" + markdown_tables()) and text.endswith("\nafter\n")
    assert "stale" not in text
    assert not write_tables(page)  # idempotent


@pytest.mark.parametrize(
    ("name", "unit"),
    [("top_near_m", "m (table plane)"), ("fps", "—"), ("min_area_px", "px (analysed frame)")],
)
def test_units_come_from_the_names(name: str, unit: str) -> None:
    assert unit_of(name) == unit
