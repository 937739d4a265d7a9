"""Perception building blocks: appearance from names, the table plane, detection and tracking on
real and rendered frames."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("cv2")

from longvil.domain import ObjectKind
from longvil.perception.analysis import analyse
from longvil.perception.objects import (
    appearance_from_name,
    circular_median_hue,
    color_word,
    hue_distance,
    learn,
    shape_word,
)
from longvil.perception.segment import Blob, blob_of
from longvil.perception.table import TablePlane, estimate_table_plane
from longvil.video.io import open_video
from tests.conftest import FIXTURES, SAMPLE_VIDEO


def test_colour_words_and_catalog_defaults() -> None:
    assert color_word("green cuboid") == "green"
    assert color_word("Purple Triangularprism") == "purple"
    assert color_word("carrot") == "orange"
    assert color_word("eggplant") == "purple"
    assert color_word("corn") == "yellow" and color_word("banana") == "yellow"
    assert color_word("white bowl") == "white"
    assert color_word("drawer") == "brown"
    assert color_word("gray mug") == "grey"
    assert shape_word("blue hexagonalprism") == "hexagonal prism"
    assert shape_word("chili") != shape_word("tomato")  # shape tells the red ones apart


def test_appearance_priors() -> None:
    blue = appearance_from_name("blue box")
    assert blue.chromatic and blue.hue is not None and abs(blue.hue - 110) < 15
    assert blue.static and blue.kind is ObjectKind.CONTAINER
    bowl = appearance_from_name("white bowl")
    assert not bowl.chromatic and bowl.static
    cube = appearance_from_name("orange cube")
    assert not cube.static and cube.kind is ObjectKind.BLOCK
    chili, tomato = appearance_from_name("chili"), appearance_from_name("tomato")
    assert chili.color == tomato.color == "red"
    # a chili is long and thin, a tomato round: their silhouettes differ
    assert chili.shape.image_aspect() > 1.5 * tomato.shape.image_aspect()


def test_learning_adapts_hue_and_keeps_the_wrap_at_red() -> None:
    red = appearance_from_name("red cylinder")
    pixels = np.array([[178, 200, 150], [1, 190, 140], [2, 210, 160], [179, 205, 155]] * 20,
                      dtype=np.uint8)  # fmt: skip
    learned = learn(red, pixels, 120.0)
    assert learned.learned and learned.area == 120.0
    assert learned.hue is not None and hue_distance(np.array([learned.hue]), 0.0)[0] < 3
    around_red = circular_median_hue(np.array([170, 175, 5, 10, 178], dtype=np.uint8))
    assert hue_distance(np.array([around_red]), 0.0)[0] <= 8  # across the wrap at 0 = 180


@settings(max_examples=80, deadline=None)
@given(
    x=st.floats(-0.6, 0.6),
    y=st.floats(-0.6, 0.3),
    z=st.floats(0.0, 0.08),
    pitch=st.floats(35.0, 75.0),
)
def test_table_plane_round_trip(x: float, y: float, z: float, pitch: float) -> None:
    plane = TablePlane.default(480, 270, pitch).with_scale(1.2)
    u, v = plane.to_image(x, y, z)
    if not (math.isfinite(u) and math.isfinite(v)):
        return
    x2, y2 = plane.to_table(u, v, z)
    assert math.isclose(x, x2, abs_tol=1e-6) and math.isclose(y, y2, abs_tol=1e-6)


@settings(max_examples=50, deadline=None)
@given(u=st.floats(20, 460), v=st.floats(150, 260), du=st.floats(1, 40), dv=st.floats(1, 40))
def test_front_is_nearer_the_camera_and_right_is_right(
    u: float, v: float, du: float, dv: float
) -> None:
    plane = TablePlane.default(480, 270)
    x0, y0 = plane.to_table(u, v)
    x1, _ = plane.to_table(u + du, v)
    _, y2 = plane.to_table(u, min(269.0, v + dv))
    assert x1 > x0  # further right in the picture is +x (right)
    assert y2 >= y0  # lower in the picture is nearer the camera: +y (front)


def test_table_plane_from_a_rendered_frame() -> None:
    with open_video(FIXTURES / "synthetic" / "level2_8_tabletopcleanup_2_clean.mp4") as r:
        rgb = r.read(0)
    plane, mask = estimate_table_plane(rgb)
    assert mask.mean() > 0.3  # the table covers much of the picture
    assert 30.0 < plane.pitch_deg < 80.0


def test_tracking_the_real_sample() -> None:
    """Each of the three moved objects has two rests; the hexagonal prism never moves."""
    if not SAMPLE_VIDEO.is_file():
        pytest.skip("sample video absent")
    objects = ("blue hexagonalprism", "green cuboid", "purple triangularprism", "red cylinder")
    with open_video(SAMPLE_VIDEO) as r:
        a = analyse(str(SAMPLE_VIDEO), r, objects, progress=False)
    tr = a.tracking
    assert len(tr.tracks["blue hexagonalprism"].rests) == 1
    for name in objects[1:]:
        assert [r.origin for r in tr.tracks[name].rests] == ["initial", "placed"], name
    moves = [p.event for p in a.planned]
    assert [getattr(m, "obj", None) for m in moves] == list(objects[1:])
    # the hand is seen over the object it picks: grasp before lift, put-down after
    for m in moves:
        assert m.start <= m.end
    assert all(p.judgement is not None and p.judgement.margin > 0.3 for p in a.planned)


def _square(x0: int, y0: int, side: int = 20) -> Blob:
    b = blob_of(np.ones((side, side), dtype=bool), x0, y0)
    assert b is not None
    return b


def test_a_place_seen_empty_with_the_hand_away_and_at_once_full_again_is_no_move() -> None:
    """A flicker of a silhouette (the carrot in the box under complex light) is no move; a
    departure the hand was at, or an object back only later or elsewhere, is."""
    from types import SimpleNamespace
    from typing import cast

    from longvil.perception.events import _flicker
    from longvil.perception.tracking import Departure, Rest, Tracking

    tr = cast(Tracking, SimpleNamespace(fps=30.0))
    a = Rest("carrot", 636, 640, _square(100, 100), _square(100, 100), "placed", end=772)
    back = Rest("carrot", 776, 780, _square(102, 103), _square(102, 103), "placed")
    assert _flicker(tr, Departure("carrot", 774, 564, a), back)  # touched at its pick-up
    assert _flicker(tr, Departure("carrot", 774, None, a), back)  # never touched
    assert not _flicker(tr, Departure("carrot", 774, 770, a), back)  # the hand was at it
    later = Rest("carrot", 840, 850, _square(102, 103), _square(102, 103), "placed")
    assert not _flicker(tr, Departure("carrot", 774, 564, a), later)
    moved = Rest("carrot", 776, 780, _square(125, 100), _square(125, 100), "placed")
    assert not _flicker(tr, Departure("carrot", 774, 564, a), moved)
