"""The IK's free tilt of the approach axis (used by the executor's fallback paths)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from longvil.sim.kinematics import (
    Chain,
    axis_angle_matrix,
    load_chain,
    rotation_error,
    rpy_matrix,
    tilted_target,
    transform,
)
from longvil.sim.robot import (
    BASE_POSITION,
    BASE_YAW,
    HOME_Q,
    IK_POSITION_TOLERANCE,
    IK_ROTATION_TOLERANCE,
    JOINT4_UPPER,
    down_rotation,
    panda_urdf,
)


def _chain() -> Chain:
    chain = load_chain(
        panda_urdf(), "panda_grasptarget", transform(rpy_matrix(0.0, 0.0, BASE_YAW), BASE_POSITION)
    )
    chain.upper[3] = JOINT4_UPPER
    return chain


def _lean(rot: NDArray[np.float64]) -> float:
    return math.acos(max(-1.0, min(1.0, -float(rot[2, 2]))))


def test_tilted_target_follows_the_approach_axis_inside_the_cone_only() -> None:
    target = down_rotation((0.0, 1.0, 0.0))
    current = axis_angle_matrix((1.0, 0.0, 0.0), 0.2) @ target
    assert np.allclose(tilted_target(current, target, 0.0), target)
    inside = tilted_target(current, target, 0.3)
    assert np.allclose(inside[:, 2], current[:, 2])
    assert np.linalg.norm(rotation_error(current, inside)) < 1e-9
    capped = tilted_target(current, target, 0.05)
    assert math.isclose(_lean(capped), 0.05, abs_tol=1e-9)
    # a pure turn about the approach axis is never free
    turned = axis_angle_matrix((0.0, 0.0, 1.0), 0.3) @ target
    assert math.isclose(
        float(np.linalg.norm(rotation_error(turned, tilted_target(turned, target, 0.5)))), 0.3
    )


def test_a_pose_just_in_front_of_the_base_needs_the_hand_to_lean() -> None:
    """(−0.026, −0.777, 0.03), 17 cm in front of the base: upright misses by about 1 cm (seed 2,
    level3_11_vegetablesorting_1); leaning up to 15° reaches it, and the lean stays in the cone."""
    chain = _chain()
    p = (-0.026, -0.777, 0.03)
    rot = down_rotation((1.0, 0.0, 0.0))
    a = math.atan2(p[1] - BASE_POSITION[1], p[0] - BASE_POSITION[0]) - BASE_YAW
    seeds = [[a, -0.35, 0.0, -2.3, 0.0, 1.95, 0.785], [a, 0.3, 0.0, -1.9, 0.0, 2.2, 0.785]]
    tol = (IK_POSITION_TOLERANCE * 0.5, IK_ROTATION_TOLERANCE * 0.5)
    upright = chain.solve(p, rot, seeds, HOME_Q, *tol)
    assert not upright.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE)
    leaning = chain.solve(p, rot, seeds, HOME_Q, *tol, free_tilt=0.26)
    assert leaning.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE)
    tool = chain.forward(leaning.q)
    assert np.linalg.norm(tool[:3, 3] - np.asarray(p)) <= IK_POSITION_TOLERANCE
    assert 0.02 < _lean(tool[:3, :3]) <= 0.26 + IK_ROTATION_TOLERANCE
