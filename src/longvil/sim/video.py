"""One rendered demonstration video of one task, start to finish.

:func:`render_video` plans the demonstration and draws the condition (``clean`` / ``complex``)
from its seed (:func:`plan_video`, no PyBullet), then :func:`render_plan` opens its own headless
PyBullet client, builds the scene and the hand, renders the plan and writes an H.264 MP4.  It
returns the planned dwells (for keyframe recall) and what it cost.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from longvil.domain import Action
from longvil.errors import SimulationError
from longvil.sim._pybullet import pb
from longvil.sim.demonstrator import Demonstration, Dwell, plan_demonstration
from longvil.sim.hand import HandProxy
from longvil.sim.photometric import sample_photometric
from longvil.sim.render import (
    DEFAULT_FPS,
    DEFAULT_SIZE,
    FrameRenderer,
    RenderCondition,
    condition_for,
    write_mp4,
)
from longvil.sim.scene import build_scene


@dataclass
class RenderedVideo:
    path: Path
    condition: str
    fps: float
    size: tuple[int, int]
    n_frames: int
    dwells: list[Dwell]
    action_spans: list[tuple[int, int]]
    seconds: float
    background_renders: int
    camera: dict[str, Any] = field(default_factory=dict)

    @property
    def frames_per_second(self) -> float:
        return self.n_frames / self.seconds if self.seconds > 0 else float("inf")

    def side_file(self, task_id: str) -> dict[str, Any]:
        """The dwell side file's content (no timings: the same task gives the same file)."""
        return {
            "id": task_id,
            "condition": self.condition,
            "video": f"./{self.path.name}",
            "fps": self.fps,
            "size": list(self.size),
            "n_frames": self.n_frames,
            "dwells": [d.to_json() for d in self.dwells],
            "action_spans": [list(s) for s in self.action_spans],
            "camera": self.camera,
        }


def _camera_json(cond: RenderCondition) -> dict[str, Any]:
    c = cond.camera
    return {
        "eye": [round(v, 5) for v in c.eye],
        "target": [round(v, 5) for v in c.target],
        "up": [round(v, 5) for v in c.up],
        "fov": round(c.fov, 4),
        "mirrored": True,
        "drift": [round(v, 5) for v in cond.drift],
        **({} if cond.photometric.identity else {"photometric": cond.photometric.describe()}),
    }


@dataclass(frozen=True)
class VideoPlan:
    """Everything one render draws from its seed, before any frame is drawn: the demonstration
    (every frame's state, the dwells), the condition (camera, light, photometric draws) and the
    sensor noise's seed.  Cheap (no PyBullet), so a run can tell whether a video already on disk
    is the one it would render (:meth:`side_file`)."""

    positions: dict[str, tuple[float, float]]
    drawer_open: bool
    condition: str
    fps: float
    size: tuple[int, int]
    demo: Demonstration
    cond: RenderCondition
    noise_seed: int

    def side_file(self, task_id: str, path: str | Path) -> dict[str, Any]:
        """The dwell side file the render of this plan writes beside ``path``."""
        return RenderedVideo(
            Path(path), self.condition, self.fps, self.size, self.demo.n_frames,
            self.demo.dwells, self.demo.action_spans, 0.0, 0, _camera_json(self.cond),
        ).side_file(task_id)  # fmt: skip


def plan_video(
    object_list: Sequence[str],
    positions: dict[str, tuple[float, float]],
    drawer_open: bool,
    actions: Sequence[Action],
    condition: str = "clean",
    seed: int = 0,
    size: tuple[int, int] = DEFAULT_SIZE,
    fps: float = DEFAULT_FPS,
    photometric: bool = False,
) -> VideoPlan:
    """What :func:`render_video` with these arguments will draw (the same streams of ``seed``).
    ``photometric`` varies the complex condition's white balance, light colour temperature,
    exposure and gamma (:mod:`longvil.sim.photometric`), from a stream of its own: the other
    draws, and so every video rendered without it, stay as they were."""
    rng = np.random.default_rng(seed)
    demo_rng, cond_rng, noise_seed = (
        np.random.default_rng(rng.integers(0, 2**63)),
        np.random.default_rng(rng.integers(0, 2**63)),
        int(rng.integers(0, 2**31)),
    )
    photo = (
        sample_photometric(np.random.default_rng(rng.integers(0, 2**63))) if photometric else None
    )
    demo = plan_demonstration(object_list, positions, drawer_open, actions, demo_rng, fps)
    cond = condition_for(condition, cond_rng, size, photo)
    return VideoPlan(dict(positions), drawer_open, condition, fps, size, demo, cond, noise_seed)


def render_video(
    object_list: Sequence[str],
    positions: dict[str, tuple[float, float]],
    drawer_open: bool,
    actions: Sequence[Action],
    path: str | Path,
    condition: str = "clean",
    seed: int = 0,
    size: tuple[int, int] = DEFAULT_SIZE,
    fps: float = DEFAULT_FPS,
    photometric: bool = False,
) -> RenderedVideo:
    """Render and write one demonstration; everything random comes from ``seed``
    (:func:`plan_video`, then :func:`render_plan`)."""
    plan = plan_video(
        object_list, positions, drawer_open, actions, condition, seed, size, fps, photometric
    )
    return render_plan(plan, path)


def render_plan(plan: VideoPlan, path: str | Path) -> RenderedVideo:
    """Render ``plan`` (:func:`plan_video`) and write it to ``path`` as an H.264 MP4."""
    demo, cond, condition, size, fps = plan.demo, plan.cond, plan.condition, plan.size, plan.fps
    t0 = time.perf_counter()
    client = pb.connect(pb.DIRECT)
    if client < 0:  # pragma: no cover - PyBullet failure
        raise SimulationError("cannot start a PyBullet client")
    try:
        scene = build_scene(client, plan.positions, drawer_open=plan.drawer_open)
        hand = HandProxy(client, right_handed=demo.timing.right_handed)
        renderer = FrameRenderer(scene, hand, cond, seed=plan.noise_seed)
        try:
            n = write_mp4(renderer.frames(demo), path, fps, size)
        finally:
            renderer.close()
        bg = renderer.background_renders
    finally:
        pb.disconnect(client)
    return RenderedVideo(
        Path(path),
        condition,
        fps,
        size,
        n,
        demo.dwells,
        demo.action_spans,
        time.perf_counter() - t0,
        bg,
        _camera_json(cond),
    )
