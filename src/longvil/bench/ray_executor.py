"""The ``ray`` executor: ``bench run`` samples and ``synth`` renders as Ray tasks.

The driver (the machine where ``longvil`` runs) keeps every guarantee of the local runner: it
submits at most ``--max-inflight`` tasks at a time (a limit across the whole cluster, for a
rate-limited API), publishes each sample's returned files with the same staging folder and one
rename (:func:`~longvil.bench.runner.publish_staged`), seeds its request cache with the entries
the worker used, and on Ctrl-C cancels what is in flight.  A task whose worker or node dies is
retried by Ray (``max_retries``); one lost for good is left to do (no ``failure.json``: it is
nobody's sample's fault) and the same command runs it again.  Workers need no shared filesystem
(:mod:`longvil.bench.ray_tasks`).  Ray is imported only here, when the executor is made.
"""

from __future__ import annotations

import contextlib
import logging
import shutil
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from longvil.bench.dataset import BenchSample
from longvil.bench.executors import ExecutorOptions
from longvil.bench.ray_tasks import (
    RenderReply,
    SampleReply,
    VideoInput,
    driver_paths,
    input_path,
    map_paths,
    map_value,
    render_task,
    run_sample_task,
)
from longvil.bench.runner import (
    STAGING,
    publish_staged,
    staging_error,
)
from longvil.bench.sample_types import SampleFn, SampleOutcome
from longvil.bench.synth.jobs import RenderJob, VideoSummary
from longvil.errors import ConfigError, LongvilError
from longvil.extras import require
from longvil.io_utils import atomic_write_bytes, child_path

log = logging.getLogger(__name__)

#: Ray's retries of a task whose worker process or node died (not of a failing sample).
MAX_RETRIES = 3
#: Seconds one ``ray.wait`` blocks, so that Ctrl-C is seen promptly.
POLL_S = 0.5


class RayLostError(LongvilError):
    """Work Ray gave up on (its workers or nodes died): the environment's fault, exit 1."""

    exit_code = 1


class RayExecutor:
    name = "ray"

    def __init__(self, options: ExecutorOptions | None = None) -> None:
        require("--executor ray", "ray")
        self.options = options or ExecutorOptions()
        if not self.options.cpus_per_task > 0:
            raise ConfigError("--ray-cpus-per-task must be positive")
        if self.options.gpus_per_task < 0:
            raise ConfigError("--ray-gpus-per-task must not be negative")

    # -- the cluster --------------------------------------------------------------------------

    def _ray(self) -> Any:
        import ray

        if not ray.is_initialized():
            address = self.options.ray_address
            kwargs: dict[str, Any] = {"log_to_driver": False, "logging_level": logging.WARNING}
            if address is None:
                kwargs["include_dashboard"] = False
            try:
                ray.init(address=address, **kwargs)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                where = address or "a local instance"
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                raise ConfigError(
                    f"--executor ray: cannot start or join {where}: {first}"
                ) from None
        return ray

    def _window(self, ray: Any) -> int:
        if self.options.max_inflight is not None:
            return self.options.max_inflight
        cpus = float(ray.cluster_resources().get("CPU", 1.0))
        return max(1, int(cpus // self.options.cpus_per_task)) * 2

    def _remote(self, ray: Any, fn: Callable[..., Any]) -> Any:
        return ray.remote(fn).options(
            num_cpus=self.options.cpus_per_task,
            num_gpus=self.options.gpus_per_task,
            max_retries=MAX_RETRIES,
            retry_exceptions=False,
        )

    def _drain(
        self,
        ray: Any,
        items: Sequence[Any],
        submit: Callable[[Any], Any],
        done: Callable[[Any, Any], Any | None],
        lost: Callable[[Any, BaseException], None],
    ) -> None:
        """Keep at most the window in flight; ``done(item, reply)`` may return an item to submit
        again (first in line); ``lost(item, error)`` for a task Ray gave up on."""
        queue = deque(items)
        window = self._window(ray)
        inflight: dict[Any, Any] = {}
        try:
            while queue or inflight:
                while queue and len(inflight) < window:
                    item = queue.popleft()
                    inflight[submit(item)] = item
                ready, _ = ray.wait(list(inflight), num_returns=1, timeout=POLL_S)
                for ref in ready:
                    item = inflight.pop(ref)
                    try:
                        reply = ray.get(ref)
                    except ray.exceptions.RayError as exc:
                        lost(item, exc)
                        continue
                    again = done(item, reply)
                    if again is not None:
                        queue.appendleft(again)
        except BaseException:
            for ref in inflight:
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)
            raise

    # -- bench run ----------------------------------------------------------------------------

    def run_samples(
        self,
        fn: SampleFn,
        todo: Sequence[BenchSample],
        pred_root: Path,
        record: Callable[[SampleOutcome], None],
    ) -> None:
        ray = self._ray()
        remote = self._remote(ray, run_sample_task)
        fn_ref = ray.put(fn)
        cache_dir = str(self.options.cache_dir) if self.options.cache_dir is not None else None
        mode = {"bytes": self.options.data == "bytes"}

        def submit(s: BenchSample) -> Any:
            assert s.video is not None  # the runner runs samples with a video only
            video = VideoInput.of(Path(s.video), with_bytes=mode["bytes"])
            return remote.remote(fn_ref, s, video, cache_dir)

        def done(s: BenchSample, reply: SampleReply) -> BenchSample | None:
            if reply.need_bytes:
                if self.options.data == "path":
                    record(_lost(s, "--ray-data path: the worker does not see the video"))
                    return None
                if not mode["bytes"]:
                    log.info("a worker does not see %s: sending videos as bytes", s.video)
                mode["bytes"] = True
                return s
            record(self._publish(s, reply, pred_root))
            return None

        def lost(s: BenchSample, exc: BaseException) -> None:
            record(_lost(s, f"its Ray task was lost: {_first_line(exc)}"))

        self._drain(ray, list(todo), submit, done, lost)

    def _publish(self, s: BenchSample, reply: SampleReply, pred_root: Path) -> SampleOutcome:
        """Write the worker's files into ``PRED/.staging/<key>`` and publish with one rename."""
        assert reply.outcome is not None
        key = s.key
        mapping = driver_paths(
            [(reply.local_video, str(s.video)), (reply.scratch_pred, str(pred_root))]
        )
        target = child_path(pred_root, key)
        staging = child_path(pred_root / STAGING, key)
        try:
            if staging.exists():
                shutil.rmtree(staging)
            for rel, data in reply.files.items():
                path = staging.joinpath(*_parts(rel))
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(map_paths(rel, data, mapping))
            staging.mkdir(parents=True, exist_ok=True)
            publish_staged(staging, target)
        except OSError as exc:
            raise staging_error(exc, staging, pred_root, key, target) from None
        if not reply.used_driver_cache:
            self._seed_cache(reply, mapping)
        return reply.outcome

    def _seed_cache(self, reply: SampleReply, mapping: list[tuple[bytes, bytes]]) -> None:
        if self.options.cache_dir is None or not reply.cache:
            return
        from longvil.vlm.cache import Cache

        cache = Cache(self.options.cache_dir)
        for namespace, key, value in reply.cache:
            cache.put(namespace, key, map_value(value, mapping))

    # -- synth --------------------------------------------------------------------------------

    def render(
        self, jobs: Sequence[RenderJob], on_done: Callable[[list[VideoSummary]], None]
    ) -> None:
        ray = self._ray()
        remote = self._remote(ray, render_task)
        failed: list[str] = []

        def done(job: RenderJob, reply: RenderReply) -> None:
            root = Path(job[0])
            for rel, data in reply.files.items():
                atomic_write_bytes(root.joinpath(*_parts(rel)), data)
            for v in reply.videos:
                v.path = str(root.joinpath(*_parts(v.path)))
            on_done(reply.videos)

        def lost(job: RenderJob, exc: BaseException) -> None:
            failed.append(f"{job[1].id}: {_first_line(exc)}")

        self._drain(ray, list(jobs), remote.remote, done, lost)
        if failed:
            raise RayLostError(
                f"{len(failed)} task(s) not rendered: their Ray tasks were lost "
                f"(e.g. {failed[0]}); run the same command again"
            )


def _parts(rel: str) -> list[str]:
    """The components of a relative path a worker returned; anything that could leave the
    folder it is written into is refused."""
    parts = rel.split("/")
    if not rel or rel.startswith("/") or any(p in ("", ".", "..") or "\\" in p for p in parts):
        raise ConfigError(f"a Ray worker returned a file outside its folder: {rel!r}")
    return parts


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


def _lost(s: BenchSample, why: str) -> SampleOutcome:
    return SampleOutcome(s.key, ok=False, error=why, kind="lost")


__all__ = ["MAX_RETRIES", "RayExecutor", "RayLostError", "input_path"]
