"""LongVILBench metrics: EMA, FSA, SMS in two modes.

``strict`` (default) — both programs are parsed and interpreted into atomic actions and run in the
strict symbolic world (:mod:`longvil.world.strict`).  EMA: the atomic action lists are equal.  SMS:
common prefix length / ground-truth length.  FSA: the final states match.  A prediction that fails to
parse or violates a precondition scores EMA 0, FSA 0, SMS on its valid prefix, status ``invalid``;
a missing one scores 0 with status ``missing``.  Every sample counts in every average.

``official`` — LongVILBench's ``evaluate.py`` to the digit (:mod:`longvil.world.official`); samples
upstream would drop are ``undefined_upstream`` and excluded from the averages, as upstream does;
missing predictions, which upstream never sees, are excluded too.  Both are counted.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from longvil.bench.dataset import BenchSample, TaskSample
from longvil.bench.outcomes import Reference as Reference
from longvil.bench.outcomes import StrictOutcome as StrictOutcome
from longvil.bench.scorers import ScoreContext, apply_scorer, scorers_for
from longvil.domain import Action
from longvil.errors import DatasetError, ProgramError
from longvil.predictions import RESULT_FILE as RESULT_FILE
from longvil.predictions import PredictionUnreadable as PredictionUnreadable
from longvil.predictions import prediction_blocks as prediction_blocks
from longvil.predictions import read_prediction as read_prediction
from longvil.program.compile import actions_of_text, parse_atomic_action
from longvil.program.dsl import join_blocks
from longvil.world.official import OfficialScore, UpstreamUndefined, score_official
from longvil.world.strict import StrictWorld, state_differences

log = logging.getLogger(__name__)

Mode = Literal["strict", "official"]
MODES: tuple[Mode, ...] = ("strict", "official")


@dataclass
class SampleScore:
    """One sample's scores: ``scores`` maps each registered metric of the mode
    (:mod:`longvil.bench.scorers`) to its value, ``None`` where it does not apply."""

    id: str
    condition: str
    level: int
    task_class: str
    scores: dict[str, float | None]
    status: str
    detail: str = ""
    horizon: int = 0  # atomic actions in the ground truth

    @property
    def EMA(self) -> float | None:
        return self.scores.get("EMA")

    @property
    def SMS(self) -> float | None:
        return self.scores.get("SMS")

    @property
    def FSA(self) -> float | None:
        return self.scores.get("FSA")

    @property
    def counted(self) -> bool:
        return self.EMA is not None

    def to_json(self) -> dict[str, Any]:
        # EMA, SMS, FSA first, in the order scores.json has always had; then the others
        core = {k: self.scores.get(k) for k in _SAMPLE_CORE}
        extra = {k: v for k, v in self.scores.items() if k not in _SAMPLE_CORE}
        return {
            "id": self.id,
            "condition": self.condition,
            "level": self.level,
            "class": self.task_class,
            **core,
            **extra,
            "status": self.status,
            "detail": self.detail,
            "horizon": self.horizon,
        }


_SAMPLE_CORE = ("EMA", "SMS", "FSA")


# --------------------------------------------------------------------------------------------
# Reading predictions


class AmbiguousPrediction(DatasetError):
    """A prediction folder holding more than one ``Result.json`` (several model sub-folders)."""


def find_prediction(pred_root: Path, sample: BenchSample, single_condition: bool) -> Path | None:
    """``PRED/<id>_<condition>/Result.json``; also the upstream ``PRED/<id>_<condition>/<model>/``
    layout, and ``PRED/<id>/Result.json`` for a task with a single condition.

    Raises :class:`AmbiguousPrediction` when the folder holds no ``Result.json`` of its own but
    several model sub-folders do: which one to score is the user's choice, not ours.
    """
    folder = pred_root / sample.key
    direct = folder / RESULT_FILE
    if direct.is_file():
        return direct
    if folder.is_dir():
        nested = sorted(folder.glob(f"*/{RESULT_FILE}"))
        if len(nested) == 1:
            return nested[0]
        if len(nested) > 1:
            models = ", ".join(p.parent.name for p in nested[:4])
            raise AmbiguousPrediction(
                folder,
                f"ambiguous: {len(nested)} predictions in model sub-folders ({models}); "
                "point --pred at one model's folders",
            )
    if single_condition:
        bare = pred_root / sample.id / RESULT_FILE
        if bare.is_file():
            return bare
    return None


# --------------------------------------------------------------------------------------------
# Strict mode


def task_world(task: TaskSample) -> StrictWorld:
    return StrictWorld(task.object_list, task.xy(), drawer_open=task.drawer_open)


def reference_of(task: TaskSample) -> Reference:
    if task.code:
        located, err = actions_of_text(join_blocks(task.code))
        actions = [la.action for la in located]
        if err is not None:
            return Reference(actions, None, f"ground-truth code: {err}")
    else:
        actions = []
        for text in task.action_sequences:
            try:
                actions.append(parse_atomic_action(text))
            except ProgramError as exc:
                return Reference(actions, None, f"ground-truth action_sequences: {exc}")
    world = task_world(task)
    try:
        world.run(actions)
    except ProgramError as exc:
        return Reference(actions, None, f"ground truth violates a precondition: {exc}")
    return Reference(actions, world.state())


def common_prefix(a: Sequence[Action], b: Sequence[Action]) -> int:
    n = 0
    for x, y in zip(a, b, strict=False):
        if x != y:
            break
        n += 1
    return n


def score_strict_blocks(task: TaskSample, blocks: Sequence[str], ref: Reference) -> StrictOutcome:
    """Score code blocks against a task's reference (status ``ok``, ``invalid`` or, when the
    ground truth itself cannot be interpreted, ``gt_invalid``)."""
    if ref.error is not None or ref.final is None:
        return StrictOutcome(0.0, 0.0, 0.0, "gt_invalid", ref.error or "no ground-truth state")
    located, error = actions_of_text(join_blocks(blocks))
    world = task_world(task)
    valid: list[Action] = []
    for i, la in enumerate(located):
        try:
            world.apply(la.action, i, la.line)
        except ProgramError as exc:
            error = exc
            break
        valid.append(la.action)
    gt = ref.actions
    n_gt = len(gt)
    sms = common_prefix(valid, gt) / n_gt if n_gt else float(not valid and error is None)
    if error is not None:
        return StrictOutcome(0.0, sms, 0.0, "invalid", str(error), valid)
    if not valid and n_gt:
        return StrictOutcome(0.0, 0.0, 0.0, "invalid", "the prediction holds no actions", valid)
    ema = float(valid == gt)
    diffs = state_differences(world.state(), ref.final)
    return StrictOutcome(ema, sms, float(not diffs), "ok", "; ".join(diffs), valid)


def score_strict(task: TaskSample, pred_path: Path | None, ref: Reference) -> StrictOutcome:
    if ref.error is not None:
        return StrictOutcome(0.0, 0.0, 0.0, "gt_invalid", ref.error)
    if pred_path is None:
        return StrictOutcome(0.0, 0.0, 0.0, "missing", f"no {RESULT_FILE}")
    try:
        blocks = prediction_blocks(read_prediction(pred_path))
    except PredictionUnreadable as exc:
        return StrictOutcome(0.0, 0.0, 0.0, "invalid", str(exc))
    return score_strict_blocks(task, blocks, ref)


# --------------------------------------------------------------------------------------------
# Evaluation over a benchmark


def score_sample(
    sample: BenchSample,
    pred_path: Path | None,
    mode: Mode,
    ref_cache: dict[str, Reference] | None = None,
) -> SampleScore:
    """Every registered metric of ``mode`` (:func:`~longvil.bench.scorers.scorers_for`) on one
    sample; its status and detail come from the mode's own outcome."""
    task = sample.task
    cache = ref_cache if ref_cache is not None else {}
    if task.id not in cache:
        cache[task.id] = reference_of(task)
    ref = cache[task.id]
    strict: StrictOutcome | None = None
    official: OfficialScore | None = None
    if mode == "strict":
        strict = score_strict(task, pred_path, ref)
        status, detail = strict.status, strict.detail
    elif pred_path is None:
        status, detail = "missing", f"no {RESULT_FILE}"
    else:
        try:
            try:
                pred = read_prediction(pred_path)
            except PredictionUnreadable as exc:
                raise UpstreamUndefined(str(exc)) from None
            official = score_official(task.raw, pred)
            status, detail = "ok", "; ".join(official.diffs)
        except UpstreamUndefined as exc:
            what = "loops forever" if exc.hang else "raises"
            status, detail = "undefined_upstream", f"upstream evaluate.py {what}: {exc.reason}"
    ctx = ScoreContext(sample, mode, pred_path, ref, status, strict, official)
    scores: dict[str, float | None] = {}
    for scorer in scorers_for(mode):
        value = apply_scorer(scorer, task, ctx)
        if value is not None or not scorer.optional:  # an optional one only where it applies
            scores[scorer.label] = value
    return SampleScore(
        task.id,
        sample.condition,
        task.level,
        task.task_class,
        scores,
        status,
        detail,
        len(ref.actions),
    )


@dataclass
class Evaluation:
    mode: Mode
    name: str
    pred_root: Path
    samples: list[SampleScore]
    summary: dict[str, Any]
    counts: dict[str, int]

    def to_json(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "name": self.name,
            "summary": self.summary,
            "counts": self.counts,
            "samples": [s.to_json() for s in self.samples],
        }


def _mean(values: list[float], mode: Mode) -> float | None:
    if not values:
        return None
    m = float(np.mean(np.asarray(values, dtype=np.float64)))
    return float(np.round(m, 3)) if mode == "official" else m


def aggregate(
    scores: Iterable[SampleScore], mode: Mode, columns: Sequence[str] | None = None
) -> dict[str, Any]:
    """The mean of each metric over the counted samples that have a value for it (``None``
    when none has), and ``n``, the counted samples.  ``columns``: these metrics (default: the
    columns of :func:`metric_columns` over ``scores``)."""
    counted = [s for s in scores if s.counted]
    cols = metric_columns(counted, mode) if columns is None else columns
    out: dict[str, Any] = {}
    for k in cols:
        values = [s.scores.get(k) for s in counted]
        out[k] = _mean([float(v) for v in values if v is not None], mode)
    out["n"] = len(counted)
    return out


def metric_columns(scores: Iterable[SampleScore], mode: Mode) -> list[str]:
    """The registered metrics of ``mode`` in column order; an ``optional`` one (execution
    success) only when some sample has a value for it."""
    scored = list(scores)
    return [
        s.label
        for s in scorers_for(mode)
        if not s.optional or any(x.scores.get(s.label) is not None for x in scored)
    ]


def summarize(scores: Sequence[SampleScore], mode: Mode) -> dict[str, Any]:
    columns = metric_columns(scores, mode)

    def group(key: str) -> dict[str, Any]:
        keys = sorted({str(getattr(s, key)) for s in scores})
        return {
            k: aggregate([s for s in scores if str(getattr(s, key)) == k], mode, columns)
            for k in keys
        }

    return {
        "overall": aggregate(scores, mode, columns),
        "by_level": group("level"),
        "by_condition": group("condition"),
        "by_class": group("task_class"),
    }


def evaluate(
    samples: Sequence[BenchSample],
    pred_root: str | Path,
    mode: Mode = "strict",
    name: str | None = None,
) -> Evaluation:
    """Score every sample against ``pred_root``.

    Raises :class:`DatasetError` when ``pred_root`` is missing or matches no sample at all (a
    wrong folder, not a bad method).
    """
    if mode not in MODES:
        raise DatasetError(pred_root, f"unknown mode {mode!r} (strict, official)")
    pred_root = Path(pred_root)
    if not pred_root.is_dir():
        raise DatasetError(pred_root, "prediction folder does not exist")
    per_task: dict[str, int] = {}
    for s in samples:
        per_task[s.id] = per_task.get(s.id, 0) + 1
    found = {s.key: find_prediction(pred_root, s, per_task[s.id] == 1) for s in samples}
    if samples and not any(found.values()):
        example = samples[0].key
        raise DatasetError(
            pred_root,
            "no prediction matches any sample of the benchmark "
            f"(expected PRED/<id>_<condition>/{RESULT_FILE}, e.g. {example}/{RESULT_FILE})",
        )
    known = {s.key for s in samples} | {s.id for s in samples}
    stray = sorted(p.name for p in pred_root.iterdir() if p.is_dir() and p.name not in known)
    if stray:
        log.warning(
            "%d prediction folder(s) match no sample, e.g. %s", len(stray), ", ".join(stray[:3])
        )
    cache: dict[str, Reference] = {}
    scores: list[SampleScore] = []
    counts: dict[str, int] = {}
    for s in samples:
        if found[s.key] is None and s.video is not None and not s.video.is_file():
            # Nothing could have been predicted: the video this sample names is absent.
            counts["no_video"] = counts.get("no_video", 0) + 1
            continue
        scores.append(score_sample(s, found[s.key], mode, cache))
    for sc in scores:
        counts[sc.status] = counts.get(sc.status, 0) + 1
    return Evaluation(
        mode, name or pred_root.name, pred_root, scores, summarize(scores, mode), counts
    )
