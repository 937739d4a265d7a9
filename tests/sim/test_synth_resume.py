"""``longvil synth`` into a folder that holds part of the same benchmark (a run that was stopped)
keeps the videos already rendered with the same settings and renders the rest: the same bytes as
one uninterrupted run, and no video rendered twice."""

from __future__ import annotations

from pathlib import Path

import pytest

from longvil.cli import main

pytestmark = pytest.mark.slow  # renders videos

ARGS = ["--tasks", "2", "--seed", "33", "--levels", "1", "--size", "128x72", "--jobs", "1"]


def _synth(root: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> str:
    capsys.readouterr()
    assert main(["synth", "--out", str(root), *ARGS, *extra]) == 0
    return capsys.readouterr().out


def _files(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def test_a_stopped_run_goes_on_where_it_was(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root = tmp_path / "S"
    out = _synth(root, capsys)
    assert "kept" not in out and "4 rendered" in out
    whole = _files(root)
    videos = sorted(p for p in root.rglob("*.mp4"))
    assert len(videos) == 4
    stamps = {p: p.stat().st_mtime_ns for p in videos}
    # what a stop during the last render leaves: that video half-written under its temporary
    # name, no dwell file for it, and none of the task files (they are written at the end)
    last = videos[-1]
    last.rename(last.with_name(last.name + ".tmp"))
    last.with_name(last.name.replace(".mp4", ".dwells.json")).unlink()
    for task_file in root.glob("level1/*/*.json"):
        if task_file.stem == task_file.parent.name:
            task_file.unlink()
    (root / "synth_manifest.json").unlink()
    # a dwell file cut short is no proof of a whole video: that one is rendered again too
    cut = videos[0].with_name(videos[0].name.replace(".mp4", ".dwells.json"))
    cut.write_bytes(cut.read_bytes()[:40])

    out = _synth(root, capsys)
    assert "2 kept from an earlier run with these settings, 2 rendered" in out, out
    again = {k: v for k, v in _files(root).items() if not k.endswith(".tmp")}
    assert again == whole  # byte for byte what the uninterrupted run wrote
    for p in videos[1:-1]:
        assert p.stat().st_mtime_ns == stamps[p], p  # kept, not rendered again
    assert videos[0].stat().st_mtime_ns != stamps[videos[0]]


def test_other_settings_render_again(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    root = tmp_path / "S"
    _synth(root, capsys)
    before = _files(root)
    # the photometric draws change the complex videos only; clean stays clean and is kept
    out = _synth(root, capsys, "--photometric")
    assert "2 kept from an earlier run with these settings, 2 rendered" in out, out
    after = _files(root)
    changed = sorted(k for k in before if before[k] != after[k])
    assert changed and all("_complex" in k for k in changed if not k.endswith("manifest.json"))
    assert any(k.endswith("_complex.mp4") for k in changed)
    # another seed is another benchmark: nothing of the old one is kept
    out = _synth(root, capsys, "--photometric", "--seed", "34")
    assert "kept" not in out and "4 rendered" in out
