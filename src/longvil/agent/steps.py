"""Plan-step helpers shared by the pipeline: frame segments for verification and the words for
what a correction changed (the call budget: :mod:`longvil.agent.budget`)."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from longvil.agent.budget import CallBudget
from longvil.domain import PlanStep

__all__ = ["CallBudget", "SharedFrames", "segment_of", "step_changes"]


class SharedFrames:
    """A thread-safe, caching view of a frame source (roles read frames concurrently)."""

    def __init__(self, inner: Any, capacity: int = 64) -> None:
        self._inner = inner
        self._lock = threading.Lock()
        self._cache: OrderedDict[int, npt.NDArray[np.uint8]] = OrderedDict()
        self._capacity = capacity

    @property
    def fps(self) -> float:
        return float(self._inner.fps)

    @property
    def frame_count(self) -> int:
        return int(self._inner.frame_count)

    def read(self, index: int) -> npt.NDArray[np.uint8]:
        with self._lock:
            if index in self._cache:
                self._cache.move_to_end(index)
                return self._cache[index]
            frame = np.asarray(self._inner.read(int(index)), dtype=np.uint8)
            self._cache[index] = frame
            if len(self._cache) > self._capacity:
                self._cache.popitem(last=False)
            return frame

    def prefetch(self, indices: Sequence[int]) -> None:
        """Decode ``indices`` in increasing order (a forward pass, not a seek per frame)."""
        wanted = sorted({int(i) for i in indices})
        self._capacity = max(self._capacity, len(wanted) + 16)
        for i in wanted:
            self.read(i)


def step_changes(old: PlanStep | None, new: PlanStep | None) -> list[str]:
    """What differs between two versions of a step, in words."""
    if old is None and new is None:
        return []
    if old is None:
        return [f"added: {new.description if new else ''}"]
    if new is None:
        return [f"dropped: {old.description}"]
    a, b = old.atomic(), new.atomic()
    if len(a) != len(b) or any(x.op != y.op for x, y in zip(a, b, strict=False)):
        return [f"action {old.description} -> {new.description}"]
    out = []
    for x, y in zip(a, b, strict=True):
        if x.obj != y.obj:
            out.append(
                f"{'object' if x.op.value == 'pick' else 'reference'} {x.obj!r} -> {y.obj!r}"
            )
        if x.rel != y.rel and x.rel is not None and y.rel is not None:
            out.append(f"relation {x.rel.value} -> {y.rel.value}")
    if old.frames != new.frames and new.frames:
        out.append(f"frames {old.frames} -> {new.frames}")
    return out


def _subsample(frames: Sequence[int], limit: int) -> list[int]:
    fs = sorted(set(frames))
    if len(fs) <= limit:
        return fs
    idx = np.linspace(0, len(fs) - 1, limit).round().astype(int)
    return [fs[i] for i in sorted(set(idx.tolist()))]


def segment_of(
    step: PlanStep | None,
    keyframes: Sequence[int],
    frame_count: int,
    limit: int,
    before: int | None = None,
    after: int | None = None,
) -> list[int]:
    """The frames TemporalVerify looks at: the step's own frames (within the video); one frame is
    widened by its neighbouring keyframes; none → the keyframes between the neighbouring steps."""
    own = [f for f in (step.frames if step is not None else []) if 0 <= f < frame_count]
    ks = sorted(keyframes)
    if len(own) >= 2:
        return _subsample(own, limit)
    if len(own) == 1:
        f = own[0]
        prev = [k for k in ks if k < f][-1:]
        nxt = [k for k in ks if k > f][:1]
        return _subsample([*prev, f, *nxt], limit)
    lo = before if before is not None else -1
    hi = after if after is not None else frame_count
    between = [k for k in ks if lo < k < hi]
    return _subsample(between or ks, limit)
