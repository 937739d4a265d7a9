"""``longvil keyframes``: the real sample (acceptance), outputs, options and bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from longvil.cli import main
from tests.video.conftest import SAMPLE_VIDEO, UPSTREAM_KEYFRAMES, requires_sample

OUTPUTS = (
    "keyframes.json",
    "keyframelist.json",
    "frames_with_hand.json",
    "speed_plot.png",
    "contact_sheet.png",
)


def run_cli(*args: str | Path) -> subprocess.CompletedProcess[str]:
    """The command as a user runs it: a separate process."""
    return subprocess.run(
        [sys.executable, "-m", "longvil.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def load(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def sample_out(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sample")
    assert (
        main(
            ["keyframes", str(SAMPLE_VIDEO), "--out", str(out), "--no-completion", "--no-progress"]
        )
        == 0
    )
    return out


@requires_sample
def test_sample_keyframes_match_upstream(sample_out: Path) -> None:
    doc = load(sample_out / "keyframes.json")
    keyframes = doc["keyframes"]
    # each published keyframe found within ±3 frames; at most one keyframe that is not one of them
    missed = [u for u in UPSTREAM_KEYFRAMES if min(abs(k - u) for k in keyframes) > 3]
    extra = [k for k in keyframes if min(abs(k - u) for u in UPSTREAM_KEYFRAMES) > 3]
    assert missed == [] and len(extra) <= 1, (keyframes, missed, extra)
    assert doc["tracker"] == "mediapipe" and doc["frame_count"] == 312 and doc["fps"] == 30.0
    first, last = doc["hand_frame_range"]
    assert 26 <= first <= 32 and 269 <= last <= 275  # a hand from about frame 29 to 272
    assert (
        load(sample_out / "keyframelist.json") == keyframes
    )  # --no-completion: the list before completion
    assert load(sample_out / "frames_with_hand.json") == doc["frames_with_hand"]


@requires_sample
def test_sample_outputs_are_complete(sample_out: Path) -> None:
    for name in OUTPUTS:
        assert (sample_out / name).stat().st_size > 0, name
    doc = load(sample_out / "keyframes.json")
    tracks = doc["tracks"]
    assert set(tracks["hands"]) >= {"Left", "Right"}
    left = tracks["hands"]["Left"]
    assert len(left["positions"]) == 312 and left["detected_frames"] > 150
    assert doc["completion"]["method"] == "none" and doc["completed_keyframes"] == doc["keyframes"]
    sheet = cv2.imread(str(sample_out / "contact_sheet.png"))
    plot = cv2.imread(str(sample_out / "speed_plot.png"))
    assert sheet is not None and plot is not None
    rows = -(-len(doc["keyframes"]) // 4)
    assert sheet.shape[1] == 4 * 320 and sheet.shape[0] == 34 + rows * (180 + 26)
    assert plot.shape[1] >= 1000
    assert not [
        p for p in sample_out.iterdir() if p.name.startswith(".")
    ]  # no temporary files left


def test_completion_options(blob_video: Path, tmp_path: Path) -> None:
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    assert (
        main(["keyframes", str(blob_video), "--out", str(a), "--hands", "skin", "--no-progress"])
        == 0
    )
    assert (
        main(
            [
                "keyframes",
                str(blob_video),
                "--out",
                str(b),
                "--hands",
                "skin",
                "--no-progress",
                "--delta-frames",
                "20",
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "keyframes",
                str(blob_video),
                "--out",
                str(c),
                "--hands",
                "skin",
                "--no-progress",
                "--delta",
                "0.5",
                "--completion",
                "upstream",
            ]
        )
        == 0
    )
    da, db, dc = (load(d / "keyframes.json") for d in (a, b, c))
    assert da["keyframes"] == db["keyframes"] == dc["keyframes"]
    assert (
        da["completion"]["added"] == []
    )  # no gap above 100 frames in a 155-frame video with 4 dwells
    assert db["completion"]["delta_frames"] == 20 and db["completion"]["added"]
    assert (
        load(b / "keyframelist.json")
        == db["completed_keyframes"]
        == sorted(set(db["keyframes"]) | set(db["completion"]["added"]))
    )
    assert dc["completion"]["method"] == "upstream"


def test_folder_of_frames_input(tmp_path: Path, blob_video: Path) -> None:
    from longvil.video.io import open_video

    folder = tmp_path / "frames"
    folder.mkdir()
    with open_video(blob_video) as v:
        for i, f in enumerate(v):
            cv2.imwrite(str(folder / f"{i:04d}.jpg"), cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    out = tmp_path / "out"
    assert (
        main(
            [
                "keyframes",
                str(folder),
                "--out",
                str(out),
                "--hands",
                "skin",
                "--no-progress",
                "--fps",
                "30",
            ]
        )
        == 0
    )
    assert len(load(out / "keyframes.json")["keyframes"]) == 6


@pytest.mark.parametrize("case", ["missing", "empty", "text"])
def test_bad_video_exits_2_with_one_line(tmp_path: Path, case: str) -> None:
    path = {
        "missing": tmp_path / "nope.mp4",
        "empty": tmp_path / "empty.mp4",
        "text": tmp_path / "text.mp4",
    }[case]
    if case == "empty":
        path.write_bytes(b"")
    if case == "text":
        path.write_text("definitely not a video\n")
    proc = run_cli("keyframes", path, "--out", tmp_path / "out")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("longvil: error: ") and str(path) in lines[0], (
        proc.stderr
    )
    assert "Traceback" not in proc.stderr and not (tmp_path / "out").exists()


def test_video_without_a_hand_warns_and_exits_0(no_hand_video: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = run_cli("keyframes", no_hand_video, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "no hand found" in proc.stderr and "WARNING" in proc.stderr
    assert load(out / "keyframelist.json") == [0, 23]
    assert load(out / "frames_with_hand.json") == []
    assert all((out / name).is_file() for name in OUTPUTS)


def test_one_frame_video(one_frame_video: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert main(["keyframes", str(one_frame_video), "--out", str(out), "--no-progress"]) == 0
    assert load(out / "keyframelist.json") == [0]
    assert cv2.imread(str(out / "contact_sheet.png")) is not None


def test_usage_errors_exit_2(blob_video: Path, tmp_path: Path) -> None:
    base = ["keyframes", str(blob_video), "--out", str(tmp_path)]
    assert main([*base, "--delta", "1", "--delta-frames", "30"]) == 2
    assert main([*base, "--hands", "openpose"]) == 2
    assert main([*base, "--max-side", "-4"]) == 2


def test_speed_plot_marks_completion_frames(blob_video: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    assert (
        main(
            [
                "keyframes",
                str(blob_video),
                "--out",
                str(out),
                "--hands",
                "skin",
                "--no-progress",
                "--delta-frames",
                "20",
            ]
        )
        == 0
    )
    plot = cv2.imread(str(out / "speed_plot.png"))
    # dashed green completion lines (matplotlib C2 = #2ca02c) are drawn
    green = (np.abs(plot.astype(int) - (0x2C, 0xA0, 0x2C)).sum(axis=2) < 40).sum()
    assert green > 50


def test_tracker_options_reach_the_trackers(
    blob_video: Path, no_hand_video: Path, tmp_path: Path
) -> None:
    out = tmp_path / "skin"
    assert (
        main(
            [
                "keyframes",
                str(blob_video),
                "--out",
                str(out),
                "--hands",
                "skin",
                "--max-side",
                "160",
                "--no-progress",
            ]
        )
        == 0
    )
    assert load(out / "keyframes.json")["tracks"]["details"]["work_size"] == [160, 90]
    out = tmp_path / "mp"
    args = ["keyframes", str(no_hand_video), "--out", str(out), "--hands", "mediapipe"]
    assert main([*args, "--max-side", "160", "--detect-every", "1", "--no-progress"]) == 0
    details = load(out / "keyframes.json")["tracks"]["details"]
    assert details["tracked_size"] == [160, 90] and details["detect_every"] == 1


def test_output_folder_that_cannot_be_made_is_one_line(blob_video: Path, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    proc = run_cli("keyframes", blob_video, "--out", blocker / "sub", "--hands", "skin")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot create the output folder" in lines[0], proc.stderr
