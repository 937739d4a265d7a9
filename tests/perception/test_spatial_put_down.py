"""SpatialVerify measures a step where the analysis saw its object put down within the step's
span — the *last* such put-down: one on the span's first frame is the step before, ending where
this one begins (seed 5252's level3_14_blockmanipulation_1, complex, measured the cube where the
previous step had left it and called a *top* "behind")."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np

from longvil.domain import PlanStep, Relation
from longvil.perception.analysis import PlannedEvent
from longvil.perception.backend import _blob_near
from longvil.perception.events import Move
from longvil.perception.relations import World
from longvil.perception.segment import blob_of
from longvil.perception.tracking import Rest


def _rest(obj: str, frame: int, x: int, y: int) -> Rest:
    mask = np.zeros((40, 60), dtype=bool)
    mask[y : y + 4, x : x + 4] = True
    b = blob_of(mask)
    assert b is not None
    return Rest(obj, frame, frame, b, b, "placed")


def _planned(e: Move) -> PlannedEvent:
    step = PlanStep.pick_place(e.obj, "blue hexagonalprism", Relation.TOP, [e.grasp, e.settle])
    return PlannedEvent(e, None, step, (), World.start([e.obj, "blue hexagonalprism"]))


def test_the_last_put_down_in_the_span_is_the_steps() -> None:
    cube = "orange cube"
    first = Move(cube, 724, 748, 788, 796, None, _rest(cube, 788, 10, 2))
    second = Move(cube, 788, 818, 820, 824, first.dst, _rest(cube, 820, 30, 20))
    a: Any = SimpleNamespace(
        tracking=SimpleNamespace(tracks={cube: None}), planned=[_planned(first), _planned(second)]
    )
    seen = _blob_near(a, cube, 824, 788)
    assert seen is not None
    blob, frame = seen
    assert frame == 820 and (blob.x0, blob.y0) == (30, 20)
    # a span holding only the first put-down still measures that one
    seen = _blob_near(a, cube, 800, 724)
    assert seen is not None and seen[1] == 788
