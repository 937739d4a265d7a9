"""Generated test videos with known hand motion: a skin-coloured blob (optionally with a forearm
entering from the top edge) that moves with minimum-jerk profiles and dwells at known frames."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from longvil.video.io import write_video

SKIN = (224, 172, 140)


def min_jerk(n: int) -> NDArray[Any]:
    """Fractions 0..1 over ``n`` steps of a minimum-jerk move (endpoints excluded at 0)."""
    t = np.arange(1, n + 1) / n
    return np.asarray(10 * t**3 - 15 * t**4 + 6 * t**5)


@dataclass
class Motion:
    positions: NDArray[Any]  # (N, 2) x, y in pixels
    dwells: list[tuple[int, int]]  # [first, last] frame of each dwell

    @property
    def dwell_centres(self) -> list[int]:
        return [(a + b) // 2 for a, b in self.dwells]


def blob_motion(
    waypoints: list[tuple[float, float]], move_frames: list[int], dwell_frames: list[int]
) -> Motion:
    """Dwell at waypoint 0, move to waypoint 1, dwell, ... ``dwell_frames`` has one entry per
    waypoint, ``move_frames`` one per move."""
    assert len(dwell_frames) == len(waypoints) and len(move_frames) == len(waypoints) - 1
    pts: list[NDArray[Any]] = []
    dwells: list[tuple[int, int]] = []
    n = 0
    for k, wp in enumerate(waypoints):
        d = dwell_frames[k]
        pts.append(np.tile(np.asarray(wp, dtype=float), (d, 1)))
        dwells.append((n, n + d - 1))
        n += d
        if k < len(move_frames):
            a, b = np.asarray(wp, dtype=float), np.asarray(waypoints[k + 1], dtype=float)
            f = min_jerk(move_frames[k])[:-1]  # the last step is the next dwell's first frame
            pts.append(a + (b - a) * f[:, None])
            n += len(f)
    return Motion(np.concatenate(pts), dwells)


@dataclass
class Scene:
    size: tuple[int, int] = (640, 360)
    radius: float = 20.0
    colour: tuple[int, int, int] = SKIN
    background: str = "grey"  # "grey" | "wood" | "white"
    arm: bool = False
    arm_entry_x: float = 0.5  # fraction of the width where the forearm enters at the top edge
    cast: tuple[float, float, float] = (1.0, 1.0, 1.0)  # light colour
    brightness: tuple[float, float] = (1.0, 1.0)  # light intensity at the first and last frame
    noise: float = 0.0  # sensor noise, std in grey levels
    seed: int = 0
    drift: tuple[float, float] = (0.0, 0.0)  # camera drift, pixels per frame (x, y)
    distractors: list[tuple[int, int, int, tuple[int, int, int]]] = field(
        default_factory=list
    )  # x, y, r, colour


def _background(scene: Scene) -> NDArray[Any]:
    w, h = scene.size
    yy, xx = np.mgrid[0:h, 0:w].astype(float)
    if scene.background == "wood":
        grain = 0.5 + 0.5 * np.sin(xx / 7.0 + 3 * np.sin(yy / 40.0))
        base = np.array([168.0, 118.0, 78.0])
        img = base[None, None, :] * (0.85 + 0.15 * grain[:, :, None])
    elif scene.background == "white":
        img = np.full((h, w, 3), 228.0)
    else:
        img = np.full((h, w, 3), 128.0) + 10 * np.sin(xx / 50.0)[:, :, None]
    for x, y, r, colour in scene.distractors:
        m = (xx - x) ** 2 + (yy - y) ** 2 <= r * r
        img[m] = colour
    return img


def render(scene: Scene, motion: Motion) -> list[NDArray[np.uint8]]:
    w, h = scene.size
    rng = np.random.default_rng(scene.seed)
    bg = _background(scene).astype(np.float32)
    skin = np.asarray(scene.colour, dtype=np.float32)
    cast = np.asarray(scene.cast, dtype=np.float32)
    r = scene.radius
    n = len(motion.positions)
    # sensor noise: a pool of independent fields, one drawn per frame (cheaper than fresh noise)
    noise = (
        [rng.standard_normal((h, w, 3), dtype=np.float32) * scene.noise for _ in range(12)]
        if scene.noise
        else []
    )
    frames: list[NDArray[np.uint8]] = []
    for i, (cx, cy) in enumerate(motion.positions):
        img = bg.copy()
        if scene.arm:
            entry = (round(scene.arm_entry_x * w * 16), (-5 * 16))
            cv2.line(
                img,
                entry,
                (round(cx * 16), round(cy * 16)),
                (skin * 0.9).tolist(),
                round(1.4 * r),
                cv2.LINE_AA,
                4,
            )
        x0, x1 = max(0, int(cx - r - 1)), min(w, int(cx + r + 2))
        y0, y1 = max(0, int(cy - r - 1)), min(h, int(cy + r + 2))
        yy, xx = np.mgrid[y0:y1, x0:x1].astype(np.float32)
        d2 = ((xx - cx) ** 2 + (yy - cy) ** 2) / r**2
        hand = d2 <= 1.0
        patch = img[y0:y1, x0:x1]
        patch[hand] = skin[None, :] * (0.7 + 0.3 * (1.0 - d2[hand]))[:, None]  # darker rim
        if scene.drift != (0.0, 0.0):
            shift = np.float32([[1, 0, scene.drift[0] * i], [0, 1, scene.drift[1] * i]])
            img = cv2.warpAffine(img, shift, (w, h), borderMode=cv2.BORDER_REFLECT)
        frac = i / max(n - 1, 1)
        light = scene.brightness[0] + (scene.brightness[1] - scene.brightness[0]) * frac
        img *= cast[None, None, :] * np.float32(light)
        if scene.noise:
            img += noise[rng.integers(len(noise))]
        frames.append(np.clip(img, 0, 255).astype(np.uint8))
    return frames


def write_scene(path: Path, scene: Scene, motion: Motion, fps: float = 30.0) -> Path:
    write_video(path, render(scene, motion), fps)
    return path


def standard_motion(size: tuple[int, int] = (640, 360)) -> Motion:
    """Four interior dwells (10-14 frames) joined by 18-24-frame moves across the frame, with a
    short hold at either end: 177 frames.  ``interior_dwells`` are the ones a detector must find."""
    w, h = size
    wps = [
        (0.15 * w, 0.35 * h),
        (0.35 * w, 0.6 * h),
        (0.7 * w, 0.75 * h),
        (0.6 * w, 0.3 * h),
        (0.3 * w, 0.4 * h),
        (0.8 * w, 0.55 * h),
    ]
    return blob_motion(wps, move_frames=[22, 20, 24, 18, 22], dwell_frames=[3, 12, 10, 14, 12, 3])


def interior_dwells(motion: Motion) -> list[tuple[int, int]]:
    return motion.dwells[1:-1]
