"""Scoring one ``imitate`` output folder as a benchmark of one sample.

``longvil eval --data ROOT --pred OUT`` where ``OUT`` holds a ``Result.json`` itself (what
``imitate --out OUT`` writes) rather than ``PRED/<id>_<condition>/Result.json``: the sample is the
one the run's video names — ``trace.json``'s (or ``plan.json``'s) ``video``, a LongVILBench file
name ``<id>_<condition>.mp4`` — else the one the folder is named after.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from longvil.bench.dataset import BenchSample
from longvil.bench.metrics import RESULT_FILE, Evaluation, Mode, score_sample, summarize
from longvil.errors import DatasetError
from longvil.jsonio import JsonInputError, read_json

__all__ = ["evaluate_run", "is_run_folder", "run_names", "sample_of_run"]


def is_run_folder(pred: Path) -> bool:
    """Whether ``pred`` is one run's output (a ``Result.json`` of its own), not a ``bench run``."""
    return (Path(pred) / RESULT_FILE).is_file()


def run_names(run_dir: Path) -> list[str]:
    """The names the run may be known by, surest first: its video's file name (from
    ``trace.json``, then ``plan.json``), then the folder's name."""
    names: list[str] = []
    for record in ("trace.json", "plan.json"):
        path = run_dir / record
        if not path.is_file():
            continue
        try:
            data = read_json(path)
        except (JsonInputError, OSError):
            continue
        video = data.get("video") if isinstance(data, dict) else None
        if isinstance(video, str) and video.strip():
            names.append(Path(video.strip()).stem)
    names.append(Path(run_dir).resolve().name)
    return list(dict.fromkeys(names))


def sample_of_run(samples: Sequence[BenchSample], run_dir: Path) -> BenchSample:
    """The sample ``run_dir`` predicts (see the module's docstring); a
    :class:`~longvil.errors.DatasetError` naming what was looked for when none matches."""
    by_key = {s.key: s for s in samples}
    by_id: dict[str, list[BenchSample]] = {}
    for s in samples:
        by_id.setdefault(s.id, []).append(s)
    names = run_names(run_dir)
    for name in names:
        if name in by_key:
            return by_key[name]
        if name in by_id:  # ``<id>.mp4``: the clean video, or the task's only one
            options = by_id[name]
            clean = [s for s in options if s.condition == "clean"]
            return (clean or options)[0]
    raise DatasetError(
        run_dir,
        f"this run folder's video ({', '.join(names)}) names no sample of the benchmark "
        "(expected a video <id>_<condition>.mp4, or a folder named <id>_<condition>)",
    )


def evaluate_run(
    samples: Sequence[BenchSample], run_dir: str | Path, mode: Mode, name: str | None = None
) -> Evaluation:
    """Score the one sample an ``imitate`` output folder predicts."""
    run_dir = Path(run_dir)
    sample = sample_of_run(samples, run_dir)
    scores = [score_sample(sample, run_dir / RESULT_FILE, mode)]
    counts = {scores[0].status: 1}
    return Evaluation(mode, name or run_dir.name, run_dir, scores, summarize(scores, mode), counts)
