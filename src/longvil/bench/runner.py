"""``longvil bench run``: one method run per (sample, condition), parallel, resumable, crash-safe.

Every sample is produced in a private staging folder ``PRED/.staging/<key>/`` and moved into place
(``PRED/<key>/``) with one ``rename`` once all its files are written, so a folder under ``PRED`` is
either complete or absent.  A killed run leaves at most staging folders, which the next run
removes; finished samples (``Result.json``, or ``failure.json`` for a recorded failure) are skipped,
so a restarted run ends exactly as an uninterrupted one.  A failing sample records its error in
``PRED/<key>/failure.json`` and the others go on.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import platform
import shutil
import subprocess
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from longvil import __version__
from longvil.bench.dataset import BenchSample
from longvil.errors import LongvilError
from longvil.io_utils import atomic_write_json

log = logging.getLogger(__name__)

STAGING = ".staging"
FAILURE_FILE = "failure.json"
RESULT_FILE = "Result.json"
RUN_FILE = "run.json"


@dataclass
class SampleOutcome:
    """What one sample's run reports back to the runner."""

    key: str
    ok: bool
    calls: int = 0
    cost_usd: float = 0.0
    seconds: float = 0.0
    error: str = ""


#: ``run_one(sample, staging_dir) -> (calls, cost_usd)``: writes the sample's files (at least
#: ``Result.json``) into ``staging_dir``; raises on failure.  Must be picklable for ``jobs > 1``.
SampleFn = Callable[[BenchSample, Path], tuple[int, float]]


def sample_state(pred_root: Path, key: str) -> str:
    """``done``, ``failed`` or ``todo``."""
    folder = pred_root / key
    if (folder / RESULT_FILE).is_file():
        return "done"
    if (folder / FAILURE_FILE).is_file():
        return "failed"
    return "todo"


def _run_one(fn: SampleFn, sample: BenchSample, pred_root: Path) -> SampleOutcome:
    """Run one sample in its staging folder and publish it with a single rename."""
    key = sample.key
    staging = pred_root / STAGING / key
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir(parents=True)
    t0 = time.perf_counter()
    calls, cost, error = 0, 0.0, ""
    try:
        calls, cost = fn(sample, staging)
        if not (staging / RESULT_FILE).is_file():
            raise LongvilError(f"the method wrote no {RESULT_FILE}")
    except Exception as exc:  # one sample's failure must not stop the benchmark
        error = str(exc) if isinstance(exc, LongvilError) else f"{type(exc).__name__}: {exc}"
        for p in staging.iterdir():
            if p.name == RESULT_FILE:
                p.unlink()
        atomic_write_json(
            staging / FAILURE_FILE,
            {
                "key": key,
                "error": error,
                "kind": "input" if isinstance(exc, LongvilError) else "internal",
                "traceback": "" if isinstance(exc, LongvilError) else traceback.format_exc(),
            },
        )
    seconds = time.perf_counter() - t0
    target = pred_root / key
    if target.exists():
        shutil.rmtree(target)
    os.replace(staging, target)
    return SampleOutcome(key, not error, calls, cost, seconds, error)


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


def _versions() -> dict[str, str]:
    out = {"longvil": __version__, "python": platform.python_version()}
    for pkg in ("numpy", "opencv-contrib-python", "mediapipe", "openai", "pybullet", "pydantic"):
        with contextlib.suppress(metadata.PackageNotFoundError):
            out[pkg] = metadata.version(pkg)
    return out


def git_revision() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        return out + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def write_run_record(pred_root: Path, config: dict[str, Any], summary: RunSummary | None) -> None:
    record: dict[str, Any] = {
        "config": config,
        "versions": _versions(),
        "git_revision": git_revision(),
        "command": [Path(sys.argv[0]).name, *sys.argv[1:]],
    }
    if summary is not None:
        record["summary"] = {
            "samples": summary.total,
            "skipped_as_finished": summary.skipped,
            "done": summary.done,
            "failed": summary.failed,
            "calls": summary.calls,
            "cost_usd": round(summary.cost_usd, 6),
            "seconds": round(summary.seconds, 3),
        }
    atomic_write_json(pred_root / RUN_FILE, record)


def run_benchmark(
    samples: Sequence[BenchSample],
    pred_root: str | Path,
    fn: SampleFn,
    jobs: int = 1,
    retry_failed: bool = False,
    progress: bool = True,
    config: dict[str, Any] | None = None,
) -> RunSummary:
    """Run ``fn`` over every sample not yet finished under ``pred_root``."""
    from longvil.progress import progress_bar

    pred_root = Path(pred_root)
    pred_root.mkdir(parents=True, exist_ok=True)
    staging = pred_root / STAGING
    if staging.exists():
        shutil.rmtree(staging)  # leftovers of a killed run; never visible as results
    config = config or {}
    write_run_record(pred_root, config, None)
    todo: list[BenchSample] = []
    skipped = 0
    for s in samples:
        state = sample_state(pred_root, s.key)
        if state == "done" or (state == "failed" and not retry_failed):
            skipped += 1
        else:
            todo.append(s)
    summary = RunSummary(len(samples), skipped, 0, 0, 0, 0.0, 0.0)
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

    try:
        if jobs <= 1 or len(todo) <= 1:
            for s in todo:
                record(_run_one(fn, s, pred_root))
        else:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                pending: set[Future[SampleOutcome]] = {
                    pool.submit(_run_one, fn, s, pred_root) for s in todo
                }
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        record(fut.result())
    finally:
        bar.close()
        if staging.is_dir() and not any(staging.iterdir()):
            staging.rmdir()
        summary.seconds = time.perf_counter() - t0
        write_run_record(pred_root, config, summary)
    return summary


def failures(pred_root: Path) -> list[dict[str, Any]]:
    out = []
    for f in sorted(pred_root.glob(f"*/{FAILURE_FILE}")):
        try:
            out.append(json.loads(f.read_text(encoding="utf-8")))
        except (OSError, json.JSONDecodeError):
            out.append({"key": f.parent.name, "error": "unreadable failure record"})
    return out
