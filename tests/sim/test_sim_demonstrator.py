"""The demonstrator: minimum-jerk moves, dwells where the speed is minimal, objects in hand."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from longvil.bench.synth.sampler import sample_task
from longvil.domain import Action, Op, Relation
from longvil.sim._pybullet import pb
from longvil.sim.demonstrator import Demonstration, min_jerk, plan_demonstration
from longvil.sim.physical import PhysicalWorld
from longvil.sim.render import clean_condition


def _minima(speed: np.ndarray, sigma: float = 5.0, separation: int = 15) -> list[int]:
    """Local minima of the smoothed speed, kept greedily ``separation`` frames apart."""
    v = gaussian_filter1d(speed, sigma)
    mins = [i for i in range(1, len(v) - 1) if v[i] <= v[i - 1] and v[i] < v[i + 1]]
    kept: list[int] = []
    for m in mins:
        if not kept or m - kept[-1] >= separation:
            kept.append(m)
    return kept


def _pixel_speed(demo: Demonstration) -> np.ndarray:
    """Speed (pixels/frame) of the palm projected into the clean 640×360 picture."""
    pb.connect(pb.DIRECT)  # Camera.project uses PyBullet's matrix helpers
    cam = clean_condition().camera
    pts = np.array(
        [
            cam.project(f.hand.palm) if f.hand is not None else (math.nan, math.nan)
            for f in demo.frames
        ]
    )
    pb.disconnect()
    v = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    ok = np.isfinite(v)
    idx = np.arange(len(v))
    return np.interp(idx, idx[ok], v[ok])


def test_min_jerk_profile() -> None:
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == 1.0 and min_jerk(0.5) == pytest.approx(0.5)
    eps = 1e-4
    assert (min_jerk(eps) - min_jerk(0.0)) / eps < 1e-6
    assert (min_jerk(1.0) - min_jerk(1 - eps)) / eps < 1e-6
    xs = [min_jerk(t / 50) for t in range(51)]
    assert all(a < b for a, b in itertools.pairwise(xs))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_dwells_are_the_speed_minima(seed: int) -> None:
    task = sample_task(np.random.default_rng(seed), 2, "tabletopcleanup")
    demo = plan_demonstration(task.object_list, task.xy(), task.drawer_open, task.actions,
                              np.random.default_rng(seed), 30.0)  # fmt: skip
    n_dwells = sum(2 if a.op in (Op.OPEN, Op.CLOSE) else 1 for a in task.actions)
    assert len(demo.dwells) == n_dwells
    assert [d.kind for d in demo.dwells if d.action.startswith(("pick", "place"))] == [
        "grasp" if a.op is Op.PICK else "release"
        for a in task.actions
        if a.op in (Op.PICK, Op.PLACE)
    ]
    assert demo.frames[0].hand is None and demo.frames[-1].hand is None  # enters, then leaves
    track = demo.palm_track()
    for d in demo.dwells:
        assert 8 <= d.end - d.start + 1 <= 24  # 0.27–0.8 s at 30 fps
        still = track[d.start : d.end + 1]
        assert np.nanmax(np.linalg.norm(still - still[0], axis=1)) < 1e-9
    kf = _minima(_pixel_speed(demo))
    for d in demo.dwells:
        assert any(d.start - 5 <= k <= d.end + 5 for k in kf), (d, kf)


def test_held_objects_move_with_the_hand_and_land_where_planned() -> None:
    task = sample_task(np.random.default_rng(8), 2, "blockmanipulation")
    demo = plan_demonstration(task.object_list, task.xy(), task.drawer_open, task.actions,
                              np.random.default_rng(0), 30.0)  # fmt: skip
    world = PhysicalWorld(task.object_list, task.xy(), task.drawer_open)
    world.run(task.actions)
    final = demo.frames[-1].objects
    assert set(final) == set(world.poses())
    for name, pose in world.poses().items():
        assert final[name] == pytest.approx(pose, abs=1e-9), name
    carried = [f for f in demo.frames if f.carried is not None]
    assert carried
    for f in carried[:: max(1, len(carried) // 20)]:
        assert f.hand is not None and f.carried is not None
        x, y, z = f.objects[f.carried]
        px, py, pz = f.hand.palm
        assert math.dist((x, y), (px, py)) < 0.06 and pz > z  # under the palm
    picks = [d for d in demo.dwells if d.kind == "grasp"]
    first = task.actions[0]
    assert first.op is Op.PICK and first.obj is not None
    # Nothing moves before the first grasp.
    assert demo.frames[picks[0].start].objects == demo.frames[0].objects


def test_timing_differs_per_video() -> None:
    task = sample_task(np.random.default_rng(4), 1, "vegetablesorting", length=4)
    a = plan_demonstration(task.object_list, task.xy(), task.drawer_open, task.actions,
                           np.random.default_rng(1))  # fmt: skip
    b = plan_demonstration(task.object_list, task.xy(), task.drawer_open, task.actions,
                           np.random.default_rng(2))  # fmt: skip
    assert [d.start for d in a.dwells] != [d.start for d in b.dwells]
    assert a.timing != b.timing


def test_the_drawer_is_pulled_by_its_handle() -> None:
    positions = {"drawer": (0.28, -0.66), "orange cube": (-0.1, -0.45)}
    actions = [
        Action.open(),
        Action.pick("orange cube"),
        Action.place("drawer", Relation.INTO),
        Action.close(),
    ]
    demo = plan_demonstration(list(positions), positions, False, actions, np.random.default_rng(3))
    ext = np.array([f.drawers["drawer"] for f in demo.frames])
    assert ext[0] == 0.0 and ext.max() == pytest.approx(0.12) and ext[-1] == 0.0
    opening = [d for d in demo.dwells if d.action == "open()"]
    assert [d.kind for d in opening] == ["grasp", "release"]
    assert ext[opening[0].end] == 0.0 and ext[opening[1].start] == pytest.approx(0.12)
    # The hand holds the handle while the tray moves.
    moving = [i for i in range(1, len(ext)) if ext[i] != ext[i - 1]]
    for i in moving:
        hand = demo.frames[i].hand
        assert hand is not None and abs(hand.palm[0] - 0.28) < 0.01
    # The cube in the tray rides back in with it.
    y_in = demo.frames[-1].objects["orange cube"][1]
    closing = [d for d in demo.dwells if d.action == "close()"]
    y_out = demo.frames[closing[0].start].objects["orange cube"][1]
    assert y_out - y_in == pytest.approx(0.12)
