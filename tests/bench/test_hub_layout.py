"""Where a Hub copy keeps its files (pure: file names in, published layout out)."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import pytest

from longvil.bench.hub import parse_hf_uri
from longvil.bench.hub_layout import archives_for, extract_tasks, plan_layout, select, task_files
from longvil.errors import ConfigError, DatasetError

NAMES = [
    "README.md",
    "LongVILBench/level1/level1_2_blockmanipulation_0/level1_2_blockmanipulation_0.json",
    "LongVILBench/level1/level1_2_blockmanipulation_0/level1_2_blockmanipulation_0_clean.mp4",
    "LongVILBench/level1/level1_2_blockmanipulation_0/level1_2_blockmanipulation_0_complex.mp4",
    "level3_9_vegetablesorting_4/level3_9_vegetablesorting_4.json",  # flat: level from the id
    "level3_9_vegetablesorting_4/level3_9_vegetablesorting_4_clean.mp4",
    "other/notes.json",
]


def test_task_files_find_levels_from_folders_and_ids() -> None:
    files = task_files(NAMES)
    assert [(f.task_id, f.level, f.kind, f.condition) for f in files] == [
        ("level1_2_blockmanipulation_0", 1, "annotation", None),
        ("level1_2_blockmanipulation_0", 1, "video", "clean"),
        ("level1_2_blockmanipulation_0", 1, "video", "complex"),
        ("level3_9_vegetablesorting_4", 3, "annotation", None),
        ("level3_9_vegetablesorting_4", 3, "video", "clean"),
    ]
    assert str(files[0].dest) == (
        "level1/level1_2_blockmanipulation_0/level1_2_blockmanipulation_0.json"
    )
    assert str(files[3].dest).startswith("level3/level3_9_vegetablesorting_4/")
    picked = select(files, [1], ["clean"], annotations_only=False)
    assert [f.source.rsplit("/", 1)[1] for f in picked] == [
        "level1_2_blockmanipulation_0.json",
        "level1_2_blockmanipulation_0_clean.mp4",
    ]
    assert all(f.kind == "annotation" for f in select(files, [1, 3], ["clean"], True))


def test_layouts_archives_and_the_unknown() -> None:
    assert plan_layout(NAMES, "r") == "tree"
    names = ["README.md", "level1.zip", "level2.tar.gz", "level3_clean.tgz", "all.zip"]
    assert plan_layout(names, "r") == "archive"
    assert archives_for(names, [1, 3], ["complex"]) == ["all.zip", "level1.zip"]
    with pytest.raises(DatasetError, match=r"unknown layout.*data.parquet"):
        plan_layout(["README.md", "data.parquet"], "r")


def test_archive_members_cannot_leave_the_output(tmp_path: Path) -> None:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("x/level1/level1_1_a_0/level1_1_a_0.json", b"{}")
        z.writestr("../level1_1_b_0/level1_1_b_0.json", b"{}")
        z.writestr("/abs/level1_1_c_0/level1_1_c_0.json", b"{}")
    archive = tmp_path / "a.zip"
    archive.write_bytes(buf.getvalue())
    out = tmp_path / "out"
    got, written = extract_tasks(archive, out, [1], ["clean"], False)
    assert [f.task_id for f in got] == ["level1_1_a_0"] and written == 1
    assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*.json")) == [
        "out/level1/level1_1_a_0/level1_1_a_0.json"
    ]
    assert extract_tasks(archive, out, [1], ["clean"], False)[1] == 0  # already there
    (tmp_path / "bad.zip").write_bytes(b"PK\x03\x04 not really")
    with pytest.raises(DatasetError, match="not a readable zip/tar archive"):
        extract_tasks(tmp_path / "bad.zip", out, [1], ["clean"], False)


def test_hf_uris() -> None:
    assert parse_hf_uri("hf://cq838/LongVILBench") == ("cq838/LongVILBench", None)
    assert parse_hf_uri("hf://datasets/cq838/LongVILBench@v1.0") == ("cq838/LongVILBench", "v1.0")
    for bad in ("hf://LongVILBench", "hf://a/b/c", "hf://a/b@"):
        with pytest.raises(ConfigError, match="hf://owner/name"):
            parse_hf_uri(bad)
