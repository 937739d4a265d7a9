"""longvil — long-horizon visual imitation learning (LongVIL) and its benchmark (LongVILBench).

A human demonstration video goes in, a program in the six-function robot language comes out,
and LongVILBench's metrics say how good it was.  The entry points (docs/api.md has a session):

    imitate(video, objects | task=SAMPLE.json, out)   video -> robot program + report.html
    evaluate(data, pred, mode="strict")              EMA / FSA / SMS of predictions
    load_benchmark(root)                             the samples of a LongVILBench tree
    synthesize(out, tasks, seed)                     a synthetic LongVILBench, rendered
    execute(task, program, video=None)               the program on a simulated Panda arm
    report(pred, data=None, out=None)                the HTML report of a run or benchmark
    sample_benchmark()                               the real LongVILBench sample shipped here

They are imported when first used, so ``import longvil`` is cheap and needs no extras.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from longvil.version import __version__

if TYPE_CHECKING:
    from longvil.api import (
        Imitation,
        evaluate,
        execute,
        imitate,
        load_benchmark,
        report,
        sample_benchmark,
        synthesize,
    )

__all__ = [
    "Imitation",
    "__version__",
    "evaluate",
    "execute",
    "imitate",
    "load_benchmark",
    "report",
    "sample_benchmark",
    "synthesize",
]

_LAZY = frozenset(__all__) - {"__version__"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module("longvil.api"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'longvil' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | _LAZY)
