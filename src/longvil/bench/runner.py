"""``longvil bench run``: one method run per (sample, condition), parallel, resumable, crash-safe.

Every sample is produced in a private staging folder ``PRED/.staging/<key>/`` and moved into place
(``PRED/<key>/``) with one ``rename`` once all its files are written, so a folder under ``PRED`` is
either complete or absent.  A killed run leaves at most staging folders, which the next run
removes; finished samples (``Result.json``, or ``failure.json`` for a recorded failure) are skipped,
so a restarted run ends exactly as an uninterrupted one.  A failing sample records its error in
``PRED/<key>/failure.json`` and the others go on.

One run owns ``PRED`` at a time (:mod:`longvil.bench.lock`); Ctrl-C or ``SIGTERM`` cancels what is
queued, stops the workers (:mod:`longvil.bench.pool`), removes the staging folders and keeps what
finished; so does a full disk, which is never recorded as a sample's failure.  Every path the
runner writes, moves or deletes is checked to lie directly inside ``PRED``.  Each invocation is
appended to ``PRED/run.json`` (:mod:`longvil.bench.run_record`).

A sample function may also have work left in a finished folder (``bench run --execute`` resumed
on samples run without it): ``fn.unfinished(folder)`` says so and ``fn.finish(sample, dir)``
completes a copy of the folder, published by rename like the rest.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from longvil.bench.dataset import BenchSample
from longvil.bench.lock import LOCK_FILE, PredLock
from longvil.bench.pool import bounded_stop
from longvil.bench.run_record import (
    RUN_FILE,
    Invocation,
    RunCounts,
    new_invocation,
    read_run_record,
)
from longvil.bench.run_record import write_run_record as _write_record
from longvil.bench.sample_types import SampleFn, SampleOutcome
from longvil.errors import LongvilError
from longvil.io_utils import (
    OutputError,
    atomic_write_json,
    child_path,
    ensure_writable_dir,
    is_disk_full,
    output_error,
)
from longvil.jsonio import read_json
from longvil.redact import redact_json, redact_text

if TYPE_CHECKING:
    from longvil.bench.executors import Executor

log = logging.getLogger(__name__)

STAGING = ".staging"
FAILURE_FILE = "failure.json"
RESULT_FILE = "Result.json"
__all__ = ["FAILURE_FILE", "RESULT_FILE", "RUN_FILE", "STAGING", "run_benchmark", "run_sample"]


def _unfinished(fn: SampleFn, folder: Path) -> bool:
    """Whether ``fn`` has work left in a finished folder (``bench run --execute`` on a sample
    that has its ``Result.json`` but no ``execution.json``): ``fn.unfinished(folder)``, when
    ``fn`` has it; such a folder is completed by ``fn.finish(sample, staging_copy)``."""
    check = getattr(fn, "unfinished", None)
    return bool(check is not None and check(folder))


def sample_state(pred_root: Path, key: str) -> str:
    """``done``, ``failed`` or ``todo``."""
    folder = pred_root / key
    if (folder / RESULT_FILE).is_file():
        return "done"
    if (folder / FAILURE_FILE).is_file():
        return "failed"
    return "todo"


def published_folder(staging_dir: Path) -> Path:
    """Where the staging folder ``PRED/.staging/<key>`` is published: ``PRED/<key>``."""
    staging_dir = Path(staging_dir)
    if staging_dir.parent.name != STAGING:
        return staging_dir
    return staging_dir.parent.parent / staging_dir.name


def disk_full_error(pred_root: Path, key: str, exc: OSError) -> OutputError:
    return OutputError(f"{pred_root}: {exc.strerror or exc} (while writing {key})", 1)


def staging_error(
    exc: OSError, staging: Path, pred_root: Path, key: str, where: Path
) -> OutputError:
    """The error to raise for ``exc`` while filling or publishing ``key``'s staging folder, which
    is removed: a full disk is the run's (:func:`disk_full_error`), anything else names ``where``."""
    shutil.rmtree(staging, ignore_errors=True)
    return disk_full_error(pred_root, key, exc) if is_disk_full(exc) else output_error(where, exc)


def publish_staged(staging: Path, target: Path) -> None:
    """Replace ``target`` by ``staging`` without a moment where half of either is visible: an
    earlier folder (a recorded failure being retried) is first renamed aside, then removed."""
    old = staging.with_name(staging.name + ".old")
    if target.exists() or target.is_symlink():
        os.replace(target, old)
    os.replace(staging, target)
    if old.exists():
        shutil.rmtree(old, ignore_errors=True)


def _link_or_copy(src: str, dst: str) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _finish_one(fn: SampleFn, sample: BenchSample, pred_root: Path) -> SampleOutcome:
    """Complete a finished sample (:func:`_unfinished`) in a copy of its folder, published with
    one rename; when that fails the folder stays as it was (the failure is this invocation's
    outcome, and the next run tries again)."""
    key = sample.key
    target = child_path(pred_root, key)
    staging = child_path(pred_root / STAGING, key)
    t0 = time.perf_counter()
    try:
        if staging.exists():
            shutil.rmtree(staging)
        staging.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(target, staging, copy_function=_link_or_copy)
    except OSError as exc:
        raise staging_error(exc, staging, pred_root, key, staging) from None
    try:
        fn.finish(sample, staging)  # type: ignore[attr-defined]
    except OSError as exc:
        shutil.rmtree(staging, ignore_errors=True)
        if is_disk_full(exc):
            raise disk_full_error(pred_root, key, exc) from None
        error = redact_text(f"{type(exc).__name__}: {exc}")
        return SampleOutcome(key, False, 0, 0.0, time.perf_counter() - t0, error, "internal")
    except Exception as exc:  # one sample's failure must not stop the benchmark
        shutil.rmtree(staging, ignore_errors=True)
        error = str(exc) if isinstance(exc, LongvilError) else f"{type(exc).__name__}: {exc}"
        kind = "input" if isinstance(exc, LongvilError) else "internal"
        return SampleOutcome(key, False, 0, 0.0, time.perf_counter() - t0, redact_text(error), kind)
    try:
        publish_staged(staging, target)
    except OSError as exc:
        shutil.rmtree(staging, ignore_errors=True)
        raise output_error(target, exc) from None
    return SampleOutcome(key, True, 0, 0.0, time.perf_counter() - t0)


def _run_one(fn: SampleFn, sample: BenchSample, pred_root: Path) -> SampleOutcome:
    """Run one sample in its staging folder and publish it with a single rename."""
    key = sample.key
    target = child_path(pred_root, key)
    staging = child_path(pred_root / STAGING, key)
    if sample_state(pred_root, key) == "done" and _unfinished(fn, target):
        return _finish_one(fn, sample, pred_root)
    try:
        if staging.exists():
            shutil.rmtree(staging)
        staging.mkdir(parents=True)
    except OSError as exc:
        raise (
            disk_full_error(pred_root, key, exc)
            if is_disk_full(exc)
            else output_error(staging, exc)
        ) from None
    t0 = time.perf_counter()
    calls, cost, error, kind = 0, 0.0, "", ""
    try:
        try:
            calls, cost = fn(sample, staging)
            if not (staging / RESULT_FILE).is_file():
                raise LongvilError(f"the method wrote no {RESULT_FILE}")
        except OSError as exc:
            if is_disk_full(exc):
                raise
            error, kind = f"{type(exc).__name__}: {exc}", "internal"
        except Exception as exc:  # one sample's failure must not stop the benchmark
            error = str(exc) if isinstance(exc, LongvilError) else f"{type(exc).__name__}: {exc}"
            kind = "input" if isinstance(exc, LongvilError) else "internal"
        if error:
            for p in staging.iterdir():
                if p.name == RESULT_FILE:
                    p.unlink()
            error = redact_text(error)
            atomic_write_json(
                staging / FAILURE_FILE,
                redact_json(
                    {
                        "key": key,
                        "error": error,
                        "kind": kind,
                        "traceback": "" if kind == "input" else traceback.format_exc(),
                    }
                ),
            )
        seconds = time.perf_counter() - t0
        publish_staged(staging, target)
    except OSError as exc:
        # A full disk is nobody's sample's fault: nothing is recorded, the sample stays to do.
        raise staging_error(exc, staging, pred_root, key, target) from None
    return SampleOutcome(key, not error, calls, cost, seconds, error, kind)


def run_sample(fn: SampleFn, sample: BenchSample, pred_root: str | Path) -> SampleOutcome:
    """Run one sample into ``pred_root`` the way :func:`run_benchmark` does (staging folder,
    one rename, ``failure.json`` on failure)."""
    return _run_one(fn, sample, Path(pred_root))


@dataclass
class RunSummary:
    total: int
    skipped: int
    done: int
    failed: int
    calls: int
    cost_usd: float
    seconds: float
    outcomes: list[SampleOutcome] = field(default_factory=list)
    ended: str = "completed"
    lost: int = 0  # samples whose remote worker was lost: not run, the same command goes on

    def counts(self) -> RunCounts:
        finished = self.skipped + self.done + self.failed
        return RunCounts(
            samples=self.total,
            skipped_as_finished=self.skipped,
            done=self.done,
            failed=self.failed,
            calls=self.calls,
            cost_usd=round(self.cost_usd, 6),
            seconds=round(self.seconds, 3),
            ended=self.ended,
            not_run=self.total - finished,
        )


def write_run_record(pred_root: Path, config: dict[str, Any], summary: RunSummary | None) -> None:
    """Append one invocation (with ``summary`` when it ended) to ``pred_root/run.json``."""
    inv = new_invocation(config)
    inv.summary = summary.counts() if summary is not None else None
    _append_invocation(pred_root, inv, replace_last=False)


def _append_invocation(pred_root: Path, inv: Invocation, replace_last: bool) -> None:
    record = read_run_record(pred_root)
    if replace_last and record.invocations:
        record.invocations[-1] = inv
    else:
        record.invocations.append(inv)
    _write_record(pred_root, record)


def _todo(
    samples: Sequence[BenchSample], pred_root: Path, retry_failed: bool, fn: SampleFn
) -> tuple[list[BenchSample], int]:
    todo: list[BenchSample] = []
    skipped = 0
    for s in samples:
        child_path(pred_root, s.key)  # refuse before any work, not half-way
        state = sample_state(pred_root, s.key)
        if state == "done" and _unfinished(fn, pred_root / s.key):
            todo.append(s)
        elif state == "done" or (state == "failed" and not retry_failed):
            skipped += 1
        else:
            todo.append(s)
    return todo, skipped


def run_benchmark(
    samples: Sequence[BenchSample],
    pred_root: str | Path,
    fn: SampleFn,
    jobs: int = 1,
    retry_failed: bool = False,
    progress: bool = True,
    config: dict[str, Any] | None = None,
    executor: Executor | None = None,
) -> RunSummary:
    """Run ``fn`` over every sample not yet finished under ``pred_root``, on ``executor``
    (default: the local one with ``jobs`` processes; :mod:`longvil.bench.executors`).

    Raises :class:`~longvil.bench.lock.LockedError` when another run owns ``pred_root``,
    :class:`~longvil.io_utils.OutputError` when it cannot be written (before any work) or the
    disk fills up (what finished is kept), ``KeyboardInterrupt`` on Ctrl-C and
    :class:`~longvil.bench.pool.Terminated` on ``SIGTERM`` (queued samples cancelled, workers
    stopped, staging removed).
    """
    pred_root = ensure_writable_dir(Path(pred_root))

    live: dict[str, Any] = {}  # the run's invocation and summary, for a forced stop

    def cleanup() -> None:  # only if the orderly stop hangs: what a kill would leave behind
        shutil.rmtree(pred_root / STAGING, ignore_errors=True)
        inv, summ = live.get("invocation"), live.get("summary")
        if isinstance(inv, Invocation) and isinstance(summ, RunSummary):
            summ.ended = "interrupted"
            inv.summary = summ.counts()
            _append_invocation(pred_root, inv, replace_last=True)
        (pred_root / LOCK_FILE).unlink(missing_ok=True)

    if executor is None:
        from longvil.bench.executors import ExecutorOptions, get_executor

        executor = get_executor("local", ExecutorOptions(jobs=jobs))
    with PredLock(pred_root), bounded_stop(cleanup):
        return _run_locked(
            samples, pred_root, fn, executor, retry_failed, progress, config or {}, live
        )


def _run_locked(
    samples: Sequence[BenchSample],
    pred_root: Path,
    fn: SampleFn,
    executor: Executor,
    retry_failed: bool,
    progress: bool,
    config: dict[str, Any],
    live: dict[str, Any] | None = None,
) -> RunSummary:
    from longvil.progress import progress_bar

    staging = pred_root / STAGING
    if staging.exists():
        shutil.rmtree(staging)  # leftovers of a killed run; never visible as results
    todo, skipped = _todo(samples, pred_root, retry_failed, fn)
    invocation = new_invocation(config)
    try:
        _append_invocation(pred_root, invocation, replace_last=False)
    except OSError as exc:
        raise output_error(pred_root / RUN_FILE, exc) from None
    summary = RunSummary(len(samples), skipped, 0, 0, 0, 0.0, 0.0)
    if live is not None:
        live.update(invocation=invocation, summary=summary)
    t0 = time.perf_counter()
    bar = progress_bar(
        total=len(samples),
        initial=skipped,
        desc="bench run",
        unit="video",
        enabled=progress,
        dynamic_ncols=True,
    )

    def record(o: SampleOutcome) -> None:
        if o.kind == "lost":
            summary.lost += 1
            summary.ended = "incomplete"
            log.warning("%s not run: %s (the same command runs it again)", o.key, o.error)
            return
        summary.outcomes.append(o)
        summary.calls += o.calls
        summary.cost_usd += o.cost_usd
        if o.ok:
            summary.done += 1
        else:
            summary.failed += 1
            log.warning("%s failed: %s", o.key, o.error)
        bar.update(1)
        bar.set_postfix(failed=summary.failed, calls=summary.calls, cost=f"${summary.cost_usd:.3f}")

    stopped_by: BaseException | None = None
    try:
        executor.run_samples(fn, todo, pred_root, record)
    except BaseException as exc:
        stopped_by = exc
        summary.ended = "interrupted" if isinstance(exc, KeyboardInterrupt) else "stopped"
        shutil.rmtree(staging, ignore_errors=True)  # what was in flight is not kept
        if isinstance(exc, KeyboardInterrupt):
            finished = summary.skipped + summary.done + summary.failed
            log.warning(
                "stopped: %d finished sample(s) kept in %s, %d not run; the same command "
                "goes on from there",
                finished,
                pred_root,
                summary.total - finished,
            )
        if isinstance(exc, OutputError) and exc.exit_code == 1:
            finished = summary.skipped + summary.done + summary.failed
            raise OutputError(
                f"{exc}; stopped: {finished} finished sample(s) kept, "
                f"{summary.total - finished} not run",
                1,
            ) from None
        raise
    finally:
        bar.close()
        if staging.is_dir() and not any(staging.iterdir()):
            with contextlib.suppress(OSError):
                staging.rmdir()
        summary.seconds = time.perf_counter() - t0
        invocation.summary = summary.counts()
        try:
            _append_invocation(pred_root, invocation, replace_last=True)
        except OSError as exc:
            if stopped_by is None:
                raise output_error(pred_root / RUN_FILE, exc) from None
            log.warning("%s not updated: %s", pred_root / RUN_FILE, exc.strerror or exc)
    return summary


def failures(pred_root: Path) -> list[dict[str, Any]]:
    """Every ``PRED/*/failure.json`` (an unreadable one as such, never an exception)."""
    out: list[dict[str, Any]] = []
    for f in sorted(pred_root.glob(f"*/{FAILURE_FILE}")):
        try:
            record = read_json(f)
        except (OSError, ValueError):
            record = None
        if not isinstance(record, dict):
            record = {"key": f.parent.name, "error": "unreadable failure record"}
        out.append(record)
    return out
