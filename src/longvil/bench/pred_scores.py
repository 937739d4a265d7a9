"""``PRED/scores.json``: the strict scores of every finished sample in a prediction folder.

``bench run`` may fill one ``PRED`` in parts (``--levels 1``, then ``--levels 2``; two machines
one after the other), so the scores it writes at the end cover every sample of the benchmark
that has a finished folder in ``PRED`` — whichever invocation finished it — not only the samples
of the last invocation.  When no finished sample has a ``Result.json`` (every video failed), there
is nothing to score: :class:`AllFailed` carries the failures' summary instead.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from longvil.bench.dataset import BenchSample, load_benchmark
from longvil.bench.metrics import Evaluation, evaluate
from longvil.bench.runner import FAILURE_FILE, failures, sample_state
from longvil.errors import LongvilError
from longvil.io_utils import atomic_write_json, output_error

SCORES_FILE = "scores.json"


class AllFailed(LongvilError):
    """Every finished sample in ``PRED`` is a recorded failure."""

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code


def finished_samples(data_root: Path, pred_root: Path) -> list[BenchSample]:
    """Every sample of the benchmark (all levels and conditions) finished in ``pred_root``."""
    return [s for s in load_benchmark(data_root) if sample_state(pred_root, s.key) != "todo"]


def _generic(record: dict[str, object]) -> str:
    """A failure's first line with its sample's id written ``<id>``, so that one cause met by
    many samples (a bad key, a path pattern) is counted once."""
    error = (str(record.get("error", "")).strip() or "?").splitlines()[0][:300]
    key = str(record.get("key", ""))
    sid = key.rsplit("_", 1)[0] if key.endswith(("_clean", "_complex")) else key
    return error.replace(sid, "<id>") if sid else error


def failures_summary(pred_root: Path, limit: int = 3) -> tuple[str, bool]:
    """``'5 × <error>; 1 × <error>'`` over ``PRED/*/failure.json``, and whether every
    failure is the input's (a :class:`LongvilError`) rather than ours."""
    records = failures(pred_root)
    errors = Counter(_generic(r) for r in records)
    parts = [f"{n} × {e}" for e, n in errors.most_common(limit)]
    if len(errors) > limit:
        parts.append(f"{len(errors) - limit} other error(s)")
    return "; ".join(parts), all(r.get("kind") == "input" for r in records)


def score_finished(data_root: Path, pred_root: Path, name: str) -> Evaluation:
    """Score every finished sample in ``pred_root`` and write ``PRED/scores.json``."""
    samples = finished_samples(data_root, pred_root)
    if samples and all(sample_state(pred_root, s.key) == "failed" for s in samples):
        summary, input_only = failures_summary(pred_root)
        raise AllFailed(
            f"every video failed ({len(samples)}), nothing to score: {summary} "
            f"(details in {pred_root}/<id>_<condition>/{FAILURE_FILE})",
            2 if input_only else 1,
        )
    ev = evaluate(samples, pred_root, "strict", name)
    try:
        atomic_write_json(pred_root / SCORES_FILE, ev.to_json())
    except OSError as exc:
        raise output_error(pred_root / SCORES_FILE, exc) from None
    return ev
