"""Rendered samples end to end: decodable clean and complex videos, dwell side files, and the
rendered hand's speed minima at the planned dwells (seen from the pixels)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d, label

from longvil.bench.dataset import load_benchmark
from longvil.cli import main

W, H = 256, 144


@pytest.fixture(scope="module")
def rendered(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("synth") / "R"
    args = ["synth", "--out", str(root), "--tasks", "3", "--seed", "21", "--levels", "1",
            "--size", f"{W}x{H}", "--jobs", "1"]  # fmt: skip
    assert main(args) == 0
    return root


def _frames(path: Path) -> list[NDArray[np.uint8]]:
    reader = imageio.get_reader(str(path))
    frames = [np.asarray(f) for f in reader]
    reader.close()
    return frames


def test_videos_decode_and_match_their_side_files(rendered: Path) -> None:
    samples = load_benchmark(rendered)
    assert {s.condition for s in samples} == {"clean", "complex"}
    assert len(samples) == 6
    for s in samples:
        assert s.has_video and s.video is not None
        assert s.video.name == f"{s.id}_{s.condition}.mp4"
        side_path = s.video.with_name(f"{s.id}_{s.condition}.dwells.json")
        side = json.loads(side_path.read_text())
        assert side["id"] == s.id and side["condition"] == s.condition
        frames = _frames(s.video)
        assert len(frames) == side["n_frames"]
        assert frames[0].shape == (H, W, 3)
        # One grasp per pick, one release per place, two per drawer action, in order.
        kinds = [d["kind"] for d in side["dwells"]]
        expected: list[str] = []
        for a in s.task.action_sequences:
            expected += {"pick": ["grasp"], "place": ["release"]}.get(
                a.split("(")[0], ["grasp", "release"]
            )
        assert kinds == expected
        assert all(0 < d["start"] <= d["end"] < side["n_frames"] for d in side["dwells"])
        raw = json.loads(s.json_path.read_text())
        assert "dwells" not in json.dumps(raw)  # the plan stays out of the sample


def test_clean_and_complex_differ(rendered: Path) -> None:
    sample = load_benchmark(rendered)[0]
    base = sample.video
    assert base is not None
    clean = _frames(base.with_name(f"{sample.id}_clean.mp4"))[0].astype(float)
    complex_ = _frames(base.with_name(f"{sample.id}_complex.mp4"))[0].astype(float)
    assert np.abs(clean - complex_).mean() > 5


def _hand_track(frames: list[NDArray[np.uint8]]) -> NDArray[np.float64]:
    """The lower (distal) end of the largest skin-coloured blob that differs from the first
    (hand-free) frame — compression smears skin-like colours along orange and brown edges."""
    out = np.full((len(frames), 2), math.nan)
    background = frames[0].astype(np.float32)
    for i, img in enumerate(frames):
        f = img.astype(np.float32)
        s = f.sum(axis=2)
        r, g = f[..., 0] / np.maximum(s, 1), f[..., 1] / np.maximum(s, 1)
        skin = (s >= 100) & (r - g >= 0.035) & (g >= 0.26) & (g <= 0.37) & (1 - r - g >= 0.1)
        skin &= np.abs(f - background).max(axis=2) > 30
        lab, n = label(skin)
        if n == 0:
            continue
        sizes = np.bincount(lab.ravel())[1:]
        if sizes.max() < 0.004 * skin.size:
            continue
        vs, us = np.nonzero(lab == int(np.argmax(sizes)) + 1)
        low = vs >= np.percentile(vs, 70)
        out[i] = (us[low].mean(), vs[low].mean())
    return out


def test_hand_speed_minima_sit_at_the_planned_dwells(rendered: Path) -> None:
    """A simple pixel-level check: skin blob → speed → smoothed minima within ±5 frames."""
    for s in load_benchmark(rendered, conditions=["clean"]):
        assert s.video is not None
        side = json.loads(s.video.with_name(f"{s.id}_clean.dwells.json").read_text())
        track = _hand_track(_frames(s.video))
        assert np.isnan(track[-1]).all()  # the hand has left
        v = np.linalg.norm(np.diff(track, axis=0), axis=1)
        ok = np.isfinite(v)
        idx = np.arange(len(v))
        v = gaussian_filter1d(np.interp(idx, idx[ok], v[ok]), 5.0)
        minima = [i for i in range(1, len(v) - 1) if v[i] <= v[i - 1] and v[i] < v[i + 1]]
        for d in side["dwells"]:
            assert any(d["start"] - 5 <= m <= d["end"] + 5 for m in minima), (s.id, d, minima)
