"""The benchmark's metrics as registered scorers: :data:`METRICS`, one :class:`Scorer` per metric.

A scorer reads one sample's :class:`ScoreContext` — the task, the prediction's path, the mode's
outcome (computed once per sample: the strict interpretation or the official evaluator's three
values) and the sample's ``execution.json`` when there is one — and returns a score in [0, 1] or
``None`` (not scored: the sample is left out of that column's averages).  The built-ins:

========  ==========  =====================================================================
name      mode        what
========  ==========  =====================================================================
EMA       strict      the interpreted atomic action lists are equal
FSA       strict      the final symbolic states match
SMS       strict      common prefix / ground-truth length
official-EMA/FSA/SMS  official: the published ``evaluate.py``, to the digit
ES        both        execution success: the program ran on the robot and its read-back final
                      state is the task's goal (``None`` without ``execution.json``)
========  ==========  =====================================================================

Every table, ``scores.json`` and report reads the scorers registered for its mode
(:func:`scorers_for`), so a scorer registered in code or through the ``longvil.metrics`` entry
point shows up as a column without touching them.  A scorer with ``optional=True`` (ES) is a
column only where some sample has a value.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from longvil.errors import ConfigError
from longvil.registry import Registry

if TYPE_CHECKING:
    from longvil.bench.dataset import BenchSample, TaskSample
    from longvil.bench.outcomes import Reference, StrictOutcome
    from longvil.world.official import OfficialScore

log = logging.getLogger(__name__)

Mode = Literal["strict", "official"]

#: the execution record ``bench run --execute`` / ``imitate --execute`` write beside Result.json
EXECUTION_FILE = "execution.json"


@dataclass
class ScoreContext:
    """What the scorers of one sample read (the mode's outcome computed once for all of them)."""

    sample: BenchSample
    mode: Mode
    pred_path: Path | None
    reference: Reference
    status: str
    #: strict mode: the interpreted prediction's outcome
    strict: StrictOutcome | None = None
    #: official mode: the upstream evaluator's values (``None`` when upstream drops the sample)
    official: OfficialScore | None = None
    _execution: dict[str, Any] | None = field(default=None, repr=False)
    _execution_read: bool = field(default=False, repr=False)

    @property
    def task(self) -> TaskSample:
        return self.sample.task

    @property
    def execution(self) -> dict[str, Any] | None:
        """The sample's ``execution.json`` (beside its Result.json), or ``None``: not executed,
        or unreadable (logged)."""
        if not self._execution_read:
            self._execution_read = True
            self._execution = _read_execution(self.pred_path)
        return self._execution


def _read_execution(pred_path: Path | None) -> dict[str, Any] | None:
    if pred_path is None:
        return None
    path = pred_path.parent / EXECUTION_FILE
    if not path.is_file():
        return None
    from longvil.jsonio import JsonInputError, read_json

    try:
        data = read_json(path)
    except (OSError, JsonInputError) as exc:
        log.warning("%s: unreadable, not scored: %s", path, getattr(exc, "reason", exc))
        return None
    return data if isinstance(data, dict) else None


ScoreFn = Callable[["TaskSample", ScoreContext], "float | None"]


@dataclass(frozen=True)
class Scorer:
    """One metric: a column of every table in the modes it applies to."""

    #: the column's key in tables and JSON (``EMA``); unique among the scorers of a mode
    label: str
    modes: tuple[Mode, ...]
    score: ScoreFn
    help: str
    higher_is_better: bool = True
    #: column position (smaller first; the built-ins use 10–40)
    order: int = 100
    #: a column only where some sample has a value (the execution success of executed runs)
    optional: bool = False


def _check_scorer(name: str, obj: object) -> Scorer:
    if not isinstance(obj, Scorer):
        raise ConfigError(f"metric {name!r} is not a longvil.bench.scorers.Scorer: {obj!r}")
    bad = [m for m in obj.modes if m not in ("strict", "official")]
    if bad or not obj.modes:
        raise ConfigError(f"metric {name!r}: modes must be strict and/or official, not {bad}")
    return obj


METRICS: Registry[Scorer] = Registry("metric", "longvil.metrics", _check_scorer)


# --------------------------------------------------------------------------------------------
# The built-ins


def _strict(attr: str) -> ScoreFn:
    def score(task: TaskSample, ctx: ScoreContext) -> float | None:
        return None if ctx.strict is None else getattr(ctx.strict, attr)

    return score


def _official(attr: str) -> ScoreFn:
    def score(task: TaskSample, ctx: ScoreContext) -> float | None:
        # as upstream gives them (EMA and FSA ints): scores.json shows ``1``, not ``1.0``
        return None if ctx.official is None else getattr(ctx.official, attr)

    return score


def execution_success(task: TaskSample, ctx: ScoreContext) -> float | None:
    """1.0 when the program ran to its end on the robot and the state read back is the task's
    goal (``execution.json``'s ``goal.reached``), 0.0 when it ran and did not get there, ``None``
    when it was not executed."""
    record = ctx.execution
    if record is None:
        return None
    goal = record.get("goal")
    reached = isinstance(goal, dict) and goal.get("reached") is True
    return float(record.get("ok") is True and reached)


_BUILTINS: dict[str, Scorer] = {
    "EMA": Scorer(
        "EMA", ("strict",), _strict("EMA"), "exact match of the atomic actions", order=10
    ),
    "FSA": Scorer("FSA", ("strict",), _strict("FSA"), "final symbolic state matches", order=20),
    "SMS": Scorer("SMS", ("strict",), _strict("SMS"), "common prefix / ground truth", order=30),
    "official-EMA": Scorer(
        "EMA", ("official",), _official("EMA"), "upstream evaluate.py's EMA", order=10
    ),
    "official-FSA": Scorer(
        "FSA", ("official",), _official("FSA"), "upstream evaluate.py's FSA (grid)", order=20
    ),
    "official-SMS": Scorer(
        "SMS", ("official",), _official("SMS"), "upstream evaluate.py's SMS", order=30
    ),
    "ES": Scorer(
        "ES",
        ("strict", "official"),
        execution_success,
        "execution success on the robot (bench run --execute)",
        order=40,
        optional=True,
    ),
}
for _name, _scorer in _BUILTINS.items():
    METRICS.register(_name, _scorer)


def apply_scorer(scorer: Scorer, task: TaskSample, ctx: ScoreContext) -> float | None:
    """``scorer``'s value on one sample, checked: a scorer that raises, or returns something other
    than ``None`` or a number in [0, 1], is a :class:`~longvil.errors.ConfigError` naming the
    metric and the sample (a plug-in's bug is reported as such, not as longvil's crash)."""
    try:
        value = scorer.score(task, ctx)
    except Exception as exc:  # any failure of third-party code, reported as its own
        raise ConfigError(f"{_where(scorer, ctx)} failed: {type(exc).__name__}: {exc}") from exc
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
        raise ConfigError(
            f"{_where(scorer, ctx)} returned {value!r}; a score is None or a number in [0, 1]"
        )
    return value


def _where(scorer: Scorer, ctx: ScoreContext) -> str:
    """``metric 'X' on <id> (<condition>)``: built only for an error, not for every sample."""
    return f"metric {scorer.label!r} on {ctx.task.id} ({ctx.sample.condition})"


# --------------------------------------------------------------------------------------------
# Columns


def scorers_for(mode: Mode) -> list[Scorer]:
    """The registered scorers of ``mode``, in column order; two with one label is an error."""
    found = [METRICS.get(n) for n in METRICS.names()]
    mine = sorted((s for s in found if mode in s.modes), key=lambda s: (s.order, s.label))
    labels = [s.label for s in mine]
    twice = sorted({lb for lb in labels if labels.count(lb) > 1})
    if twice:
        raise ConfigError(f"two {mode} metrics are labelled {', '.join(twice)}")
    return mine


def order_columns(labels: Iterable[str]) -> list[str]:
    """``labels`` in column order: the registered ones by their order, others after, sorted."""
    rank: dict[str, int] = {}
    for name in METRICS.names():
        s = METRICS.get(name)
        rank[s.label] = min(rank.get(s.label, s.order), s.order)
    unique = set(labels)
    return sorted(unique, key=lambda lb: (rank.get(lb, 1_000_000), lb))


def summary_columns(summaries: Iterable[Mapping[str, Any]]) -> list[str]:
    """The metric columns of ``eval --json`` summaries: every metric key of their ``overall`` and
    ``by_level`` groups (``n`` is not a metric), in column order."""
    labels: set[str] = set()
    for summary in summaries:
        groups = [summary.get("overall", {}), *summary.get("by_level", {}).values()]
        for group in groups:
            labels.update(k for k in group if k != "n")
    return order_columns(labels)


__all__ = [
    "EXECUTION_FILE",
    "METRICS",
    "ScoreContext",
    "Scorer",
    "apply_scorer",
    "execution_success",
    "order_columns",
    "scorers_for",
    "summary_columns",
]
