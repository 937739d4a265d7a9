"""What a benchmark run's executor runs and reports: the sample function and its outcome.

They sit below the runner and the executors (:mod:`longvil.bench.executors`), which both name
them, so neither imports the other for its types.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from longvil.bench.dataset import BenchSample


@dataclass
class SampleOutcome:
    """What one sample's run reports back to the runner."""

    key: str
    ok: bool
    calls: int = 0
    cost_usd: float = 0.0
    seconds: float = 0.0
    error: str = ""
    #: of a failure: ``input`` (a LongvilError) or ``internal``; ``lost``: the sample's remote
    #: worker was lost (after the executor's retries) — nothing is recorded, the sample stays
    #: to do and the same command runs it again
    kind: str = ""


#: ``run_one(sample, staging_dir) -> (calls, cost_usd)``: writes the sample's files (at least
#: ``Result.json``) into ``staging_dir``; raises on failure.  Must be picklable for ``jobs > 1``.
SampleFn = Callable[[BenchSample, Path], tuple[int, float]]


__all__ = ["SampleFn", "SampleOutcome"]
