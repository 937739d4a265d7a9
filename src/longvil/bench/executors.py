"""Where the work of ``bench run`` and ``synth`` runs: the :class:`Executor` seam.

An executor takes the samples still to do (or the videos to render) and reports each one back as
it finishes; what is written to ``PRED`` (staging folder, one rename, ``failure.json``), the
progress bar and ``run.json`` stay with the caller.  Two are built in:

* ``local`` — this machine: in this process (``--jobs 1``) or a process pool
  (:mod:`longvil.bench.local_executor`; the default).
* ``ray`` — a Ray cluster (:mod:`longvil.bench.ray_executor`; ``pip install 'longvil[ray]'``).

Executors are a :class:`~longvil.registry.Registry` (group ``longvil.executors``): a package adds
its own with an entry point naming a factory ``(ExecutorOptions) -> Executor``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal, Protocol

from longvil.registry import Registry

if TYPE_CHECKING:
    from longvil.bench.dataset import BenchSample
    from longvil.bench.sample_types import SampleFn, SampleOutcome
    from longvil.bench.synth.jobs import RenderJob, VideoSummary

#: How a Ray worker gets a sample's video: ``auto`` (a path where the driver's file is visible
#: to it, the bytes otherwise), always the ``path``, always the ``bytes``.
DataMode = Literal["auto", "path", "bytes"]
DATA_MODES: tuple[DataMode, ...] = ("auto", "path", "bytes")


@dataclass(frozen=True)
class ExecutorOptions:
    """What ``--executor`` and its options ask for (each executor reads the fields it uses)."""

    jobs: int = 1
    ray_address: str | None = None  # None: start or join a local instance; "auto": the cluster's
    cpus_per_task: float = 1.0
    gpus_per_task: float = 0.0
    max_inflight: int | None = None  # tasks submitted at a time across the cluster
    data: DataMode = "auto"
    #: the driver's request cache, seeded with what remote workers used (``None``: no cache)
    cache_dir: Path | None = None


class Executor(Protocol):
    name: str

    def run_samples(
        self,
        fn: SampleFn,
        todo: Sequence[BenchSample],
        pred_root: Path,
        record: Callable[[SampleOutcome], None],
    ) -> None:
        """Run ``fn`` on every sample of ``todo``; each is published under ``pred_root`` (by
        :func:`~longvil.bench.runner.run_sample`'s rules) before ``record`` gets its outcome.
        On any exception (Ctrl-C, a full disk) stop what is in flight before it propagates."""
        ...

    def render(
        self, jobs: Sequence[RenderJob], on_done: Callable[[list[VideoSummary]], None]
    ) -> None:
        """Render every job's videos into its benchmark root; ``on_done`` after each job."""
        ...


ExecutorFactory = Callable[[ExecutorOptions], Executor]


def _check(name: str, entry: object) -> ExecutorFactory:
    if not callable(entry):
        from longvil.errors import ConfigError

        raise ConfigError(f"executor {name!r} is not a factory of executors: {entry!r}")
    return entry


EXECUTORS: Registry[ExecutorFactory] = Registry("executor", "longvil.executors", _check)
EXECUTORS.register("local", "longvil.bench.local_executor:LocalExecutor")
EXECUTORS.register("ray", "longvil.bench.ray_executor:RayExecutor")


def get_executor(name: str, options: ExecutorOptions | None = None) -> Executor:
    """The executor registered as ``name`` (an unknown one: a ConfigError listing the valid)."""
    return EXECUTORS.get(name)(options or ExecutorOptions())


__all__ = [
    "DATA_MODES",
    "EXECUTORS",
    "DataMode",
    "Executor",
    "ExecutorFactory",
    "ExecutorOptions",
    "get_executor",
]
