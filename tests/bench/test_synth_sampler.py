"""The synthetic task sampler: levels, classes, determinism, validity and plausibility."""

from __future__ import annotations

import re
from collections import Counter

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from longvil.bench.synth.sampler import (
    CLASSES,
    LEVEL_RANGES,
    SynthTask,
    level_range,
    sample_benchmark,
    sample_task,
    task_plan,
)
from longvil.domain import Op, Relation
from longvil.errors import ConfigError
from longvil.sim.catalog import INITIAL_REGION, MAX_STACK, SPECS, WORKSPACE, within_reach
from longvil.sim.physical import fits_interior, rect_at, rects_overlap
from longvil.world.strict import StrictWorld

ID_RE = re.compile(r"^level(\d)_(\d+)_(blockmanipulation|tabletopcleanup|vegetablesorting)_(\d+)$")


def _check_final_scene(task: SynthTask) -> None:
    """Run a task in both worlds and check the physical end state is a real one."""
    strict = StrictWorld(task.object_list, task.xy(), task.drawer_open)
    strict.run(task.actions)
    world = task.world()
    world.run(task.actions)
    assert world.held is None
    # The strict world's table positions are where the physical bodies stand.
    for name in task.object_list:
        s = world.strict.supports[name]
        assert strict.supports[name] == s
        if s.kind == "table":
            x, y, _ = world.pos[name]
            assert (x, y) == pytest.approx((s.x, s.y), abs=1e-9)
    # Table footprints do not overlap and lie inside the workspace.
    rects = world.obstacles()
    names = sorted(rects)
    for i, a in enumerate(names):
        spec = SPECS[a]
        if spec.drawer is None:
            x, y, _ = world.pos[a]
            r = rect_at(x, y, spec.footprint)
            assert WORKSPACE[0] <= r[0] and r[2] <= WORKSPACE[2], a
            assert WORKSPACE[1] <= r[1] and r[3] <= WORKSPACE[3], a
            assert within_reach(x, y), (task.id, a, x, y)
        for b in names[i + 1 :]:
            assert not rects_overlap(rects[a], rects[b]), (task.id, a, b)
    # Stacks are short and stand on flat tops; contents fit their container.
    for name in task.object_list:
        chain = world.support_chain(name)
        assert len(chain) <= MAX_STACK
        s = world.strict.supports[name]
        if s.kind == "on":
            assert s.ref is not None and SPECS[s.ref].flat_top
        if s.kind == "in":
            assert s.ref is not None
            interior = SPECS[s.ref].interior
            assert interior is not None
            dx, dy = world.spot[name]
            assert fits_interior(dx, dy, SPECS[name].footprint, interior)


def test_same_seed_same_tasks() -> None:
    a = sample_benchmark(12, 4242)
    b = sample_benchmark(12, 4242)
    assert a == b
    assert a != sample_benchmark(12, 4243)


def test_ids_levels_and_lengths() -> None:
    tasks = sample_benchmark(30, 4242)
    ids = [t.id for t in tasks]
    assert len(set(ids)) == len(ids)
    for t in tasks:
        m = ID_RE.match(t.id)
        assert m, t.id
        assert int(m.group(1)) == t.level
        assert int(m.group(2)) == t.horizon
        assert m.group(3) == t.task_class
        lo, hi = LEVEL_RANGES[t.level]
        assert lo <= t.horizon <= hi
        _check_final_scene(t)


def test_initial_layout_in_published_frame() -> None:
    for t in sample_benchmark(30, 7):
        placed = []
        for name, (x, y, z) in t.positions.items():
            spec = SPECS[name]
            assert z == pytest.approx(spec.rest_z, abs=1e-4)
            if spec.movable:
                x0, y0, x1, y1 = INITIAL_REGION
                assert x0 <= x <= x1 and y0 <= y <= y1, (t.id, name)
            placed.append(rect_at(x, y, spec.footprint))
        for i, a in enumerate(placed):
            for b in placed[i + 1 :]:
                assert not rects_overlap(a, b)


def test_paper_mix_with_150_tasks() -> None:
    tasks = sample_benchmark(150, 4242)
    per_level = Counter(t.level for t in tasks)
    assert per_level == {1: 50, 2: 50, 3: 50}
    for level in (1, 2, 3):
        classes = Counter(t.task_class for t in tasks if t.level == level)
        assert set(classes) == set(CLASSES)
        assert min(classes.values()) >= 15
    relations = Counter(a.rel for t in tasks for a in t.actions if a.op is Op.PLACE)
    assert set(relations) == set(Relation)
    ops = Counter(a.op for t in tasks for a in t.actions)
    assert ops[Op.OPEN] > 0 and ops[Op.CLOSE] > 0
    mean = sum(t.horizon for t in tasks) / len(tasks)
    assert 6.5 < mean < 9.0  # the paper: 7.8 actions per video


def test_three_tasks_cover_three_classes() -> None:
    assert {c for _, c in task_plan(3, [1, 2, 3])} == set(CLASSES)


def test_max_actions_stretches_level_three() -> None:
    assert level_range(3, 30) == (9, 30)
    assert level_range(1, 30) == (1, 4)
    assert level_range(2, 6) == (5, 6)
    tasks = sample_benchmark(8, 5, levels=[3], max_actions=30)
    assert all(9 <= t.horizon <= 30 for t in tasks)
    assert max(t.horizon for t in tasks) > 18
    for t in tasks:
        _check_final_scene(t)


def test_bad_levels_and_lengths() -> None:
    with pytest.raises(ConfigError, match="leaves level 2 empty"):
        level_range(2, 4)
    with pytest.raises(ConfigError, match="unknown level"):
        level_range(4)
    with pytest.raises(ConfigError, match="even"):
        sample_task(np.random.default_rng(0), 1, "blockmanipulation", length=3)
    with pytest.raises(ConfigError, match="unknown task class"):
        sample_task(np.random.default_rng(0), 1, "juggling")


def test_odd_lengths_use_the_drawer() -> None:
    t = sample_task(np.random.default_rng(3), 1, "tabletopcleanup", length=1)
    assert "drawer" in t.object_list
    assert [a.op for a in t.actions] in ([Op.OPEN], [Op.CLOSE])
    assert (t.actions[0].op is Op.CLOSE) == t.drawer_open


@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    level=st.sampled_from([1, 2, 3]),
    task_class=st.sampled_from(CLASSES),
)
# found by hypothesis: a green cuboid set on a red cylinder overhung the blue box beside it
@example(seed=973631, level=3, task_class="blockmanipulation")
def test_any_sampled_task_is_valid_and_plausible(seed: int, level: int, task_class: str) -> None:
    task = sample_task(np.random.default_rng(seed), level, task_class)
    lo, hi = LEVEL_RANGES[level]
    assert lo <= task.horizon <= hi
    _check_final_scene(task)
    # No move is a no-op: every place changes where the object is.
    world = task.world()
    for a in task.actions:
        effect = world.apply(a)
        if a.op is Op.PLACE:
            assert effect.before != effect.after
