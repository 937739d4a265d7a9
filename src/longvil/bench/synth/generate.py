"""``longvil synth``: a whole synthetic benchmark — tasks, ground truth, videos, dwell files.

:func:`generate` samples the tasks (:func:`~longvil.bench.synth.sampler.sample_benchmark`), renders
each task's demonstration under the requested conditions (optionally over ``jobs`` processes), and
writes ``ROOT/level{L}/<id>/<id>.json`` with the videos and their ``<id>_<condition>.dwells.json``
side files beside it, and ``ROOT/synth_manifest.json`` (options and distribution).  Every random
choice comes from the seed: the same options write the same JSON bytes.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from longvil.bench.dataset import find_task_files
from longvil.bench.synth.jobs import RenderJob, VideoSummary
from longvil.bench.synth.sampler import DEFAULT_MAX_ACTIONS, SynthTask, sample_benchmark
from longvil.bench.synth.stats import distribution
from longvil.bench.synth.writer import dumps, dwell_name, task_dir, video_name, write_task
from longvil.errors import ConfigError
from longvil.io_utils import atomic_write_text
from longvil.version import __version__
from longvil.video_formats import DEMONSTRATION

if TYPE_CHECKING:
    from longvil.bench.executors import Executor

log = logging.getLogger(__name__)

CONDITION_INDEX = {"clean": 0, "complex": 1}
MANIFEST = "synth_manifest.json"


@dataclass(frozen=True)
class SynthOptions:
    out: Path
    tasks: int
    seed: int
    levels: tuple[int, ...] = (1, 2, 3)
    max_actions: int = DEFAULT_MAX_ACTIONS
    render: bool = True
    conditions: tuple[str, ...] = ("clean", "complex")
    size: tuple[int, int] = DEMONSTRATION.size
    fps: float = DEMONSTRATION.fps
    jobs: int = 1
    progress: bool = True
    #: vary the complex condition's white balance, light colour temperature, exposure and gamma
    photometric: bool = False


@dataclass
class SynthResult:
    tasks: list[SynthTask]
    json_paths: list[Path]
    videos: list[VideoSummary] = field(default_factory=list)
    stale: list[Path] = field(default_factory=list)

    @property
    def frames(self) -> int:
        """Frames this run rendered (the kept videos' are not counted)."""
        return sum(v.n_frames for v in self.rendered)

    @property
    def render_seconds(self) -> float:
        return sum(v.seconds for v in self.videos)

    @property
    def rendered(self) -> list[VideoSummary]:
        """The videos this run rendered (not the ones it kept)."""
        return [v for v in self.videos if not v.kept]

    @property
    def kept(self) -> list[VideoSummary]:
        """The videos already on disk from an earlier run with the same settings."""
        return [v for v in self.videos if v.kept]


def video_seed(seed: int, index: int, condition: str) -> int:
    """The seed of one video (its demonstration timing, camera, light and noise)."""
    ss = np.random.SeedSequence([int(seed) & 0xFFFFFFFF, 0xD17, index, CONDITION_INDEX[condition]])
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def render_job(args: RenderJob) -> list[VideoSummary]:
    """Render one task's videos (and their dwell files) under its folder of ``root``.  A video
    already there whose dwell file is the one this render would write (same task, seed, size,
    frame rate, condition draws and renderer plan) is kept, not rendered again: a run that was
    stopped part-way goes on where it was (:func:`kept_video`)."""
    root, task, seed, index, conditions, size, fps, photometric = args
    from longvil.sim.video import plan_video, render_plan

    folder = task_dir(root, task)
    out: list[VideoSummary] = []
    for cond in conditions:
        path, dwell_file = folder / video_name(task, cond), folder / dwell_name(task, cond)
        plan = plan_video(
            task.object_list, task.xy(), task.drawer_open, task.actions, cond,
            video_seed(seed, index, cond), size, fps, photometric,
        )  # fmt: skip
        if kept_video(path, dwell_file, dumps(plan.side_file(task.id, path))):
            out.append(
                VideoSummary(task.id, cond, str(path), plan.demo.n_frames, 0.0,
                             len(plan.demo.dwells), kept=True)
            )  # fmt: skip
            continue
        rendered = render_plan(plan, path)
        atomic_write_text(dwell_file, dumps(rendered.side_file(task.id)))
        out.append(
            VideoSummary(
                task.id, cond, str(path), rendered.n_frames, rendered.seconds, len(rendered.dwells)
            )
        )
    return out


def kept_video(video: Path, dwell_file: Path, side: str) -> bool:
    """Whether ``video`` is already the render whose dwell file reads ``side``.  A render writes
    its video under a temporary name and renames it, then writes the dwell file: both there and
    the dwell file's bytes equal to this run's means the video is whole and the same."""
    try:
        return video.stat().st_size > 0 and dwell_file.read_text(encoding="utf-8") == side
    except (OSError, UnicodeDecodeError):
        return False


def _check_render_available() -> None:
    try:
        import imageio_ffmpeg  # noqa: F401

        import longvil.sim._pybullet  # noqa: F401
    except ImportError as exc:
        raise ConfigError(
            f"rendering needs {exc.name} (pip install 'longvil[sim,video]'), or pass --no-render"
        ) from None


def generate(options: SynthOptions, executor: Executor | None = None) -> SynthResult:
    """Write a synthetic benchmark under ``options.out``, rendering on ``executor`` (default:
    the local one with ``options.jobs`` processes; :mod:`longvil.bench.executors`)."""
    if options.tasks < 1:
        raise ConfigError("--tasks must be at least 1")
    if options.jobs < 1:
        raise ConfigError("--jobs must be at least 1")
    w, h = options.size
    if options.render:
        if w < 16 or h < 16 or w % 2 or h % 2:
            raise ConfigError(f"--size must be even and at least 16x16, not {w}x{h}")
        if not options.fps > 0:
            raise ConfigError("--fps must be positive")
        _check_render_available()
    root = Path(options.out)
    if root.exists() and not root.is_dir():
        raise ConfigError(f"--out {root} exists and is not a directory")
    before = set(find_task_files(root)) if root.is_dir() else set()
    tasks = sample_benchmark(
        options.tasks, options.seed, options.levels, options.max_actions, options.progress
    )
    conditions = tuple(options.conditions) if options.render else ()
    result = SynthResult(tasks, [])
    if options.render:
        result.videos = _render_all(root, tasks, options, conditions, executor)
    for task in tasks:
        result.json_paths.append(write_task(root, task, conditions))
    result.stale = sorted(before - set(result.json_paths))
    if result.stale:
        log.warning(
            "%s holds %d task file(s) this run did not write (e.g. %s); "
            "they are part of the benchmark now",
            root,
            len(result.stale),
            result.stale[0],
        )
    atomic_write_text(root / MANIFEST, dumps(manifest(options, tasks)))
    return result


def _render_all(
    root: Path,
    tasks: Sequence[SynthTask],
    options: SynthOptions,
    conditions: tuple[str, ...],
    executor: Executor | None,
) -> list[VideoSummary]:
    from longvil.bench.executors import ExecutorOptions, get_executor
    from longvil.progress import progress_bar

    if executor is None:
        executor = get_executor("local", ExecutorOptions(jobs=options.jobs))
    jobs: list[RenderJob] = [
        (str(root), t, options.seed, i, conditions, options.size, options.fps, options.photometric)
        for i, t in enumerate(tasks)
    ]
    bar = progress_bar(
        total=len(jobs) * len(conditions),
        desc="rendering",
        unit="video",
        enabled=options.progress,
    )
    out: list[VideoSummary] = []

    def on_done(done: list[VideoSummary]) -> None:
        out.extend(done)
        bar.update(len(done))

    try:
        executor.render(jobs, on_done)
    finally:
        bar.close()
    return out


def manifest(options: SynthOptions, tasks: Sequence[SynthTask]) -> dict[str, Any]:
    """How the benchmark was made (no paths, no times: reproducible bytes)."""
    return {
        "generator": "longvil synth",
        "version": __version__,
        "seed": options.seed,
        "tasks": options.tasks,
        "levels": list(options.levels),
        "max_actions": options.max_actions,
        "rendered": list(options.conditions) if options.render else [],
        "size": list(options.size) if options.render else None,
        "fps": options.fps if options.render else None,
        # only when on: a benchmark made without it keeps its manifest's bytes
        **({"photometric": True} if options.photometric and options.render else {}),
        "distribution": distribution(tasks),
    }
