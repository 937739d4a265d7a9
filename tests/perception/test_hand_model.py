"""The adaptive hand model: learned from the real sample's moving hand, it keeps the hand and
drops an orange object that the fixed skin range takes for hand; the named objects' colours are
never hand; what it learned reaches the tracking evidence."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from longvil.perception.config import HandConfig, VisionConfig
from longvil.perception.hand_model import HandModel, Occluder, learn_hand_model
from longvil.perception.segment import OccluderParams, skin_mask, to_hsv
from tests.conftest import SAMPLE_VIDEO, requires_shared_video

cv2 = pytest.importorskip("cv2")

Frame = np.ndarray[Any, np.dtype[np.uint8]]
#: an orange object's colour (OpenCV HSV) inside the fixed skin range (hue ≤ 24, saturation
#: 35–175) but more saturated than the sample's hand (hue 6–13, saturation 54–94)
ORANGE_HSV = (16, 150, 200)
HAND_FRAME = 60  # the hand over the table, well in view


def _hsv_px(*colours: tuple[int, int, int], n: int = 500) -> np.ndarray[Any, np.dtype[np.uint8]]:
    rng = np.random.default_rng(3)
    out = [np.asarray(c, np.int64) + rng.integers(-2, 3, size=(n, 3)) for c in colours]
    return np.clip(np.concatenate(out), 0, 255).astype(np.uint8)


def _rgb_of(hsv: tuple[int, int, int]) -> tuple[int, int, int]:
    px = cv2.cvtColor(np.asarray([[hsv]], np.uint8), cv2.COLOR_HSV2RGB)[0, 0]
    return int(px[0]), int(px[1]), int(px[2])


def test_the_prior_model_is_the_fixed_skin_range() -> None:
    rng = np.random.default_rng(0)
    hsv = rng.integers(0, 256, size=(60, 80, 3)).astype(np.uint8)
    hsv[..., 0] %= 180
    for cfg in (HandConfig(), HandConfig(skin_hue_max=12.0, skin_sat_min=60.0)):
        assert np.array_equal(HandModel.prior(cfg).mask(hsv), skin_mask(hsv, cfg))


def test_too_few_samples_keep_the_prior() -> None:
    m = learn_hand_model(_hsv_px((10, 80, 120), n=10), None)
    assert m.source == "prior" and m.samples == 10


def test_an_objects_colour_inside_the_hand_range_is_not_hand() -> None:
    """A named object (an orange block) whose colour lies inside what the hand samples span
    (the moving region picked up the block it carried): its bins are the object's."""
    hand = _hsv_px((10, 80, 120), n=3000)
    carried = _hsv_px((18, 120, 180), n=150)  # the block, a sliver of the samples
    objects = _hsv_px((18, 120, 180), n=400)
    without = learn_hand_model(np.concatenate([hand, carried]), None)
    with_objects = learn_hand_model(np.concatenate([hand, carried]), objects)
    block = _hsv_px((18, 120, 180), n=50)
    assert without.share_of(block) > 0.9  # learned from the samples alone: hand
    assert with_objects.share_of(block) < 0.05
    assert with_objects.share_of(_hsv_px((10, 80, 120), n=200)) > 0.95
    assert with_objects.excluded_bins > 0 and with_objects.describe()["object_pixels"] == 400


def _sample_frames(last: int = 120) -> list[tuple[int, Frame]]:
    from longvil.perception.config import SceneConfig
    from longvil.perception.segment import downscale
    from longvil.video.io import open_video

    side = SceneConfig().analysis.max_side_px
    out: list[tuple[int, Frame]] = []
    with open_video(SAMPLE_VIDEO) as reader:
        for i, rgb in reader.every(2, lambda im: downscale(im, side)):
            if i > last:
                break
            out.append((i, rgb))
    return out


def _occluder(frames: list[tuple[int, Frame]], config: HandConfig) -> Occluder:
    from longvil.perception.colour import estimate_cast
    from longvil.perception.table import table_region

    first = frames[0][1]
    cast = estimate_cast(first, table_region(first), config)
    rgb0 = cast.apply(first)
    # the tracker's sizes at 480×270 (TrackingConfig's defaults): 259 px, grown by 4 px
    occ = Occluder.start(rgb0, to_hsv(rgb0), 30.0, OccluderParams(259, 4, config), 2)
    for i, rgb in frames[1:]:
        c = cast.apply(rgb)
        occ.observe(i, c, to_hsv(c))
    return occ


@requires_shared_video()
def test_an_orange_object_is_hand_for_the_fixed_range_not_for_the_learned_model() -> None:
    frames = _sample_frames()
    adapted = _occluder(frames, HandConfig())
    fixed = _occluder(frames, HandConfig(adapt=False))
    assert adapted.model.source == "motion" and fixed.model.source == "prior"
    assert adapted.model.centre_hsv is not None
    assert 4.0 <= adapted.model.centre_hsv[0] <= 16.0  # the sample's hand: hue ~11

    rgb = dict(frames)[HAND_FRAME].copy()
    hsv = to_hsv(rgb)
    hand_fixed = fixed.parts(hsv).core
    assert hand_fixed.sum() > 2000  # the hand is in view
    # an orange block on the table, in the corner furthest from the hand
    ys, xs = np.nonzero(hand_fixed)
    h, w = hand_fixed.shape
    x0 = 20 if xs.mean() > w / 2 else w - 50
    y0 = 20 if ys.mean() > h / 2 else h - 50
    block = np.zeros_like(hand_fixed)
    block[y0 : y0 + 30, x0 : x0 + 30] = True
    rgb[block] = _rgb_of(ORANGE_HSV)
    hsv = to_hsv(rgb)

    p_fixed, p_adapted = fixed.parts(hsv), adapted.parts(hsv)
    assert (p_fixed.core & block).sum() > 0.9 * block.sum()  # the fixed range: hand
    assert (p_adapted.core & block).sum() < 0.05 * block.sum()  # the learned model: not hand
    # ... and it still sees the hand
    kept = (p_adapted.core & hand_fixed).sum() / hand_fixed.sum()
    assert kept > 0.9, kept


@pytest.mark.slow
@requires_shared_video()
def test_the_learned_model_is_in_the_tracking_evidence() -> None:
    from longvil.perception.analysis import analyse
    from longvil.video.io import open_video

    objects = ("blue hexagonalprism", "green cuboid", "purple triangularprism", "red cylinder")
    with open_video(SAMPLE_VIDEO) as fr:
        a = analyse(str(SAMPLE_VIDEO), fr, objects, progress=False)
        off = analyse(
            str(SAMPLE_VIDEO),
            fr,
            objects,
            progress=False,
            config=VisionConfig(hand=HandConfig(adapt=False)),
        )
    rec = a.describe()["tracking"]
    assert "colour_cast" in rec
    hm = rec["hand_model"]
    assert hm["source"] == "motion" and hm["samples"] >= HandConfig().min_samples
    assert len(hm["frames"]) == HandConfig().learn_frames
    assert hm["object_pixels"] > 0 and 4.0 <= hm["centre_hsv"][0] <= 16.0
    assert off.describe()["tracking"]["hand_model"]["source"] == "prior"
