"""Regression tests for the rules that keep the vision backend honest on rendered level-3
videos (seeds 777, 2027 and 3030 of ``longvil synth``; each rule was written after the video
failed): a drawer-coloured object in front of the drawer is not its tray, an object that
vanished just behind the box was put behind it, near ties on distance go to the reference the
offset runs along, an object put down and picked up again under the hand is two moves, the
drawer opened when the hand pulled it (not when the tray was next seen), and an object taken
off another is gone when its place shows the one below.  The photometric development seeds
(4141 and 5252, complex, ``--photometric``) add the spatial check's rules — the step's own object
is in the hand, its own (last) put-down is measured, an object hidden behind the box is behind
it — a white bowl found by its shading on an over-exposed table, and one found by its rim
where the whiteness sees a fragment (seed 6363)."""

from __future__ import annotations

from pathlib import Path

from longvil.agent.roles import Scene, SpatialItem
from longvil.agent.run_state import RunState
from longvil.domain import PlanStep, Relation
from longvil.perception import backend as vision
from longvil.perception.analysis import SceneAnalysis, analyse
from longvil.perception.events import Move
from longvil.perception.relations import Candidate, _better_aligned
from longvil.video.io import open_video
from tests.conftest import FIXTURES

SYNTH = FIXTURES / "synthetic"
OBJECTS = ("tomato", "chili", "blue box", "drawer", "carrot", "eggplant")


def _analyse(video: Path, objects: tuple[str, ...] = OBJECTS) -> SceneAnalysis:
    with open_video(video) as r:
        return analyse(str(video), r, objects, progress=False)


def _steps(a: SceneAnalysis) -> list[str]:
    return [str(x) for p in a.planned if p.step for x in p.step.atomic()]


def test_an_orange_object_in_front_of_the_drawer_is_not_its_tray() -> None:
    """Complex light makes the carrot in front of the (never touched) drawer read as drawer
    colour; only drawer colour joined to the carcass is the tray, so no open/close is seen.
    (Frames 0-299 of level3_18_tabletopcleanup_1, complex: the carrot goes into the box.)"""
    a = _analyse(SYNTH / "drawer_untouched_complex.mp4")
    assert a.tracking.drawer_events == []
    steps = _steps(a)
    assert steps[:2] == ["pick('carrot')", "place('blue box','into')"]


def test_an_object_gone_just_behind_the_box_was_put_behind_it() -> None:
    """The carrot put 10 cm behind the box (its last action) is hidden by the box's far wall:
    where the hand let go of it — at the box's top edge, not over its inside — says behind."""
    a = _analyse(SYNTH / "behind_the_box_clean.mp4")
    last = a.planned[-1]
    assert isinstance(last.event, Move) and last.event.dst is None
    assert last.event.hidden_relation == "behind"
    assert last.step is not None
    assert [str(x) for x in last.step.atomic()] == ["pick('carrot')", "place('blue box','behind')"]


def test_a_near_tie_goes_to_the_reference_the_offset_runs_along() -> None:
    # 0.164 m diagonally from the box, 0.166 m almost straight right of the corn
    box = Candidate.between("blue box", (0.114, -0.119), (0.0, 0.0))
    corn = Candidate.between("corn", (0.149, 0.073), (0.0, 0.0))
    assert box.distance_m < corn.distance_m
    chosen = _better_aligned([box, corn])
    assert chosen is corn and chosen.relation is Relation.RIGHT
    # a clear winner on distance, or a rival no better aligned, keeps the nearest
    far = Candidate.between("corn", (0.25, 0.0), (0.0, 0.0))
    assert _better_aligned([box, far]) is None
    same = Candidate.between("corn", (0.12, -0.121), (0.0, 0.0))
    assert _better_aligned([box, same]) is None


def test_nothing_moves_from_under_another_object() -> None:
    """A block with something on top "moves" just as the top one is taken off: it was covered
    and uncovered, not moved; a block whose top stays put while it moves is a real move (the
    top judgement was wrong) and is kept."""
    from longvil.perception.analysis import _uncovered
    from longvil.perception.relations import World

    world = World.start(["green cuboid", "red cylinder", "orange cube"])
    world.place("red cylinder", Relation.TOP, "green cuboid")
    base = Move("green cuboid", 574, 574, 890, 930, None, None)
    taken_off = Move("red cylinder", 924, 924, 952, 996, None, None)
    assert _uncovered(base, [base, taken_off], world, fps=30.0)
    much_later = Move("red cylinder", 1400, 1400, 1450, 1500, None, None)
    assert not _uncovered(base, [base, much_later], world, fps=30.0)
    alone = Move("orange cube", 574, 574, 890, 930, None, None)
    assert not _uncovered(alone, [alone, taken_off], world, fps=30.0)


def test_an_object_put_down_and_taken_again_under_the_hand_is_two_moves() -> None:
    """The tomato is put right of the chili and picked up again while the hand hovers over it
    (it is never seen there); the hand's 1.8 s stop on the way says where it stood.  (Seed
    3030's level3_16_vegetablesorting_1, clean, whole video: a cut re-encoded differs enough
    that the tomato is seen there.)"""
    objects = ("chili", "banana", "eggplant", "corn", "white bowl", "drawer", "tomato")
    a = _analyse(SYNTH / "put_down_under_the_hand_clean.mp4", objects)
    assert _steps(a) == [
        "pick('tomato')",
        "place('white bowl','into')",
        "pick('tomato')",
        "place('chili','right')",
        "pick('tomato')",
        "place('banana','right')",
        "pick('banana')",
        "place('corn','front')",
        "pick('tomato')",
        "place('white bowl','into')",
        "pick('tomato')",
        "place('corn','right')",
        "pick('tomato')",
        "place('white bowl','into')",
        "pick('tomato')",
        "place('chili','right')",
    ]
    hidden = a.planned[1].event
    assert isinstance(hidden, Move) and hidden.dst is not None
    assert hidden.dst.origin == "under-hand"


def test_the_drawer_opened_when_the_hand_pulled_it() -> None:
    """The arm hides the tray from before the open until after the banana is in it; the hand's
    pull (two stops over the drawer, the tray's travel apart) times the open before the banana's
    put-down, so the banana goes into the open drawer.  (Frames 490-739 of seed 3030's
    level3_13_vegetablesorting_1, clean.)"""
    objects = ("chili", "drawer", "carrot", "white bowl", "tomato", "banana", "eggplant")
    a = _analyse(SYNTH / "drawer_hidden_by_the_arm_clean.mp4", objects)
    (e,) = a.tracking.drawer_events
    assert e.op == "open" and e.timed_by == "hand"
    assert _steps(a) == ["open()", "pick('banana')", "place('drawer','into')"]


def test_an_object_taken_off_another_is_gone_when_the_one_below_shows() -> None:
    """The purple prism, put on the orange cube, is taken off and into the box as the last
    action: its place then shows the cube's top, which the cube's footprint (refreshed to what
    was visible under the prism) no longer covered — the cube as first confirmed does.  (Seed
    2027's level3_16_tabletopcleanup_1, clean, whole video.)"""
    objects = (
        "green cuboid",
        "red cylinder",
        "purple triangularprism",
        "drawer",
        "banana",
        "orange cube",
        "blue box",
    )
    a = _analyse(SYNTH / "top_taken_off_clean.mp4", objects)
    assert _steps(a) == [
        "pick('banana')",
        "place('red cylinder','right')",
        "pick('orange cube')",
        "place('red cylinder','left')",
        "pick('green cuboid')",
        "place('blue box','into')",
        "pick('red cylinder')",
        "place('blue box','into')",
        "pick('banana')",
        "place('orange cube','right')",
        "pick('purple triangularprism')",
        "place('orange cube','top')",
        "pick('red cylinder')",
        "place('banana','behind')",
        "pick('purple triangularprism')",
        "place('blue box','into')",
    ]


def test_an_object_put_down_so_near_that_its_places_overlap_moved() -> None:
    """The orange cube is put left of the hexagonal prism, so near where it stood that a quarter
    of its old place still shows orange: neither gone nor still there, until the orange beside
    it is found shifted by more than its size allows.  (Frames 290-419 of seed 7373's
    level3_10_blockmanipulation_1, complex.)"""
    objects = (
        "blue hexagonalprism",
        "green cuboid",
        "red cylinder",
        "purple triangularprism",
        "orange cube",
    )
    a = _analyse(SYNTH / "moved_nearby_complex.mp4", objects)
    assert _steps(a) == ["pick('orange cube')", "place('blue hexagonalprism','left')"]
    move = a.planned[0].event
    assert isinstance(move, Move) and move.dst is not None
    assert move.dst.origin == "moved-nearby"


def test_an_object_clear_above_a_block_in_the_picture_stands_behind_it() -> None:
    """The red cylinder put 10 cm behind the green cuboid measures only 6.4 cm from it on the
    table plane (less than *top* by distance allows), but its silhouette ends well above the
    cuboid's, with table between: behind, not on top.  The purple prism later put on the cuboid
    is on top.  (Seed 7373's level3_12_blockmanipulation_2, clean, whole video.)"""
    objects = ("orange cube", "purple triangularprism", "red cylinder", "green cuboid")
    a = _analyse(SYNTH / "behind_not_on_top_clean.mp4", objects)
    assert _steps(a) == [
        "pick('green cuboid')",
        "place('red cylinder','right')",
        "pick('purple triangularprism')",
        "place('orange cube','front')",
        "pick('red cylinder')",
        "place('green cuboid','behind')",
        "pick('red cylinder')",
        "place('orange cube','right')",
        "pick('purple triangularprism')",
        "place('green cuboid','top')",
        "pick('orange cube')",
        "place('red cylinder','right')",
    ]


def test_same_coloured_objects_handled_back_to_back_keep_their_names() -> None:
    """The corn is put left of the tomato; the hand, taking the banana next, hides the corn and
    carries the yellow banana past it (one merged yellow blob): the corn was not taken again, it
    shows up where it was put; and the yellow that shows up where the corn stood since before
    the banana was taken is not the banana.  (Seed 2027's level3_18_vegetablesorting_1, clean,
    whole video: the two were swapped from the ninth action on.)"""
    objects = ("chili", "corn", "tomato", "eggplant", "white bowl", "banana")
    a = _analyse(SYNTH / "same_colour_handed_back_to_back_clean.mp4", objects)
    assert _steps(a) == [
        "pick('tomato')",
        "place('white bowl','into')",
        "pick('tomato')",
        "place('banana','behind')",
        "pick('chili')",
        "place('white bowl','into')",
        "pick('corn')",
        "place('tomato','left')",
        "pick('banana')",
        "place('corn','front')",
        "pick('chili')",
        "place('white bowl','front')",
        "pick('chili')",
        "place('white bowl','into')",
        "pick('tomato')",
        "place('eggplant','front')",
        "pick('banana')",
        "place('tomato','left')",
    ]


def _spatial(video: Path, objects: tuple[str, ...], obj: str, ref: str, rel: Relation) -> Relation:
    """SpatialVerify's relation for the plan's (last) step moving ``obj`` to ``rel`` of ``ref``."""
    with open_video(video) as r:
        scene = Scene(r, objects, str(video))
        state = RunState()
        plan = vision.VisionGetPlan(state).get_plan(scene, [])
        steps = [p.step for p in plan.steps if p.step is not None]
        want = [str(a) for a in PlanStep.pick_place(obj, ref, rel, []).atomic()]
        # the last such step (an earlier one may move the object the same way)
        number, step = [
            (i + 1, s) for i, s in enumerate(steps) if [str(a) for a in s.atomic()] == want
        ][-1]
        res = vision.VisionSpatialVerify(state).verify(
            scene, [SpatialItem(number, step, step.frames[-1])]
        )
    out = res.verdicts[number].relation
    assert out is not None, res.verdicts[number].problems
    return out


def test_an_object_put_back_on_the_block_it_stood_on_is_on_top_of_it() -> None:
    """The spatial check measures a step against the plan's state before it, with the step's own
    object in the hand: a block the plan had the object on already is free to take it again.
    (Seed 4141's level1_4_blockmanipulation_1, complex, re-encoded at CRF 30: the prism is put
    down twice by the cuboid, the second time on it; the check called that *behind*, the block
    being "occupied" by the prism itself, and CorrectPlan took it.)"""
    objects = ("white bowl", "purple triangularprism", "green cuboid")
    video = SYNTH / "put_back_on_top_complex.mp4"
    got = _spatial(video, objects, "purple triangularprism", "green cuboid", Relation.TOP)
    assert got is Relation.TOP


def test_nothing_is_put_down_above_the_table() -> None:
    """The orange cube goes from beside the cuboid onto the hexagonal prism; on the way the
    forearm's orange, at the frame's top edge and two thirds above the table's far edge, stood
    still long enough to be taken for it put down there (0.96 m behind the table's centre), and
    the step became two.  (Seed 5252's level3_14_blockmanipulation_1, complex, re-encoded at
    CRF 30.)"""
    objects = ("blue hexagonalprism", "purple triangularprism", "orange cube", "red cylinder",
               "green cuboid")  # fmt: skip
    a = _analyse(SYNTH / "forearm_above_the_table_complex.mp4", objects)
    assert _steps(a)[-4:] == [
        "pick('green cuboid')",
        "place('orange cube','front')",
        "pick('orange cube')",
        "place('blue hexagonalprism','top')",
    ]


def test_an_object_that_vanished_behind_the_box_is_behind_it_for_the_spatial_check() -> None:
    """GetPlan saw the prism let go just behind the box's top edge (hidden by it, not in it);
    the spatial check must say the same, not *into*, or CorrectPlan turns the step into a
    wrong one.  (Seed 5252's level3_12_tabletopcleanup_2, complex, re-encoded at CRF 30.)"""
    objects = ("red cylinder", "blue box", "purple triangularprism", "green cuboid",
               "orange cube", "drawer")  # fmt: skip
    video = SYNTH / "vanished_behind_the_box_complex.mp4"
    got = _spatial(video, objects, "purple triangularprism", "blue box", Relation.BEHIND)
    assert got is Relation.BEHIND


def test_a_white_bowl_on_a_table_as_white_as_it_is_found_by_its_shading() -> None:
    """Exposure ×1.21 under a magenta cast clips the table to the bowl's own white: nothing on
    it is whiter than the table, and the top-hat's best fit was a speck of the cloth's pattern
    (132 px), so the cube put into the bowl was "left of" it.  The bowl's shaded walls — darker
    than the clipped table around them, and touching no coloured object — outline it.  (Seed
    4141's level2_7_tabletopcleanup_2, complex, re-encoded at CRF 30.)"""
    objects = ("drawer", "orange cube", "eggplant", "white bowl", "red cylinder")
    a = _analyse(SYNTH / "bowl_overexposed_complex.mp4", objects)
    assert any("white bowl: found by its shading" in n for n in a.tracking.notes)
    assert _steps(a) == [
        "pick('orange cube')",
        "place('eggplant','left')",
        "pick('orange cube')",
        "place('white bowl','into')",
        "pick('orange cube')",
        "place('drawer','into')",
        "close()",
    ]


def test_a_white_bowl_the_whiteness_finds_as_a_fragment_is_found_by_its_rim() -> None:
    """A lamp from one side under a two-tone checked cloth: the whiteness finds only a shaded
    sliver of the bowl's wall (422 px against 1322 in the clean video), whose centre is behind
    the bowl's, so the prism put into the bowl was "in front of" it (and at CRF 23, "behind the
    green cuboid").  The bowl's outline is an edge all round: the rim search puts its lit inside
    where the bowl is.  (Seed 6363's level1_3_tabletopcleanup_1, complex, re-encoded at CRF 23.)"""
    objects = ("purple triangularprism", "green cuboid", "white bowl", "blue hexagonalprism",
               "drawer")  # fmt: skip
    a = _analyse(SYNTH / "bowl_fragment_complex.mp4", objects)
    assert any("white bowl: found by its rim" in n for n in a.tracking.notes)
    assert _steps(a) == [
        "pick('purple triangularprism')",
        "place('white bowl','into')",
        "close()",
    ]
