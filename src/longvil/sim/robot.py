"""The old home of the simulated Panda, kept for scripts and tests that import from it.

The arm now lives in :mod:`longvil.sim.panda` (one module per concern) and implements the
:class:`longvil.robot.Robot` protocol; ``Robot`` here is :class:`~longvil.sim.panda.Panda`.
New code imports from those two.
"""

from longvil.robot import RobotFailure
from longvil.sim.panda import Panda, Target, Touch
from longvil.sim.panda.arm import (
    BASE_POSITION,
    BASE_YAW,
    FINGER_MAX,
    FINGER_TIP_BELOW_TCP,
    HOME_Q,
    JOINT4_UPPER,
    TIME_STEP,
)
from longvil.sim.panda.geometry import down_rotation, panda_urdf, yaw_of
from longvil.sim.panda.motion import IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE
from longvil.sim.panda.placement import DROP_CLEARANCE, DROP_OVER_RIM

Robot = Panda

__all__ = [
    "BASE_POSITION",
    "BASE_YAW",
    "DROP_CLEARANCE",
    "DROP_OVER_RIM",
    "FINGER_MAX",
    "FINGER_TIP_BELOW_TCP",
    "HOME_Q",
    "IK_POSITION_TOLERANCE",
    "IK_ROTATION_TOLERANCE",
    "JOINT4_UPPER",
    "TIME_STEP",
    "Panda",
    "Robot",
    "RobotFailure",
    "Target",
    "Touch",
    "down_rotation",
    "panda_urdf",
    "yaw_of",
]
