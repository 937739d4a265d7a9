"""One render job of ``longvil synth`` and what it reports: named by the renderer and by the
executors (:mod:`longvil.bench.executors`), so it sits below both."""

from __future__ import annotations

from dataclasses import dataclass

from longvil.bench.synth.sampler import SynthTask

#: One task's renders: (root, task, seed, index, conditions, size, fps, photometric), as
#: :func:`longvil.bench.synth.generate.render_job` takes it.
RenderJob = tuple[str, SynthTask, int, int, tuple[str, ...], tuple[int, int], float, bool]


@dataclass
class VideoSummary:
    id: str
    condition: str
    path: str
    n_frames: int
    seconds: float
    dwells: int
    #: already on disk from an earlier run with the same settings, not rendered again
    kept: bool = False


__all__ = ["RenderJob", "VideoSummary"]
