"""A metric (``longvil.metrics``): a :class:`longvil.bench.scorers.Scorer` — a column of every
table of the modes it names.  This one, ``LINES``, is how close the prediction's number of code
lines is to the ground truth's (1.0: as many), read from the prediction's ``Result.json``."""

from __future__ import annotations

from typing import Any

from longvil.bench import scorers
from longvil.bench.dataset import TaskSample
from longvil.jsonio import JsonInputError, read_json


def lines_ratio(task: TaskSample, ctx: Any) -> float | None:
    """``ctx``: the sample's :class:`longvil.bench.scorers.ScoreContext`."""
    if ctx.pred_path is None or not ctx.pred_path.is_file():
        return 0.0
    try:
        pred = read_json(ctx.pred_path)
    except (OSError, JsonInputError):
        return 0.0
    code = pred.get("code") if isinstance(pred, dict) else None
    blocks = [b for b in code if isinstance(b, str)] if isinstance(code, list) else []
    have = sum(len(b.splitlines()) for b in blocks)
    want = sum(len(b.splitlines()) for b in task.code)
    return min(have, want) / max(have, want) if max(have, want) else 1.0


SCORER = scorers.Scorer(
    label="LINES",
    modes=("strict", "official"),
    score=lines_ratio,
    help="predicted code lines / ground-truth code lines (the smaller over the larger)",
    order=90,
)
