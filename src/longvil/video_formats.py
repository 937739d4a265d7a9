"""The two video formats longvil writes, declared once: the library's defaults, the command
line's defaults and their help text all read these.

* :data:`DEMONSTRATION` — a synthetic demonstration (``longvil synth``, :mod:`longvil.sim.render`):
  LongVILBench's own 640×360 at 30 fps.
* :data:`EXECUTION` — the video of a program running on the simulated Panda (``longvil execute
  --video``, ``bench run --execute``): smaller, 480×270 at 24 fps, since it is for looking at.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class VideoFormat:
    #: width, height in pixels
    size: tuple[int, int]
    #: frames per second
    fps: float

    @property
    def size_text(self) -> str:
        return f"{self.size[0]}x{self.size[1]}"

    @property
    def fps_text(self) -> str:
        return f"{self.fps:g}"


DEMONSTRATION = VideoFormat((640, 360), 30.0)
EXECUTION = VideoFormat((480, 270), 24.0)

__all__ = ["DEMONSTRATION", "EXECUTION", "VideoFormat"]
