"""``longvil synth``: the published format, byte-identical reruns, self-scores of 1/1/1."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from longvil.bench.dataset import load_benchmark
from longvil.bench.synth.sampler import SynthTask
from longvil.bench.synth.writer import task_json
from longvil.cli import main
from longvil.program.compile import compile_blocks, parse_atomic_action
from tests.conftest import FIXTURES, SAMPLE_ID, SAMPLE_JSON

PUBLISHED_FIELDS = [
    "id",
    "object_list",
    "level",
    "action_sequences",
    "class",
    "positions",
    "pre_action_sequences",
    "code",
    "task_horizon",
    "clean",
    "complex",
]


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*.json"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def no_render_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("synth") / "D"
    assert (
        main(["synth", "--out", str(root), "--tasks", "30", "--seed", "4242", "--no-render"]) == 0
    )
    return root


def test_rerun_is_byte_identical(no_render_root: Path, tmp_path: Path) -> None:
    again = tmp_path / "D"
    assert (
        main(["synth", "--out", str(again), "--tasks", "30", "--seed", "4242", "--no-render"]) == 0
    )
    a, b = _files(no_render_root), _files(again)
    assert len([k for k in a if k.startswith("level")]) == 30
    assert a == b


def test_published_layout_and_fields(no_render_root: Path) -> None:
    for path in sorted(no_render_root.glob("level*/*/*.json")):
        data = json.loads(path.read_text(encoding="utf-8"))
        assert path.name == f"{data['id']}.json"
        assert path.parent.name == data["id"]
        assert path.parent.parent.name == f"level{data['level']}"
        assert list(data) == PUBLISHED_FIELDS
        assert isinstance(data["level"], str)
        assert data["task_horizon"] == len(data["action_sequences"])
        assert set(data["positions"]) == set(data["object_list"])
        assert all(list(p) == ["x", "y", "z"] for p in data["positions"].values())
        assert data["pre_action_sequences"] in (None, ["open()"])
        assert data["clean"] is None and data["complex"] is None  # --no-render
        actions = [parse_atomic_action(a) for a in data["action_sequences"]]
        assert "\n".join(data["code"]) == "\n".join(compile_blocks(actions))


def test_loads_and_scores_one_against_itself(no_render_root: Path, tmp_path: Path) -> None:
    samples = load_benchmark(no_render_root)
    assert len(samples) == 30
    pred = tmp_path / "pred"
    for s in samples:
        lo, hi = {1: (1, 4), 2: (5, 8), 3: (9, 18)}[s.level]
        assert lo <= len(s.task.action_sequences) <= hi
        actions = [parse_atomic_action(a) for a in s.task.action_sequences]
        out = pred / s.key / "Result.json"
        out.parent.mkdir(parents=True)
        out.write_text(json.dumps({"action_sequences": [], "code": compile_blocks(actions)}))
    scores = tmp_path / "scores.json"
    assert (
        main(["eval", "--data", str(no_render_root), "--pred", str(pred), "--json", str(scores)])
        == 0
    )
    summary = json.loads(scores.read_text())["summary"]["overall"]
    assert summary == {"EMA": 1.0, "FSA": 1.0, "SMS": 1.0, "n": 30}


def test_printed_distribution(
    no_render_root: Path, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert (
        main(["synth", "--out", str(tmp_path / "E"), "--tasks", "9", "--seed", "1", "--no-render"])
        == 0
    )
    out = capsys.readouterr().out
    assert "relations (place actions):" in out
    for word in ("block", "cleanup", "veg", "left", "into", "total"):
        assert word in out


def test_writer_reproduces_the_published_sample() -> None:
    path = SAMPLE_JSON if SAMPLE_JSON.is_file() else FIXTURES / f"{SAMPLE_ID}.json"
    published = json.loads(path.read_text(encoding="utf-8"))
    task = SynthTask(
        level=int(published["level"]),
        task_class=published["class"],
        object_list=tuple(published["object_list"]),
        positions={n: (p["x"], p["y"], p["z"]) for n, p in published["positions"].items()},
        drawer_open=published["pre_action_sequences"] is not None,
        actions=tuple(parse_atomic_action(a) for a in published["action_sequences"]),
        id=published["id"],
    )
    assert task_json(task, ("clean", "complex")) == published


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--tasks", "0"], "--tasks"),
        (["--tasks", "3", "--size", "641x360"], "--size"),
        (["--tasks", "3", "--levels", "2", "--max-actions", "4"], "level 2 empty"),
        (["--tasks", "3", "--levels", "4"], "unknown level"),
        (["--tasks", "3", "--jobs", "0"], "--jobs"),
    ],
)
def test_bad_options_exit_2(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["synth", "--out", str(tmp_path / "X"), "--seed", "1", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert len(err.splitlines()) == 1
    assert "Traceback" not in err
