"""The real LongVILBench sample under ordinary camera differences: white balance (every red/blue
gain in {0.8 … 1.2}, a green pair, a tungsten cast), resolution, frame rate, brightness, gamma,
noise, heavy compression, a slight rotation and a mirror.  Each variant is made from the shared
video once per session, the vision backend's GetPlan runs on it in-process, and its plan must
score strict EMA 1 against the sample's ground truth (for the mirror: left and right swapped).

Without the colour constancy of :mod:`longvil.perception.colour`, red ×1.2 / blue ×0.8 and
red ×0.8 / blue ×1.2 find no step at all, and the tungsten cast neither.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from longvil.agent.roles import Scene
from longvil.bench.dataset import load_task
from longvil.bench.metrics import reference_of, score_strict_blocks
from longvil.program.compile import compile_steps
from longvil.video.io import open_video
from tests.conftest import SAMPLE_JSON, SAMPLE_VIDEO, requires_shared_video

cv2 = pytest.importorskip("cv2")
from longvil.perception.backend import VisionGetPlan  # noqa: E402

pytestmark = [pytest.mark.slow, requires_shared_video()]

OBJECTS = ("blue hexagonalprism", "green cuboid", "purple triangularprism", "red cylinder")
GAINS = (0.8, 0.9, 1.0, 1.1, 1.2)
SWAPPED = {"left": "'right'", "right": "'left'"}

Frame = np.ndarray[Any, np.dtype[np.uint8]]


@dataclass(frozen=True)
class Variant:
    """One way of re-shooting the sample: a per-frame transform, a frame-rate change (``keep``
    every n-th frame, or ``repeat`` each frame), an encoder quality, and a mirrored truth."""

    name: str
    transform: Callable[[Frame], Frame] | None = None
    keep: int = 1
    repeat: int = 1
    crf: int = 18
    mirrored: bool = False


def _gains(r: float, g: float, b: float) -> Callable[[Frame], Frame]:
    lut = np.stack([np.clip(np.arange(256) * k, 0, 255) for k in (r, g, b)], axis=1).astype(
        np.uint8
    )

    def f(x: Frame) -> Frame:
        return np.asarray(cv2.LUT(x, lut.reshape(1, 256, 3)), dtype=np.uint8)

    return f


def _gamma(gamma: float) -> Callable[[Frame], Frame]:
    lut = np.clip(255.0 * (np.arange(256) / 255.0) ** gamma, 0, 255).astype(np.uint8)
    return lambda x: np.asarray(cv2.LUT(x, lut), dtype=np.uint8)


def _resize(w: int, h: int) -> Callable[[Frame], Frame]:
    return lambda x: np.asarray(cv2.resize(x, (w, h), interpolation=cv2.INTER_AREA), np.uint8)


def _noise(sigma: float) -> Callable[[Frame], Frame]:
    rng = np.random.default_rng(7)

    def f(x: Frame) -> Frame:
        n = rng.normal(0.0, sigma, x.shape)
        return np.clip(x.astype(np.float32) + n, 0, 255).astype(np.uint8)

    return f


def _rotate(deg: float) -> Callable[[Frame], Frame]:
    def f(x: Frame) -> Frame:
        h, w = x.shape[:2]
        m = cv2.getRotationMatrix2D((w / 2.0, h / 2.0), deg, 1.0)
        out = cv2.warpAffine(x, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        return np.asarray(out, dtype=np.uint8)

    return f


def _mirror(x: Frame) -> Frame:
    return np.ascontiguousarray(x[:, ::-1])


def _fmt(k: float) -> str:
    return f"{k:.2f}".rstrip("0").rstrip(".")


CASTS = [Variant(f"red{_fmt(r)}-blue{_fmt(b)}", _gains(r, 1.0, b)) for r in GAINS for b in GAINS]
CASTS += [
    Variant("green1.15", _gains(1.0, 1.15, 1.0)),
    Variant("green0.85", _gains(1.0, 0.85, 1.0)),
    Variant("tungsten", _gains(1.2, 1.0, 0.75)),
]
CAMERAS = [
    Variant("640x360", _resize(640, 360)),
    Variant("1280x720", _resize(1280, 720)),
    Variant("15fps", keep=2),
    Variant("60fps", repeat=2),
    Variant("brighter25", _gains(1.25, 1.25, 1.25)),
    Variant("darker25", _gains(0.75, 0.75, 0.75)),
    Variant("gamma0.7", _gamma(0.7)),
    Variant("gamma1.4", _gamma(1.4)),
    Variant("noise8", _noise(8.0)),
    Variant("crf40", crf=40),
    Variant("rotated3", _rotate(3.0)),
    Variant("mirrored", _mirror, mirrored=True),
]


def _encode(v: Variant, path: Path) -> None:
    from longvil.sim.render import h264_writer

    with open_video(SAMPLE_VIDEO) as reader:
        fps = reader.fps / v.keep * v.repeat
        writer: Any = None
        tmp = path.with_name(f".{path.name}")
        try:
            for i, frame in enumerate(reader):
                if i % v.keep:
                    continue
                out = v.transform(frame) if v.transform is not None else frame
                if writer is None:
                    size = (out.shape[1], out.shape[0])
                    writer = h264_writer(tmp, size, fps, "longvil test variant", crf=v.crf)
                for _ in range(v.repeat):
                    writer.send(np.ascontiguousarray(out))
        finally:
            if writer is not None:
                writer.close()
    tmp.replace(path)


@pytest.fixture(scope="module")
def variant_video(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Callable[[Variant], Path]]:
    """Each variant's video, encoded on first use and kept for the module."""
    root = tmp_path_factory.mktemp("camera_variants")
    made: dict[str, Path] = {}

    def get(v: Variant) -> Path:
        if v.name not in made:
            path = root / f"{v.name}.mp4"
            _encode(v, path)
            made[v.name] = path
        return made[v.name]

    yield get


def _mirrored_task(tmp: Path) -> Path:
    """The sample's ground truth seen in a mirror: left and right swapped, x negated."""
    data = json.loads(SAMPLE_JSON.read_text(encoding="utf-8"))

    def flip(text: str) -> str:
        return re.sub(r"'(left|right)'", lambda m: SWAPPED[m.group(1)], text)

    data["action_sequences"] = [flip(s) for s in data["action_sequences"]]
    data["code"] = [flip(s) for s in data["code"]]
    for pos in data["positions"].values():
        pos["x"] = -pos["x"]
    path = tmp / "mirrored_task.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def _ema(video: Path, task_path: Path) -> tuple[float, list[str]]:
    with open_video(video) as reader:
        proposal = VisionGetPlan().get_plan(Scene(reader, OBJECTS, str(video)), [])
    steps = [p.step.atomic() for p in proposal.steps if p.step is not None]
    task = load_task(task_path)
    outcome = score_strict_blocks(task, compile_steps(steps), reference_of(task))
    return outcome.EMA, [str(a) for step in steps for a in step]


def _check(v: Variant, variant_video: Callable[[Variant], Path], tmp_path: Path) -> None:
    video = variant_video(v)
    task = _mirrored_task(tmp_path) if v.mirrored else SAMPLE_JSON
    ema, actions = _ema(video, task)
    assert math.isclose(ema, 1.0), f"{v.name}: {actions}"


@pytest.mark.parametrize("variant", CASTS, ids=[v.name for v in CASTS])
def test_white_balance_and_colour_casts(
    variant: Variant, variant_video: Callable[[Variant], Path], tmp_path: Path
) -> None:
    _check(variant, variant_video, tmp_path)


@pytest.mark.parametrize("variant", CAMERAS, ids=[v.name for v in CAMERAS])
def test_resolution_rate_exposure_noise_and_geometry(
    variant: Variant, variant_video: Callable[[Variant], Path], tmp_path: Path
) -> None:
    _check(variant, variant_video, tmp_path)
