"""``World.has_on_top`` / ``alone_on_table`` answer from a count kept with the supports, not a
scan of every object: the same answers as the scan on random scenes and edits (however the
supports dict is changed), in time linear in the objects (issue J 19)."""

from __future__ import annotations

import copy
import pickle
import time

from hypothesis import given
from hypothesis import strategies as st

from longvil.domain import Relation
from longvil.perception.relations import World

NAMES = [f"o{i}" for i in range(8)]
SUPPORT = st.one_of(
    st.just(("table", None)),
    st.just(("held", None)),
    st.tuples(st.sampled_from(["on", "in"]), st.sampled_from(NAMES)),
)
EDIT = st.one_of(
    st.tuples(
        st.just("place"),
        st.sampled_from(NAMES),
        st.sampled_from(list(Relation)),
        st.sampled_from(NAMES),
    ),
    st.tuples(st.just("set"), st.sampled_from(NAMES), SUPPORT),
    st.tuples(st.just("del"), st.sampled_from(NAMES)),
    st.tuples(st.just("pop"), st.sampled_from(NAMES)),
    st.tuples(st.just("update"), st.dictionaries(st.sampled_from(NAMES), SUPPORT, max_size=3)),
    st.tuples(st.just("copy")),
    st.tuples(st.just("setdefault"), st.sampled_from(NAMES), SUPPORT),
    st.tuples(st.just("popitem")),
    st.tuples(st.just("clear")),
    st.tuples(st.just("ior"), st.dictionaries(st.sampled_from(NAMES), SUPPORT, max_size=3)),
)


def old_has_on_top(world: World, name: str) -> bool:
    """The scan this replaced."""
    return any(s == ("on", name) for s in world.supports.values())


def old_alone(world: World, name: str) -> bool:
    return world.supports.get(name, ("table", None))[0] == "table" and not old_has_on_top(
        world, name
    )


@given(st.dictionaries(st.sampled_from(NAMES), SUPPORT), st.lists(EDIT, max_size=30))
def test_same_answers_as_the_scan(
    start: dict[str, tuple[str, str | None]], edits: list[tuple]
) -> None:  # type: ignore[type-arg]
    world = World(dict(start))
    for edit in edits:
        op = edit[0]
        sup = world.supports
        if op == "place":
            world.place(edit[1], edit[2], edit[3])
        elif op == "set":
            sup[edit[1]] = edit[2]
        elif op == "del" and edit[1] in sup:
            del sup[edit[1]]
        elif op == "pop":
            sup.pop(edit[1], None)
        elif op == "update":
            sup.update(edit[1])
        elif op == "copy":  # as perception/analysis.py copies a world; pickled, deep-copied
            world = World(dict(world.supports))
            world = pickle.loads(pickle.dumps(copy.deepcopy(world)))
        elif op == "setdefault":
            sup.setdefault(edit[1], edit[2])
        elif op == "popitem" and sup:
            sup.popitem()
        elif op == "clear":
            sup.clear()
        elif op == "ior":
            sup |= edit[1]
        for name in NAMES:
            assert world.has_on_top(name) == old_has_on_top(world, name), (name, dict(sup))
            assert world.alone_on_table(name) == old_alone(world, name)


def test_judging_every_object_is_linear_in_the_objects() -> None:
    """Asking of each of n objects whether it stands alone — what every judgement does for
    every candidate — took n² steps (5,000 objects: 25 million comparisons per placement)."""
    n = 20_000
    world = World.start([f"b{i}" for i in range(n)])
    for i in range(0, n, 2):
        world.place(f"b{i}", Relation.TOP, f"b{i + 1}")
    t0 = time.perf_counter()
    alone = [name for name in world.supports if world.alone_on_table(name)]
    elapsed = time.perf_counter() - t0
    assert alone == []  # every even block stands on an odd one, every odd one carries it
    assert elapsed < 1.0, f"{elapsed:.2f} s for {n} objects"  # the scan: minutes
