"""The ``local`` executor (the default): this process for ``--jobs 1``, else a process pool.

``bench run`` workers publish their own samples (staging folder, one rename) and live and die
with the run (:mod:`longvil.bench.pool`); ``synth`` renders in ``spawn``-ed processes.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from longvil.bench.dataset import BenchSample
from longvil.bench.executors import ExecutorOptions
from longvil.bench.pool import children, stop_workers, worker_init
from longvil.bench.runner import run_sample
from longvil.bench.sample_types import SampleFn, SampleOutcome
from longvil.bench.synth.generate import render_job
from longvil.bench.synth.jobs import RenderJob, VideoSummary


class LocalExecutor:
    name = "local"

    def __init__(self, options: ExecutorOptions | None = None) -> None:
        self.jobs = max(1, (options or ExecutorOptions()).jobs)

    def run_samples(
        self,
        fn: SampleFn,
        todo: Sequence[BenchSample],
        pred_root: Path,
        record: Callable[[SampleOutcome], None],
    ) -> None:
        if self.jobs <= 1 or len(todo) <= 1:
            for s in todo:
                record(run_sample(fn, s, pred_root))
        else:
            _run_pool(fn, todo, pred_root, self.jobs, record)

    def render(
        self, jobs: Sequence[RenderJob], on_done: Callable[[list[VideoSummary]], None]
    ) -> None:
        if self.jobs == 1:
            for job in jobs:
                on_done(render_job(job))
            return
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=self.jobs, mp_context=ctx) as pool:
            for done in pool.map(render_job, jobs):
                on_done(done)


def _run_pool(
    fn: SampleFn,
    todo: Sequence[BenchSample],
    pred_root: Path,
    jobs: int,
    record: Callable[[SampleOutcome], None],
) -> None:
    """Run ``todo`` on ``jobs`` worker processes; on any exception (Ctrl-C, SIGTERM, a full
    disk) cancel what is queued and stop the workers before it propagates."""
    before = children()
    pool = ProcessPoolExecutor(
        max_workers=min(jobs, len(todo)), initializer=worker_init, initargs=(os.getpid(),)
    )
    futures: list[Future[SampleOutcome]] = []
    try:
        for s in todo:
            futures.append(pool.submit(run_sample, fn, s, pred_root))
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                record(fut.result())
    except BaseException:
        release_leaked_locks(futures)
        pool.shutdown(wait=False, cancel_futures=True)
        stop_workers(children() - before)
        raise
    pool.shutdown(wait=True)


def release_leaked_locks(futures: Sequence[Future[Any]]) -> None:
    """Release the futures' condition locks this thread still holds.

    Ctrl-C and SIGTERM raise from the signal handler at any bytecode of the main thread — also
    inside ``concurrent.futures.wait()`` while it takes the futures' condition locks one by one
    (``_AcquireFutures.__enter__``, no ``finally``).  Such a lock stays held by the main thread;
    the pool's manager thread, failing those futures once the workers are stopped, then blocks on
    it for good, and the interpreter's exit, which joins that thread, never ends.  Outside
    ``wait()`` this thread holds none of them, so every one it holds is a leaked one."""
    for fut in futures:
        cond: Any = fut._condition
        with contextlib.suppress(RuntimeError, AttributeError):
            while cond._is_owned():
                cond.release()
