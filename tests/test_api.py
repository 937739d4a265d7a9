"""The Python API: ``import longvil`` is cheap and lists its entry points, and docs/api.md's
session runs as written."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO

ENTRY_POINTS = ("imitate", "evaluate", "load_benchmark", "synthesize", "execute", "report")


def python(code: str, cwd: Path = REPO, **env: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd,
        env={**os.environ, **env}, timeout=900,
    )  # fmt: skip


def test_import_is_cheap_and_help_lists_the_entry_points() -> None:
    proc = python(
        "import sys, longvil\n"
        "heavy = [m for m in ('numpy', 'cv2', 'pydantic', 'pybullet', 'longvil.api') if m in sys.modules]\n"
        "print('heavy:', heavy)\n"
        "help(longvil)\n"
    )
    assert proc.returncode == 0, proc.stderr
    assert "heavy: []" in proc.stdout  # nothing imported before it is used
    functions = proc.stdout.split("FUNCTIONS", 1)[1]
    for name in ENTRY_POINTS:
        assert re.search(rf"^    {name}\(", functions, re.M), name  # with its signature
    assert "-> 'Evaluation'" in functions and "Score predictions" in functions


def test_entry_points_are_typed_and_documented() -> None:
    import inspect

    import longvil

    for name in ENTRY_POINTS:
        fn = getattr(longvil, name)
        assert fn.__doc__ and len(fn.__doc__) > 80, name
        sig = inspect.signature(fn)
        assert sig.return_annotation is not inspect.Signature.empty, name
        assert all(p.annotation is not inspect.Parameter.empty for p in sig.parameters.values())
    with pytest.raises(AttributeError):
        _ = longvil.no_such_thing  # type: ignore[attr-defined]


def session_code() -> str:
    text = (REPO / "docs" / "api.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1
    return blocks[0]


@pytest.mark.slow
def test_the_documented_session_runs_as_written(tmp_path: Path) -> None:
    """Our own documentation's code block, run in a fresh process (the report is 'opened' by a
    BROWSER that does nothing)."""
    pytest.importorskip("cv2")
    pytest.importorskip("pybullet")
    code = session_code()
    (tmp_path / "session.py").write_text(code, encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, "session.py"], capture_output=True, text=True, cwd=tmp_path, timeout=900,
        env={**os.environ, "BROWSER": "true", "LONGVIL_CACHE_DIR": str(tmp_path / "cache")},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "A hand picks up the green cuboid" in proc.stdout
    assert "{'EMA': 1.0, 'FSA': 1.0, 'SMS': 1.0, 'n': 1}" in proc.stdout
    assert proc.stdout.rstrip().endswith("True True")
    run = tmp_path / "run_out"
    assert {"Result.json", "plan.json", "program.py", "trace.json", "report.html"} <= {
        p.name for p in run.iterdir()
    }
    assert (run / "keyframes" / "speed_plot.png").is_file()
    assert "Against the ground truth" in (run / "report.html").read_text(encoding="utf-8")


def test_the_api_and_the_command_line_share_the_video_defaults() -> None:
    """``synthesize``/``execute`` default to the formats ``longvil synth``/``execute`` use
    (:mod:`longvil.video_formats`), and ``synthesize`` takes every option of the generator but
    the task-length cap (``photometric`` included)."""
    import inspect

    from longvil import api
    from longvil.bench.synth.generate import SynthOptions
    from longvil.cli import build_parser
    from longvil.video_formats import DEMONSTRATION, EXECUTION

    parser = build_parser()
    synth = parser.parse_args(["synth", "--out", "x", "--tasks", "1", "--seed", "1"])
    execute = parser.parse_args(["execute", "--task", "t.json", "--program", "p.json"])
    assert (synth.size, synth.fps) == (DEMONSTRATION.size, DEMONSTRATION.fps) == ((640, 360), 30)
    assert (execute.size, execute.fps) == (EXECUTION.size, EXECUTION.fps) == ((480, 270), 24)
    params = inspect.signature(api.synthesize).parameters
    assert (params["size"].default, params["fps"].default) == (synth.size, synth.fps)
    assert set(SynthOptions.__dataclass_fields__) - {"max_actions"} <= set(params)
    params = inspect.signature(api.execute).parameters
    assert (params["size"].default, params["fps"].default) == (execute.size, execute.fps)


def test_imitate_refuses_names_that_cannot_be_objects_before_any_work(tmp_path: Path) -> None:
    import longvil
    from longvil.errors import ConfigError

    out = tmp_path / "out"
    with pytest.raises(ConfigError, match=r"objects: object name 'red\\tcube' holds the control"):
        longvil.imitate(tmp_path / "absent.mp4", ["red\tcube", "blue bowl"], out)
    with pytest.raises(ConfigError, match="201 objects; a scene holds at most 200"):
        longvil.imitate(tmp_path / "absent.mp4", ",".join(f"o{i}" for i in range(201)), out)
    assert not out.exists()
