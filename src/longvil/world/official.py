"""The ``official`` metric mode: LongVILBench's published ``evaluate.py``, reproduced to the digit.

Written from the published evaluator's behaviour (and checked against cases it scored), quirks
included, so that numbers compare with published tables:

* EMA compares *stripped code lines*.  A prediction whose code blocks contain newlines is expanded
  line by line with ``=``-spacing and ``getpos`` argument spacing normalised; a list of one-line
  blocks is only stripped.  SMS is the common prefix of lines compared lower-cased, with whitespace
  runs as ``_`` and single quotes removed, over the number of ground-truth lines, rounded to 3
  places.
* FSA runs both programs in a grid of 0.1 m cells (``[int(y/0.1), int(x/0.1)]``): ``top``/``into``
  stack in the reference's cell, a relational place shifts one cell and auto-stacks on the top of
  whatever occupies that cell, ``open()``/``close()`` switch every drawer, unknown lines are ignored.
* Where the upstream evaluator raises (``into`` anything but an open drawer, double-quoted names,
  ``moveto`` of an unknown variable, ...) it drops the sample.  Where it would loop forever (a cyclic
  stack) this engine stops and says so.  Both come back as :class:`UpstreamUndefined`, which the
  metrics report as status ``undefined_upstream`` and leave out of the averages, as upstream does.
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass
from typing import Any

_DIRECTIONS: dict[str, tuple[int, int]] = {
    "front": (1, 0),
    "behind": (-1, 0),
    "left": (0, -1),
    "right": (0, 1),
    "top": (0, 0),
    "into": (0, 0),
}


class UpstreamUndefined(Exception):
    """The upstream evaluator raises (``hang`` False) or never terminates (``hang`` True)."""

    def __init__(self, reason: str, hang: bool = False) -> None:
        self.reason = reason
        self.hang = hang
        super().__init__(reason)


@dataclass(frozen=True)
class OfficialScore:
    EMA: int
    SMS: float
    FSA: int
    diffs: tuple[str, ...] = ()


# --------------------------------------------------------------------------------------------
# Text normalisation


def _normalise_block_lines(blocks: Any) -> list[str]:
    """Split blocks into lines; tidy ``=`` spacing and ``getpos`` argument spacing; strip."""
    if isinstance(blocks, str):
        blocks = [blocks]
    out: list[str] = []
    for block in blocks or []:
        for raw in str(block).strip().split("\n"):
            line = raw.replace(" = ", "=").replace("= ", "=").replace(" =", "=")
            if "getpos(" in line:
                head, tail = line.split("getpos(", 1)
                args = tail.rstrip(")").strip()
                if "," in args:
                    args = ",".join(part.strip() for part in args.split(","))
                line = f"{head}getpos({args})"
            out.append(line.strip())
    return out


def _has_newline(items: Any) -> bool:
    try:
        return any("\n" in str(s) for s in items)
    except TypeError as exc:
        raise UpstreamUndefined(f"code is not iterable: {exc}") from None


def prediction_lines(code: Any) -> list[str]:
    """The prediction's code lines as the upstream evaluator reads them."""
    if isinstance(code, list) and _has_newline(code):
        return _normalise_block_lines(code)
    if isinstance(code, list):
        return [str(s).strip() for s in code]
    if isinstance(code, str):
        return _normalise_block_lines([code])
    return []


def _reference_lines(code: Any) -> tuple[list[str], Any]:
    """(lines compared for EMA/SMS, lines executed for FSA) of the ground truth."""
    has_nl = _has_newline(code)
    text = (
        _normalise_block_lines(code)
        if isinstance(code, list) and has_nl
        else [str(s).strip() for s in code]
    )
    run = _normalise_block_lines(code) if has_nl else code
    return text, run


def _sms_key(line: str) -> str:
    line = (line or "").strip()
    line = re.sub(r"\s+", "_", line)
    return line.replace("'", "").lower()


def prefix_score(reference: list[str], prediction: list[str]) -> float:
    matched = 0
    for a, b in zip(reference, prediction, strict=False):
        if _sms_key(a) != _sms_key(b):
            break
        matched += 1
    return round(matched / len(reference), 3) if reference else 0.0


# --------------------------------------------------------------------------------------------
# The grid world


def _cell(x: Any, y: Any) -> list[int]:
    try:
        return [int(y / 0.1), int(x / 0.1)]
    except (TypeError, ValueError, OverflowError) as exc:
        raise UpstreamUndefined(f"bad position: {exc}") from None


def initial_grid_state(gt: Any) -> dict[str, dict[str, Any]]:
    try:
        drawer_open = bool(gt.get("pre_action_sequences"))
        states: dict[str, dict[str, Any]] = {}
        for obj in gt["object_list"]:
            pos = gt["positions"][obj]
            is_drawer = "drawer" in obj
            states[obj] = {
                "position": _cell(pos["x"], pos["y"]),
                "on_top_of": None,
                "top_object": None,
                "held": False,
                "open_state": ("open" if drawer_open else "closed") if is_drawer else None,
            }
        return states
    except UpstreamUndefined:
        raise
    except (KeyError, TypeError, AttributeError) as exc:
        raise UpstreamUndefined(f"cannot build the initial state: {exc!r}") from None


class GridExecutor:
    """The upstream executor over string lines."""

    def __init__(self, initial: dict[str, dict[str, Any]]) -> None:
        self.states = copy.deepcopy(initial)
        self.target: tuple[str, str | None] | None = None
        self.held: str | None = None

    def _stack_top(self, cell: list[int]) -> str | None:
        tops: list[str] = []
        for name, st in self.states.items():
            if st["position"] != cell:
                continue
            cur, seen = name, {name}
            while self.states[cur]["top_object"] is not None:
                cur = self.states[cur]["top_object"]
                if cur in seen:
                    raise UpstreamUndefined(
                        f"cyclic stack through {cur!r}: the upstream evaluator loops forever",
                        hang=True,
                    )
                seen.add(cur)
            tops.append(cur)
        return sorted(set(tops))[0] if tops else None

    def _pick(self) -> None:
        if not self.target:
            raise UpstreamUndefined("pick called without a target")
        obj = self.target[0]
        if obj not in self.states:
            raise UpstreamUndefined(f"pick target does not exist: {obj}")
        self.states[obj]["held"] = True
        self.held = obj
        under = self.states[obj]["on_top_of"]
        if under:
            self.states[under]["top_object"] = None
        self.states[obj]["on_top_of"] = None

    def _place(self) -> None:
        if self.held is None or not self.target:
            raise UpstreamUndefined("no object to place or target not set")
        obj = self.held
        ref, direction = self.target
        if ref not in self.states:
            raise UpstreamUndefined(f"place target does not exist: {ref}")
        if direction in ("top", "into"):
            self.states[obj]["position"] = self.states[ref]["position"]
            if direction == "into" and self.states[ref]["open_state"] != "open":
                raise UpstreamUndefined(f"cannot place into closed drawer: {ref}")
            self.states[obj]["on_top_of"] = ref
            self.states[ref]["top_object"] = obj
        else:
            base = self.states[ref]["position"]
            if direction is None:
                cell = base
            elif direction in _DIRECTIONS:
                dr, dc = _DIRECTIONS[direction]
                cell = [base[0] + dr, base[1] + dc]
            else:
                raise UpstreamUndefined(f"unknown direction: {direction}")
            self.states[obj]["position"] = cell
            top = self._stack_top(cell)
            if top is not None and top != obj:
                under = self.states[obj]["on_top_of"]
                if under:
                    self.states[under]["top_object"] = None
                self.states[obj]["on_top_of"] = top
                self.states[top]["top_object"] = obj
        self.states[obj]["held"] = False
        self.held = None

    def _set_drawers(self, state: str) -> None:
        for st in self.states.values():
            if st["open_state"] is not None:
                st["open_state"] = state

    def run(self, lines: Any) -> dict[str, dict[str, Any]]:
        variables: dict[str, tuple[str, str | None]] = {}
        for raw in lines:
            if not isinstance(raw, str):
                raise UpstreamUndefined(f"code line is not a string: {raw!r}")
            line = raw.strip()
            if not line:
                continue
            if "=" in line and "getpos" in line:
                name, rhs = line.split("=", 1)
                rhs = rhs.strip()
                try:
                    if "," in rhs:
                        parts = rhs.split(",")
                        target: tuple[str, str | None] = (
                            parts[0].split("'")[1],
                            parts[1].split("'")[1],
                        )
                    else:
                        target = (rhs.split("'")[1], None)
                except IndexError:
                    raise UpstreamUndefined(f"cannot read getpos line: {line}") from None
                variables[name.strip()] = target
                self.target = target
            elif line.startswith("moveto(") and line.endswith(")"):
                var = line[line.find("(") + 1 : line.rfind(")")]
                if var not in variables:
                    raise UpstreamUndefined(f"moveto variable not defined: {var}")
                self.target = variables[var]
            elif line == "pick()":
                self._pick()
            elif line == "place()":
                self._place()
            elif line == "open()":
                self._set_drawers("open")
            elif line == "close()":
                self._set_drawers("closed")
        return self.states


_FIELDS = ("position", "on_top_of", "top_object", "held", "open_state")


def grid_differences(a: dict[str, dict[str, Any]], b: dict[str, dict[str, Any]]) -> list[str]:
    diffs: list[str] = []
    for obj in sorted(set(a) & set(b)):
        for f in _FIELDS:
            if a[obj].get(f) != b[obj].get(f):
                diffs.append(f"{obj}.{f}: reference={a[obj].get(f)} prediction={b[obj].get(f)}")
    return diffs


def score_official(gt: Any, pred: Any) -> OfficialScore:
    """Score one (ground-truth sample, ``Result.json``) pair, both as loaded JSON.

    Raises :class:`UpstreamUndefined` where the upstream evaluator would raise or hang.
    """
    try:
        gt_code = gt.get("code", [])
        pred_code = pred.get("code", [])
    except AttributeError as exc:
        raise UpstreamUndefined(f"not a JSON object: {exc}") from None
    pred_lines = prediction_lines(pred_code)
    ref_text, ref_run = _reference_lines(gt_code)
    ema = 1 if ref_text == pred_lines else 0
    sms = prefix_score(ref_text, pred_lines)
    initial = initial_grid_state(gt)
    ref_final = GridExecutor(initial).run(ref_run)
    pred_final = GridExecutor(initial).run(pred_lines)
    diffs = grid_differences(ref_final, pred_final)
    return OfficialScore(ema, sms, 0 if diffs else 1, tuple(diffs))
