"""The colour cast estimate: recovered from a table with objects on it, ignoring the objects,
the shadows and clipped pixels; grey world where no table is usable; bounded; and removing it
brings a cast frame's colours back to the uncast ones."""

from __future__ import annotations

import numpy as np
import pytest

from longvil.perception.colour import ColourCast, estimate_cast
from longvil.perception.config import HandConfig

MAX_GAIN = HandConfig().max_gain

H, W = 120, 200


def _scene() -> tuple[np.ndarray, np.ndarray]:
    """A light-grey table (with a soft shading gradient and noise), a shadow, and saturated
    objects covering a tenth of it."""
    rng = np.random.default_rng(1)
    img = np.empty((H, W, 3), np.float64)
    img[:] = 190.0 + np.linspace(-15, 15, W)[None, :, None]
    img += rng.normal(0, 2.0, img.shape)
    img[70:100, 20:60] *= 0.55  # a shadow
    img[30:50, 80:100] = (200, 30, 30)  # red block
    img[60:80, 120:150] = (40, 60, 210)  # blue block
    img[20:35, 150:170] = (60, 190, 50)  # green block
    table = np.zeros((H, W), bool)
    table[10:, :] = True
    return np.clip(img, 0, 255).astype(np.uint8), table


def _cast(img: np.ndarray, gains: tuple[float, float, float]) -> np.ndarray:
    return np.clip(img.astype(np.float64) * np.array(gains), 0, 255).astype(np.uint8)


@pytest.mark.parametrize(
    "gains", [(1.2, 1.0, 0.8), (0.8, 1.0, 1.2), (1.2, 1.0, 0.75), (1.0, 1.15, 1.0)]
)
def test_the_table_gives_the_cast(gains: tuple[float, float, float]) -> None:
    img, table = _scene()
    base = estimate_cast(img, table)
    est = estimate_cast(_cast(img, gains), table)
    assert est.source == "table (white patch)"
    rel = np.array(est.cast) / np.array(base.cast)
    want = np.array(gains) / np.mean(gains)
    assert rel / rel.mean() == pytest.approx(want, abs=0.015)
    # removing it: the red block's colour is back where it was without the cast
    fixed = est.apply(_cast(img, gains)).astype(float)
    ref = base.apply(img).astype(float)
    assert np.abs(fixed[35:45, 85:95] - ref[35:45, 85:95]).mean() < 12.0
    assert est.describe()["applied"] is True


def test_objects_and_shadows_do_not_move_the_estimate() -> None:
    img, table = _scene()
    bare = img.copy()
    bare[30:50, 80:100] = bare[30:50, 60:80]
    bare[60:80, 120:150] = bare[60:80, 90:120]
    bare[20:35, 150:170] = bare[20:35, 130:150]
    a, b = estimate_cast(img, table), estimate_cast(bare, table)
    assert a.gains == pytest.approx(b.gains, abs=0.01)


def test_a_neutral_table_is_left_alone() -> None:
    img = np.full((H, W, 3), 180, np.uint8)
    est = estimate_cast(img, np.ones((H, W), bool))
    assert not est.applied
    assert est.apply(img) is img


def test_grey_world_where_the_table_is_unusable() -> None:
    img, table = _scene()
    warm = _cast(img, (1.2, 1.0, 0.8))
    est = estimate_cast(warm, None)
    assert est.source == "grey world"
    r, _, b = est.cast
    assert r > 1.0 > b
    # a table clipped white says nothing about the light: grey world over what is not clipped
    clipped = warm.copy()
    clipped[table] = 255
    clipped[:10] = (200, 160, 130)
    assert estimate_cast(clipped, table).source == "grey world"


def test_gains_are_bounded_and_a_black_frame_has_no_cast() -> None:
    img = np.zeros((H, W, 3), np.uint8)
    img[..., 0] = 220
    img[..., 2] = 30
    est = estimate_cast(img, np.ones((H, W), bool))
    assert max(est.gains) <= MAX_GAIN + 1e-9 and min(est.gains) >= 1 / MAX_GAIN - 1e-9
    black = estimate_cast(np.zeros((H, W, 3), np.uint8), np.ones((H, W), bool))
    assert black.gains == (1.0, 1.0, 1.0) and not black.applied
    assert ColourCast.none().describe()["source"] == "none"


@pytest.mark.parametrize("gains", [(1.2, 1.0, 0.85), (0.85, 1.0, 1.2), (1.0, 0.85, 1.0)])
def test_clipped_highlights_stay_neutral_and_brighter_than_the_table(
    gains: tuple[float, float, float],
) -> None:
    """A white bowl brighter than the table clips in the channel the cast raises; dividing the
    cast out must not tint it the complementary colour (a warm cast made it cyan, and whiter than
    the table no more: seed 4141's level1_4_blockmanipulation_4, complex)."""
    img, table = _scene()
    img[12:28, 20:50] = 248  # the bowl's lit inside: near white before the cast
    cast = _cast(img, tuple(g * 1.05 for g in gains))  # over-exposed a little too
    est = estimate_cast(cast, table)
    fixed = est.apply(cast).astype(int)
    bowl = fixed[12:28, 20:50].reshape(-1, 3)
    assert (bowl.max(axis=1) - bowl.min(axis=1)).max() <= 2
    table_level = np.median(fixed[60:70, 100:120].reshape(-1, 3), axis=0)
    assert bowl.mean() > table_level.max() + 10
    assert est.ceiling == pytest.approx(255 * min(est.gains))
