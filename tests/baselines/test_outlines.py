"""The visual-prompt providers: colour outlines on rendered scenes and the real sample video."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from longvil.baselines.outlines import (
    ColourOutlines,
    NoOutlines,
    ObjectOutlines,
    draw_outlines,
    get_outlines,
    register_outline_provider,
)
from longvil.errors import ConfigError
from tests.agent.support import VIDEO

# RGB colours of LongVILBench-like objects, and a skin tone that must not count as one
RED, GREEN, BLUE, PURPLE, SKIN = (
    (210, 30, 30),
    (90, 190, 40),
    (60, 90, 220),
    (120, 40, 160),
    (205, 160, 135),
)


class Frames:
    def __init__(self, frames: list[np.ndarray]) -> None:
        self.frames = frames
        self.fps = 30.0
        self.frame_count = len(frames)

    def read(self, index: int) -> np.ndarray:
        return self.frames[index]


def scene(positions: dict[tuple[int, int, int], tuple[int, int]], arm: bool = True) -> np.ndarray:
    img = np.full((360, 640, 3), 225, np.uint8)  # a pale grey table
    if arm:
        cv2.rectangle(img, (300, 0), (360, 200), SKIN, -1)
    for colour, (x, y) in positions.items():
        cv2.rectangle(img, (x - 12, y - 10), (x + 12, y + 10), colour, -1)
    return img


def test_ids_follow_the_objects_across_frames() -> None:
    start = {RED: (100, 100), GREEN: (200, 250), BLUE: (400, 120), PURPLE: (520, 280)}
    moved = {**start, GREEN: (330, 210)}  # the green block is carried near the arm
    stacked = {**moved, RED: (400, 100)}  # red put against blue: two colours, two outlines
    frames = Frames([scene(start, arm=False), scene(moved), scene(stacked)])
    res = ColourOutlines().outline(frames, [0, 1, 2], ["red", "green", "blue", "purple"])
    first = {o.object_id: o.centroid for o in res[0]}
    assert sorted(first) == [0, 1, 2, 3]  # left to right
    assert [round(first[i][0]) for i in range(4)] == [100, 200, 400, 520]
    for k in (1, 2):
        assert len(res[k]) == 4, res[k]  # the skin-coloured arm is not an object
    by_id = {o.object_id: o.centroid for o in res[2]}
    assert round(by_id[1][0]) == 330 and round(by_id[0][0]) == 400  # green and red kept their IDs


def test_draw_outlines_marks_only_the_objects() -> None:
    img = scene({RED: (100, 100), BLUE: (400, 120)}, arm=False)
    outlines = ColourOutlines().outline(Frames([img]), [0], [])[0]
    drawn = draw_outlines(img, outlines)
    changed = np.abs(drawn.astype(int) - img.astype(int)).max(axis=2) > 40
    assert drawn is not img and (img == scene({RED: (100, 100), BLUE: (400, 120)}, arm=False)).all()
    ys, xs = np.nonzero(changed)
    assert 100 < changed.sum() < 5000
    assert xs.min() >= 80 and xs.max() <= 425 and ys.max() <= 140  # near the two objects


@pytest.mark.skipif(not VIDEO.is_file(), reason="../shared sample video absent")
def test_real_video_four_blocks_stable_ids() -> None:
    from longvil.agent.frames import open_frames

    with open_frames(VIDEO) as reader:
        res = ColourOutlines().outline(reader, [0, 43, 75, 169, 255], [])
    assert len(res[0]) == 4
    hues = {o.object_id: o.hue for o in res[0]}
    for k in (75, 169, 255):
        assert {o.object_id for o in res[k]} == {0, 1, 2, 3}
        for o in res[k]:
            assert abs(o.hue - hues[o.object_id]) < 8  # the same object under the same ID


def test_registry() -> None:
    assert isinstance(get_outlines("colour"), ObjectOutlines)
    assert get_outlines("none").outline(Frames([scene({})]), [0], []) == {0: []}
    with pytest.raises(ConfigError, match=r"unknown outline provider 'sam2'.*colour"):
        get_outlines("sam2")
    register_outline_provider("broken", "longvil.nonesuch:Thing")
    with pytest.raises(ConfigError, match="not available"):
        get_outlines("broken")
    register_outline_provider("mine", NoOutlines)
    assert get_outlines("mine").name == "none"
