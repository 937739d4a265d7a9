"""The baselines are registered by name without importing them; row names come from run.json."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from longvil.bench.bench_report import default_run_names
from longvil.config import PipelineConfig, parse_method_options
from longvil.errors import ConfigError
from longvil.methods import get_method, method_details, method_names
from tests.conftest import REPO, write_json


def test_registered_without_importing() -> None:
    code = (
        "import sys, longvil.methods as m; print(m.method_names()); "
        "print(any(k.startswith('longvil.baselines') for k in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO,
                         check=True).stdout.split("\n")  # fmt: skip
    assert out[0] == "['gpt4v', 'longvil', 'seedo']" and out[1] == "False"
    assert method_names() == ["gpt4v", "longvil", "seedo"]


def test_methods_and_their_options() -> None:
    seedo = get_method(
        "seedo", PipelineConfig(method_options={"hand": "vote", "min_gap_frames": "26"})
    )
    assert seedo.options.hand == "vote" and seedo.options.min_gap_frames == 26  # type: ignore[attr-defined]
    details = method_details(seedo)
    assert details["name"] == "seedo" and details["options"]["min_gap_frames"] == 26
    with pytest.raises(ConfigError, match="gpt4v has no option 'hand'"):
        get_method("gpt4v", PipelineConfig(method_options={"hand": "left"}))
    with pytest.raises(ConfigError, match="planner_top_p"):
        get_method("gpt4v", PipelineConfig(method_options={"planner_top_p": "2"}))
    with pytest.raises(ConfigError, match="longvil takes none"):
        get_method("longvil", PipelineConfig(method_options={"hand": "left"}))
    assert parse_method_options(["min-gap-frames=26", "outlines = none"]) == {
        "min_gap_frames": "26", "outlines": "none",
    }  # fmt: skip
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        parse_method_options(["hand"])


def test_default_run_names(tmp_path: Path) -> None:
    def run(folder: str, method: str | None) -> Path:
        p = tmp_path / folder
        write_json(p / "run.json", {"config": {"method": method} if method else {}})
        return p

    a, b, c, d = run("A", "longvil"), run("B", "seedo"), run("C", None), tmp_path / "D"
    d.mkdir()
    assert default_run_names([a, b, c, d]) == ["longvil", "seedo", "C", "D"]
    e = run("E", "seedo")
    assert default_run_names([b, e]) == ["seedo (B)", "seedo (E)"]
