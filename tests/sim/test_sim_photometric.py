"""``longvil synth --photometric``: the complex condition's white balance, light colour
temperature, exposure and camera gamma — drawn within their documented ranges, applied to the
rendered frames, recorded in the side file; clean videos unchanged, and nothing changes at all
without the option."""

from __future__ import annotations

import json
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
from numpy.typing import NDArray

from longvil.cli import main
from longvil.sim.photometric import (
    EXPOSURE_RANGE,
    GAMMA_RANGE,
    KELVIN_RANGE,
    WB_RANGE,
    Photometric,
    kelvin_rgb,
    sample_photometric,
)


def test_identity_changes_no_pixel() -> None:
    img = np.random.default_rng(0).integers(0, 256, (9, 11, 3), dtype=np.uint8)
    assert Photometric().identity
    assert Photometric().apply(img) is img
    lut = Photometric().lut()[0]
    assert np.array_equal(lut, np.repeat(np.arange(256, dtype=np.uint8)[:, None], 3, axis=1))


def test_white_balance_exposure_and_gamma_act_as_documented() -> None:
    grey = np.full((4, 4, 3), 128, dtype=np.uint8)
    out = Photometric(white_balance=(1.2, 1.0, 0.8)).apply(grey)[0, 0].astype(float)
    assert out.tolist() == pytest.approx([154, 128, 102], abs=1)
    # exposure in linear light: ×1.3 lifts a mid grey by 1.3^(1/2.2)
    brighter = Photometric(exposure=1.3).apply(grey)[0, 0, 0]
    assert brighter == pytest.approx(128 * 1.3 ** (1 / 2.2), abs=1)
    assert (
        Photometric(gamma=1.2).apply(grey)[0, 0, 0]
        < 128
        < Photometric(gamma=0.8).apply(grey)[0, 0, 0]
    )


def test_colour_temperature_follows_the_planckian_locus() -> None:
    assert kelvin_rgb(6500.0) == pytest.approx((1.0, 1.0, 1.0), abs=1e-9)
    r, g, b = kelvin_rgb(3500.0)
    assert r == 1.0 and r > g > b > 0.4
    r, g, b = kelvin_rgb(7500.0)
    assert b == 1.0 and r < 1.0


def test_draws_stay_within_their_ranges_and_reach_them() -> None:
    rng = np.random.default_rng(3)
    draws = [sample_photometric(rng) for _ in range(400)]
    wb = np.array([d.white_balance for d in draws])
    assert wb.min() >= 1 - WB_RANGE and wb.max() <= 1 + WB_RANGE
    assert wb.min() < 1 - 0.9 * WB_RANGE and wb.max() > 1 + 0.9 * WB_RANGE  # at least ±18 % seen
    ex = np.array([d.exposure for d in draws])
    assert ex.min() >= 1 - EXPOSURE_RANGE and ex.max() <= 1 + EXPOSURE_RANGE
    assert ex.min() < 1 - 0.9 * EXPOSURE_RANGE and ex.max() > 1 + 0.9 * EXPOSURE_RANGE
    ks = np.array([d.kelvin for d in draws])
    assert KELVIN_RANGE[0] <= ks.min() and ks.max() <= KELVIN_RANGE[1]
    gs = np.array([d.gamma for d in draws])
    assert GAMMA_RANGE[0] <= gs.min() and gs.max() <= GAMMA_RANGE[1]


def _frame(path: Path, i: int = 0) -> NDArray[np.uint8]:
    reader = imageio.get_reader(str(path))
    try:
        return np.asarray(reader.get_data(i))
    finally:
        reader.close()


@pytest.fixture(scope="module")
def two_benchmarks(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("photometric")
    roots = (base / "plain", base / "photometric")
    for root, extra in zip(roots, ([], ["--photometric"]), strict=True):
        args = ["synth", "--out", str(root), "--tasks", "1", "--seed", "21", "--levels", "1",
                "--size", "128x72", *extra]  # fmt: skip
        assert main(args) == 0
    return roots


@pytest.mark.slow
def test_clean_stays_clean_and_complex_carries_the_drawn_cast(
    two_benchmarks: tuple[Path, Path],
) -> None:
    plain, photo = two_benchmarks
    (task_dir,) = (p.parent for p in plain.glob("level1/*/*.json") if p.stem == p.parent.name)
    other = photo / task_dir.relative_to(plain)
    name = task_dir.name
    # clean: the same pixels with or without the option
    assert np.array_equal(
        _frame(task_dir / f"{name}_clean.mp4"), _frame(other / f"{name}_clean.mp4")
    )
    # complex: the same scene, with the drawn camera response on top
    side = json.loads((other / f"{name}_complex.dwells.json").read_text())
    drawn = side["camera"]["photometric"]
    plain_side = json.loads((task_dir / f"{name}_complex.dwells.json").read_text())
    assert "photometric" not in plain_side["camera"]
    assert {k: v for k, v in side["camera"].items() if k != "photometric"} == plain_side["camera"]
    assert side["dwells"] == plain_side["dwells"]
    a = _frame(task_dir / f"{name}_complex.mp4").astype(np.float64)
    b = _frame(other / f"{name}_complex.mp4").astype(np.float64)
    assert float(np.abs(a - b).mean()) > 5.0  # a visible change, not noise
    assert all(abs(g - 1.0) <= WB_RANGE for g in drawn["white_balance"])
    assert abs(drawn["exposure"] - 1.0) <= EXPOSURE_RANGE
    manifest = json.loads((photo / "synth_manifest.json").read_text())
    assert manifest["photometric"] is True
    assert "photometric" not in json.loads((plain / "synth_manifest.json").read_text())
