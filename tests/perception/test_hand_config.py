"""HandConfig: every threshold of the hand and colour modules is a documented field, a field
changed through the configuration changes what the code decides, and no tuned number is left
inline in those modules."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from longvil.perception import hand
from longvil.perception.colour import estimate_cast
from longvil.perception.config import HandConfig, VisionConfig
from longvil.perception.hand_model import Occluder, learn_hand_model
from longvil.perception.segment import OccluderParams, skin_mask, to_hsv
from tests.perception.literals import inline_numbers

SRC = Path(__file__).resolve().parents[2] / "src" / "longvil" / "perception"
MODULES = ("hand.py", "hand_keyframes.py", "segment.py", "colour.py", "hand_model.py")
#: named constants that are no thresholds: 8-connectivity, 8-bit levels, numerical guards of
#: a blob's measurements (fewest points for a covariance / a hull, variance floors)
GUARDS = frozenset(
    {
        "CONNECTIVITY",
        "MIN_COV_POINTS",
        "MIN_HULL_POINTS",
        "_VAR_FLOOR",
        "_VAR_MIN",
        "_MIN_POINTS",
        "LEVELS",
        "SAT_LEVELS",
    }
)


def test_every_field_is_documented() -> None:
    for name, f in HandConfig.model_fields.items():
        assert f.description and len(f.description) > 20, name
    assert VisionConfig().hand == HandConfig()


@pytest.mark.parametrize("module", MODULES)
def test_no_tuned_number_inline(module: str) -> None:
    found = inline_numbers(SRC / module, GUARDS)
    assert not found, "numbers to move into HandConfig:\n" + "\n".join(map(str, found))


def test_the_skin_range_comes_from_the_config() -> None:
    # an orange pixel of saturation 150: skin for the default range, not under a lower ceiling
    hsv = np.zeros((4, 4, 3), np.uint8)
    hsv[...] = (12, 150, 180)
    assert skin_mask(hsv).all()
    assert not skin_mask(hsv, HandConfig(skin_sat_max=140.0)).any()


def test_the_stop_radius_comes_from_the_config() -> None:
    # the hand drifts 20 px over 1.6 s: still for the default radius (12 px at 480), moving for 3
    tips = np.stack([np.linspace(100.0, 120.0, 25), np.full(25, 100.0)], axis=1)
    frames = [2 * i for i in range(25)]
    assert hand.stops(tips, frames, 30.0, 480, 0.8) == [(0, 24)]
    tight = HandConfig(stop_radius_share=3 / 480)
    assert hand.stops(tips, frames, 30.0, 480, 0.8, tight) == []


def test_the_least_correction_comes_from_the_config() -> None:
    img = np.full((40, 60, 3), 180, np.uint8)
    img[..., 0] = 184  # a 2 % red cast
    table = np.ones((40, 60), bool)
    assert estimate_cast(img, table).applied
    assert not estimate_cast(img, table, HandConfig(min_correction=0.05)).applied


def test_the_hand_colour_share_comes_from_the_config() -> None:
    # a 20×20 skin patch of which a quarter has the learned hand colour: no hand at the default
    # share (half), a hand when a fifth is enough
    rgb = np.full((270, 480, 3), 200, np.uint8)
    hsv0 = to_hsv(rgb)
    hsv = hsv0.copy()
    hsv[100:120, 100:120] = (12, 150, 200)  # skin for the prior, not the learned colour
    hsv[100:105, 100:120] = (11, 82, 200)  # the learned hand colour
    learned = learn_hand_model(np.tile(np.uint8([[11, 82, 200]]), (1000, 1)), None)
    for share, expected in ((0.5, 0), (0.2, 400)):
        cfg = HandConfig(min_hand_colour_share=share)
        occ = Occluder.start(rgb, hsv0, 30.0, OccluderParams(100, 4, cfg), 2)
        occ.model = learned
        assert occ.parts(hsv).core.sum() == expected


def test_adapt_off_keeps_the_prior() -> None:
    rgb = np.full((270, 480, 3), 200, np.uint8)
    occ = Occluder.start(rgb, to_hsv(rgb), 30.0, OccluderParams(100, 4, HandConfig(adapt=False)), 2)
    assert not occ.learning and occ.model.source == "prior"
