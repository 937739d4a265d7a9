"""An MP4 of the simulated arm at work: one frame every few physics steps, headless.

The camera (:data:`EXECUTION_CAMERA`) stands in front of the table to the right, higher than the
demonstration camera, so the arm at the far edge and what it does are both in view.  Frames are
rendered with PyBullet's TinyRenderer and mirrored left–right like every rendered frame of
:mod:`longvil.sim.render`, so the image agrees with the benchmark: ``left`` (−x) is on the left.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from longvil.sim._pybullet import pb
from longvil.sim.render import CLEAN_LIGHT, Camera, h264_writer

if TYPE_CHECKING:
    from longvil.sim.panda.arm import Arm

#: eye, target, vertical field of view (degrees)
EXECUTION_CAMERA: tuple[tuple[float, float, float], tuple[float, float, float], float] = (
    (-0.42, 0.32, 0.72),
    (0.0, -0.55, 0.06),
    46.0,
)
COMMENT = "longvil execute: a simulated Franka Emika Panda running a robot program"


class ExecutionVideo:
    """A physics-step hook that renders and encodes frames as the run goes."""

    def __init__(self, path: Path, client: int, size: tuple[int, int], fps: float) -> None:
        from longvil.sim.panda.arm import TIME_STEP

        w, h = size
        self.path = path
        self.client = client
        self.size = size
        self.fps = fps
        self.every = max(1, round(1.0 / (fps * TIME_STEP)))
        eye, target, fov = EXECUTION_CAMERA
        self.camera = Camera(eye, target, (0.0, 0.0, 1.0), fov, w, h)
        self._view = self.camera.view_matrix()
        self._proj = self.camera.projection_matrix()
        self._count = 0
        self.frames = 0
        path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
        self._writer: Any = h264_writer(self._tmp, size, fps, COMMENT, crf=28)
        self._closed = False

    def render(self) -> np.ndarray[Any, np.dtype[np.uint8]]:
        w, h = self.size
        light = CLEAN_LIGHT
        _, _, rgba, _, _ = pb.getCameraImage(
            w,
            h,
            self._view,
            self._proj,
            lightDirection=list(light.direction),
            lightColor=list(light.color),
            lightAmbientCoeff=light.ambient,
            lightDiffuseCoeff=light.diffuse,
            lightSpecularCoeff=light.specular,
            shadow=1,
            renderer=pb.ER_TINY_RENDERER,
            flags=pb.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client,
        )
        img = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, ::-1, :3]
        return np.ascontiguousarray(img)

    def capture(self) -> None:
        self._writer.send(self.render())
        self.frames += 1

    def __call__(self, robot: Arm) -> None:
        self._count += 1
        if self._count % self.every == 0:
            self.capture()

    def still(self, robot: Arm, seconds: float) -> None:
        """Hold the current picture for ``seconds`` (rendered once)."""
        frame = self.render()
        for _ in range(max(1, round(seconds * self.fps))):
            self._writer.send(frame)
            self.frames += 1

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._writer.close()
        if self.frames:
            self._tmp.replace(self.path)
        else:  # pragma: no cover - nothing was rendered
            self._tmp.unlink(missing_ok=True)
