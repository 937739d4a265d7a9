"""Rendering: the viewpoint convention (front = lower, left = left), sizes, skin, conditions."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from numpy.typing import NDArray

from longvil.domain import Relation
from longvil.sim._pybullet import pb
from longvil.sim.catalog import SPECS
from longvil.sim.demonstrator import FrameState
from longvil.sim.hand import HandPose, HandProxy
from longvil.sim.render import FrameRenderer, clean_condition, complex_condition, table_texture
from longvil.sim.scene import Scene, build_scene
from longvil.world.strict import RELATION_DISTANCE, StrictWorld

SIZE = (640, 360)


@pytest.fixture
def client() -> Iterator[int]:
    c = pb.connect(pb.DIRECT)
    yield c
    pb.disconnect(c)


def _state(scene: Scene, hand: HandPose | None = None) -> FrameState:
    objects = {n: scene.pose(n)[0] for n in scene.bodies}
    drawers = {n: scene.drawer_extension(n) for n in scene.drawers}
    return FrameState(hand, objects, drawers)


def _blobs(mask: NDArray[np.int32], scene: Scene) -> dict[str, tuple[float, float, int, int]]:
    """Per object: centroid (u, v) and bounding-box width, height in the (mirrored) image."""
    ids = mask & ((1 << 24) - 1)
    out = {}
    for name, body in scene.bodies.items():
        vs, us = np.nonzero((ids == body) & (mask >= 0))
        if us.size:
            out[name] = (
                float(us.mean()),
                float(vs.mean()),
                int(np.ptp(us)) + 1,
                int(np.ptp(vs)) + 1,
            )
    return out


def _skin(img: NDArray[np.uint8]) -> NDArray[np.bool_]:
    """The skin chromaticity locus issue B's tracker seeds its model with."""
    f = img.astype(np.float32)
    s = f.sum(axis=2)
    r, g = f[..., 0] / np.maximum(s, 1), f[..., 1] / np.maximum(s, 1)
    b = 1 - r - g
    return np.asarray(
        (s >= 100) & (r - g >= 0.035) & (g >= 0.26) & (g <= 0.37) & (b >= 0.1) & (r <= 0.62)
    )


def test_relations_read_the_way_the_rules_say(client: int) -> None:
    """A left of B and in front of C: A is left of B and lower than C in the picture."""
    b, c = (0.05, -0.45), (-0.05, -0.55)
    world = StrictWorld(["orange cube", "blue hexagonalprism", "red cylinder"],
                        {"orange cube": (0.3, -0.3), "blue hexagonalprism": b, "red cylinder": c})  # fmt: skip
    from longvil.domain import Action

    world.apply(Action.pick("orange cube"))
    world.apply(Action.place("blue hexagonalprism", Relation.LEFT))
    a = world.table_position("orange cube")
    assert a == pytest.approx((b[0] - RELATION_DISTANCE, b[1]))
    assert a[1] == pytest.approx(c[1] + RELATION_DISTANCE)  # ... and so in front of C
    positions = {"orange cube": a, "blue hexagonalprism": b, "red cylinder": c}
    scene = build_scene(client, positions)
    hand = HandProxy(client)
    cond = clean_condition(SIZE)
    rend = FrameRenderer(scene, hand, cond)
    img, mask = rend.render_full(_state(scene), cond.camera, segmentation=True)
    assert mask is not None
    blobs = _blobs(mask, scene)
    ua, va = blobs["orange cube"][:2]
    ub, _ = blobs["blue hexagonalprism"][:2]
    _, vc = blobs["red cylinder"][:2]
    assert ua < ub - 20, "left must be the image's left"
    assert va > vc + 20, "front must be nearer the camera: lower in the image"
    # The same from colour alone (what a vision backend sees), and from Camera.project.
    orange = (img[..., 0] > 200) & (img[..., 1] > 80) & (img[..., 1] < 170) & (img[..., 2] < 60)
    blue = (img[..., 2] > 150) & (img[..., 0] < 90)
    assert np.nonzero(orange)[1].mean() < np.nonzero(blue)[1].mean()
    for name, (x, y) in positions.items():
        u, v = cond.camera.project((x, y, SPECS[name].rest_z))
        assert (u, v) == pytest.approx(blobs[name][:2], abs=6)
    rend.close()


def test_objects_are_big_enough_even_far_away(client: int) -> None:
    movable = [n for n, s in SPECS.items() if s.movable]
    xs = np.linspace(-0.3, 0.3, len(movable))
    scene = build_scene(client, {n: (float(x), -0.71) for n, x in zip(movable, xs, strict=True)})
    cond = clean_condition(SIZE)
    rend = FrameRenderer(scene, HandProxy(client), cond)
    _, mask = rend.render_full(_state(scene), cond.camera, segmentation=True)
    assert mask is not None
    for name, (_, _, w, h) in _blobs(mask, scene).items():
        assert max(w, h) >= 25, (name, w, h)
    assert len(_blobs(mask, scene)) == len(movable)
    rend.close()


def test_hand_is_skin_coloured_large_and_comes_from_the_far_side(client: int) -> None:
    scene = build_scene(client, {"orange cube": (0.0, -0.45), "drawer": (0.28, -0.66)})
    hand = HandProxy(client)
    cond = clean_condition(SIZE)
    rend = FrameRenderer(scene, hand, cond)
    pose = HandPose((0.0, -0.49, 0.08), 0.95, 0.7, (-0.15, -1.06, 0.46))
    img, mask = rend.render_full(_state(scene, pose), cond.camera, segmentation=True)
    assert mask is not None
    ids = mask & ((1 << 24) - 1)
    arm = np.isin(ids, hand.bodies[:-1]) & (mask >= 0)  # everything but the sleeve
    assert arm.sum() > 2000
    skin = _skin(img)
    assert skin[arm].mean() > 0.9
    assert skin[~arm].mean() < 0.002  # the drawer, objects and table are not skin
    rgb = img[arm].astype(np.float64).mean(axis=0)
    assert np.all(np.abs(rgb - [224, 172, 140]) < 40), rgb
    palm = np.isin(ids, [hand.palm]) & (mask >= 0)
    assert np.ptp(np.nonzero(palm)[1]) + 1 >= 40  # a hand ≥ 40 px wide at 640×360
    rows = np.nonzero((np.isin(ids, hand.bodies)) & (mask >= 0))[0]
    assert rows.min() == 0, "the arm enters from the top of the picture"
    rend.close()


def test_complex_condition_varies_and_stays_off_skin(client: int) -> None:
    a, b = complex_condition(np.random.default_rng(1)), complex_condition(np.random.default_rng(2))
    assert a.camera != b.camera and a.lighting != b.lighting
    assert a.camera_at(0.0) != a.camera_at(0.5)  # slow drift
    clean = clean_condition()
    assert clean.camera_at(0.0) == clean.camera_at(1.0)
    for seed in range(12):
        tex = table_texture(seed, 64)
        assert _skin(tex).mean() == 0.0
    positions = {
        n: (float(x), -0.5)
        for n, x in zip(["tomato", "drawer", "banana"], [-0.2, 0.25, 0.0], strict=True)
    }
    scene = build_scene(client, positions)
    cond = complex_condition(np.random.default_rng(3), SIZE)
    rend = FrameRenderer(scene, HandProxy(client), cond)
    img = rend.sensor(rend.compose(_state(scene), cond.camera))
    assert _skin(img).mean() < 0.002
    assert img.std() > 5
    rend.close()


def test_layered_frames_match_full_renders(client: int) -> None:
    scene = build_scene(client, {"orange cube": (0.0, -0.45), "white bowl": (0.2, -0.5)})
    hand = HandProxy(client)
    cond = clean_condition((320, 180))
    rend = FrameRenderer(scene, hand, cond)
    still = _state(scene)
    full, _ = rend.render_full(still, cond.camera)
    layered = rend.compose(still, cond.camera)
    assert np.array_equal(full, layered)
    pose = HandPose((0.0, -0.49, 0.08), 0.95, 0.7, (-0.15, -1.06, 0.46))
    with_hand = rend.compose(_state(scene, pose), cond.camera)
    full_hand, _ = rend.render_full(_state(scene, pose), cond.camera)
    differs = np.abs(with_hand.astype(int) - full_hand.astype(int)).max(axis=2) > 40
    assert differs.mean() < 0.02  # only shadows are approximated
    assert _skin(with_hand).sum() > 200
    rend.close()
