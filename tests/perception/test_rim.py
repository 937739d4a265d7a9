"""Finding a round container by its rim (perception/rim): the vectorised projections agree with
the table plane's own, and the search finds a bowl drawn on a patterned cloth whose whiteness
says nothing (the bowl as grey as the cloth, its inside half in shade)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from longvil.perception.config.scene import SCENE_DEFAULTS
from longvil.perception.objects import SHAPES
from longvil.perception.rim import find_rim, lit_inside, outline, project, unproject
from longvil.perception.table import TablePlane

cv2 = pytest.importorskip("cv2")

BOWL = SHAPES["bowl"]
#: where the relations read a bowl's centre
CENTRE_Z = SCENE_DEFAULTS.relations.bowl_centre_height_frac * BOWL.height
W, H = 480, 270


def _plane() -> TablePlane:
    return TablePlane.default(W, H, 50.0).with_scale(0.75)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-0.4, 0.4), st.floats(-0.9, -0.3), st.floats(0.0, 0.08), st.floats(35.0, 70.0)
)  # fmt: skip
def test_vectorised_projections_agree_with_the_plane(
    x: float, y: float, z: float, pitch: float
) -> None:
    plane = TablePlane.default(W, H, pitch).with_scale(0.8)
    u, v = project(plane, np.array([x]), np.array([y]), z)
    eu, ev = plane.to_image(x, y, z)
    assert u[0] == pytest.approx(eu, abs=1e-6) and v[0] == pytest.approx(ev, abs=1e-6)
    bx, by = unproject(plane, u, v, z)
    tx, ty = plane.to_table(float(u[0]), float(v[0]), z)
    assert bx[0] == pytest.approx(tx, abs=1e-6) and by[0] == pytest.approx(ty, abs=1e-6)
    assert bx[0] == pytest.approx(x, abs=1e-6) and by[0] == pytest.approx(y, abs=1e-6)


def _scene(plane: TablePlane, x: float, y: float, radius: float, seed: int) -> np.ndarray:
    """An HSV frame: a two-tone checked grey cloth with noise, and a bowl as grey as the light
    squares — its outer wall and the inside's far half a little darker, its rim a thin line."""
    rng = np.random.default_rng(seed)
    bgr = np.full((H, W, 3), 150, np.uint8)
    for i in range(0, W, 60):
        for j in range(0, H, 60):
            if (i // 60 + j // 60) % 2:
                bgr[j : j + 60, i : i + 60] = 185
    theta = np.linspace(0.0, 2 * np.pi, 96, endpoint=False)
    cx, cy = np.array([x]), np.array([y])
    u, v = outline(plane, cx, cy, radius, BOWL.height, 96)
    cv2.fillPoly(bgr, [np.round(np.stack([u[0], v[0]], 1)).astype(np.int32)], (170, 170, 170))
    ru, rv = project(plane, x + radius * np.cos(theta), y + radius * np.sin(theta), BOWL.height)
    rim = np.round(np.stack([ru, rv], 1)).astype(np.int32)
    cv2.fillPoly(bgr, [rim], (185, 185, 185))
    far = rim[rv <= np.median(rv)]
    cv2.fillPoly(bgr, [cv2.convexHull(far)], (160, 160, 160))
    cv2.polylines(bgr, [rim], True, (120, 120, 120), 1)
    noisy = bgr.astype(np.int16) + rng.normal(0, 3, bgr.shape).astype(np.int16)
    bgr = np.clip(noisy, 0, 255).astype(np.uint8)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)


@pytest.mark.parametrize(("x", "y", "seed"), [(-0.15, -0.5, 1), (0.12, -0.7, 2), (0.0, -0.4, 3)])
def test_a_bowl_as_grey_as_a_checked_cloth_is_found_by_its_outline(
    x: float, y: float, seed: int
) -> None:
    plane = _plane()
    radius = BOWL.width / 2
    hsv = _scene(plane, x, y, radius, seed)
    table = np.ones((H, W), bool)
    blocked = np.zeros((H, W), bool)
    fit = find_rim(hsv, table, blocked, plane, BOWL, CENTRE_Z, SCENE_DEFAULTS.rim)
    assert fit is not None
    assert abs(fit.x - x) < 0.01 and abs(fit.y - y) < 0.01  # within a centimetre
    assert fit.radius_m == pytest.approx(radius, rel=0.1)
    want = lit_inside(plane, x, y, radius, BOWL, CENTRE_Z, (H, W), 64)
    assert want is not None
    a, b = fit.blob.full_mask((H, W)), want.full_mask((H, W))
    assert (a & b).sum() / (a | b).sum() > 0.8


def test_no_rim_on_a_plain_cloth_and_none_through_a_blocked_place() -> None:
    plane = _plane()
    rng = np.random.default_rng(0)
    bgr = np.clip(150 + rng.normal(0, 3, (H, W, 3)), 0, 255).astype(np.uint8)
    hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)
    table = np.ones((H, W), bool)
    assert find_rim(hsv, table, np.zeros((H, W), bool), plane, BOWL, CENTRE_Z) is None
    # the bowl is there, but another object (or the hand) covers the place where it stands
    x, y = -0.1, -0.55
    hsv = _scene(plane, x, y, BOWL.width / 2, 4)
    blocked = np.zeros((H, W), bool)
    u, v = plane.to_image(x, y, BOWL.height / 2)
    blocked[int(v) - 40 : int(v) + 40, int(u) - 50 : int(u) + 50] = True
    fit = find_rim(hsv, table, blocked, plane, BOWL, CENTRE_Z)
    assert fit is None or abs(fit.x - x) > 0.03 or abs(fit.y - y) > 0.03
