"""A Franka Emika Panda that runs the robot language on the PyBullet scene of a task.

**Where the arm stands.**  The Panda (``pybullet_data``'s ``franka_panda/panda.urdf``) is bolted to
the table's far edge, where the demonstrator stands: base at :data:`BASE_POSITION` =
(0, −0.95, 0.10), 10 cm above the table top (the table's far edge is y = −0.97), facing the
camera (+y).  A fixed arm cannot reach a
0.86 m × 0.64 m table top with a vertical gripper from outside it — the near row needs the base at
least ~0.2 m away, the front corners at most ~0.82 m — and y = −0.95 is the base line that reached
the most of the ~1600 distinct grasp, place, hover and handle poses of 180 synthetic tasks
(11 misses, all at the two front corners or hovering right in front of the base; see
``benchmarks/execute_gt.py``).  Moving the base trades near misses for far ones
(``benchmarks/execute_reach.py``: of 294 upright poses over the workspace, 56 missed at
(−0.95, 0.10), 58 at height 0, 68 at height 0.20, 77 at (−1.0, 0.05)), so the base stays; where
an upright path misses, the hand may lean up to :data:`TRANSIT_TILT` in transit (see
:meth:`Robot.move_tool`).  Poses still out of reach are reported as unreachable, never faked.

**The six functions** (:class:`Robot`):

* ``getpos(obj[, rel])`` → a :class:`Target`: where the *object* would be — its own centre
  (``pick``), or, for a place, the held object's centre on the table 0.10 m from the reference's
  table position along the relation's axis (the strict world's relation distance), resting on the
  top of the reference's stack (``top``), or on a free spot of a container's floor or an open
  drawer's tray (``into``; the spot leaves room for the fingers).  Heights come from the objects'
  sizes.  A target is evaluated again when ``moveto`` uses it, so it knows what is held.
* ``moveto(target)`` — up to a hover height that clears everything along the way, across, down:
  three straight tool paths, each turned into joint waypoints by inverse kinematics
  (:mod:`longvil.sim.kinematics`, tolerance :data:`IK_POSITION_TOLERANCE`) and run with
  minimum-jerk timing under position control, one physics step (1/240 s) at a time.  For a pick
  the tool goes to a grasp pose on the object (fingers across its narrow side); for a place, to
  the pose that holds the object :data:`DROP_CLEARANCE` above where it must rest.
* ``pick()`` — close the parallel gripper until it stalls; only when **both** fingers touch the
  object is a fixed constraint created between the hand and the object (PyBullet friction grasps
  slip; the constraint is the usual stand-in for a firm grasp, and it is made only for a grasp a
  real gripper would have).  Otherwise the grasp failed.
* ``place()`` — remove the constraint, open the fingers a little, let the object settle.  Into a
  container the fingers never reach in: the load, turned square to the walls, is let go of
  :data:`DROP_OVER_RIM` above the rim and drops in (:meth:`Robot._drop_lift`).
* ``open()`` / ``close()`` — grasp the drawer's handle (fingers on its two ends, the hand tilted
  away from the carcass), constrain it to the hand the same way, move the tool along the drawer's
  joint axis (+y out, −y in) by the tray's travel, let go and back off.

**Failures are results.**  An unreachable pose, a failed grasp, a drawer that did not follow or a
collision raise :class:`RobotFailure` (kind and reason); a collision is any contact of the arm's
links with anything, or of the hand, fingers or held object with something other than what the
step means to touch, pressing harder than :data:`COLLISION_FORCE` (:data:`FIXTURE_FORCE` on a
container's walls or the drawer); lighter touches are logged in
:attr:`Robot.touches`.  Every loop is bounded by a number of physics steps.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from longvil.domain import Relation
from longvil.sim._pybullet import pb
from longvil.sim.catalog import ARM_BASE_XY, TABLE_CENTRE, TABLE_HALF, Interior, ObjectSpec
from longvil.sim.grasp import Rect, finger_margin, finger_sides, fingers_clear, gripper_clear
from longvil.sim.kinematics import (
    Chain,
    Floats,
    IKResult,
    Mat,
    axis_angle_matrix,
    load_chain,
    rotation_error,
    rpy_matrix,
    transform,
)
from longvil.sim.physical import fits_interior, packs, rect_at, rects_overlap
from longvil.sim.scene import Scene
from longvil.world.strict import RELATION_DISTANCE

Vec3 = tuple[float, float, float]
FailureKind = Literal[
    "unreachable", "grasp", "collision", "drawer", "no_target", "not_held", "no_room", "timeout"
]

# -- the arm ----------------------------------------------------------------------------------

#: Base of the arm: on the table's far edge, centred, facing +y (see the module docstring).
BASE_POSITION: Vec3 = (*ARM_BASE_XY, 0.10)
BASE_YAW = math.pi / 2
TIME_STEP = 1.0 / 240.0

ARM_JOINTS = (0, 1, 2, 3, 4, 5, 6)
FINGER_JOINTS = (9, 10)
HAND_LINK = 8
TCP_LINK = 11  # panda_grasptarget: between the finger pads, 0.105 m below the flange
ARM_FORCES = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
#: the URDF allows joint 4 up to 0 rad; the real arm stops at −0.0698
JOINT4_UPPER = -0.0698

#: Finger geometry relative to the tool point (TCP): tips below it, pad thickness at the tip,
#: pad width, the hand body's lowest point above it, the widest opening per finger.
FINGER_TIP_BELOW_TCP = 0.007
FINGER_PAD = 0.014
FINGER_HALF_WIDTH = 0.0105
HAND_BOTTOM_ABOVE_TCP = 0.039
FINGER_MAX = 0.04
GRIP_FORCE = 20.0

#: Rest posture of the null-space pull and the arm's start: tool above the table's far middle.
HOME_Q: tuple[float, ...] = (0.0, -0.35, 0.0, -2.3, 0.0, 1.95, 0.785)

# -- motion -----------------------------------------------------------------------------------

IK_POSITION_TOLERANCE = 0.003  # m
IK_ROTATION_TOLERANCE = 0.03  # rad
WAYPOINT_SPACING = 0.01  # m between IK waypoints along a straight tool path
SPEED_TRAVEL = 0.28  # m/s, mean tool speed across
SPEED_APPROACH = 0.14  # m/s, mean tool speed up and down
SPEED_DRAWER = 0.1  # m/s, mean tool speed pulling or pushing the tray
JOINT_SPEED = 0.9  # rad/s, mean speed of the fastest joint
MIN_SEGMENT = 0.35  # s
SETTLE_STEPS = 90  # most steps to wait for the arm to reach the end of a path
HOVER_CLEARANCE = 0.045  # m between the lowest part of hand or load and the tallest obstacle
MIN_DESCENT = 0.06  # m: the last part of a move is always a vertical approach this long
DROP_DESCENT = 0.02  # m: ... a shorter one to a release over a container's rim
MAX_HOVER = 0.40  # m: tool height cap
#: how far a joint-space move may stray from the straight tool path it replaces, where the arm
#: cannot follow the line itself (up and down near objects; across, above everything)
DEVIATION_VERTICAL = 0.008
DEVIATION_ACROSS = 0.03
#: where neither will do (hovering close in front of the base, or far out): how far (rad) the
#: hand may lean from upright on its way up, across and at the top of a descent; the end of a
#: descent (a grasp or a release) is always upright.  Tried only where the upright paths fail.
TRANSIT_TILT = 0.26
#: a turn of the hand (rad) along a path beyond which the other way round is tried as well
LONG_TURN = 0.5

# -- grasping and placing ---------------------------------------------------------------------

GRASP_GAP = 0.011  # m between each open finger and the object before closing (at most)
GRASP_MIN_GAP = 0.002  # m: the narrowest approach gap tried where neighbours are close
#: m: where a neighbour limits the approach gap, the fingers open this much less than the
#: widest gap that clears it (the finger hulls and the object's pose are known to a mm or so)
GRASP_SLACK = 0.002
GRASP_DEPTH = 0.016  # m from the object's top down to the tool point (preferred)
GRASP_MIN_DEPTH = 0.008  # m: a grasp may move up to this close to the top to clear neighbours
GRASP_FLOOR = 0.010  # m: the tool point stays this far above what the object stands on
DROP_CLEARANCE = 0.004  # m: a placed object is released this far above its support
RELEASE_OPEN = 0.005  # m each finger opens to let go (less where neighbours are close)
#: how much higher an object may be let go of so the opening fingers clear what is beside it
RELEASE_LIFT_TABLE = 0.06
RELEASE_LIFT_CONTAINER = 0.08
#: an object put into a container is let go of with its lowest point this far above the
#: rim (and anything else within DROP_MARGIN of it), then drops in
DROP_OVER_RIM = 0.015
DROP_MARGIN = 0.02
#: per finger, how far the fingers open to let go of an object above a container
DROP_OPEN = 0.012
#: most steps to wait for a dropped object to come to rest
DROP_SETTLE_STEPS = 180
SPOT_STEP = 0.004
#: how many of the best spots in a container are checked for leaving room for later objects
LOOKAHEAD_SPOTS = 400
#: a spot in a container is roomy when the fingers have this approach gap beside the object
#: (the grasp's first pass wants 5 mm, and GRASP_SLACK to spare)
REGRASP_GAP = 0.007
#: tilts (rad) of the hand about its across axis tried for a grasp, level first
GRASP_TILTS = (0.0, 0.1, -0.1, 0.2, -0.2, 0.3, -0.3, 0.4, -0.4)
#: turns (rad) of the finger axis away from across the object, tried after the tilts; the pads
#: then close on the object's sides at an angle (its width along the turned axis must fit)
GRASP_YAWS = (0.0, 0.3, -0.3, 0.55, -0.55)
CONSTRAINT_FORCE = 300.0  # N, the grasp constraint's strength
CLOSE_STEPS = 240  # most steps to close the gripper
FINGER_STEPS = 120  # most steps to wait for the fingers to open
RELEASE_STEPS = 60
SETTLE_OBJECT_STEPS = 60
#: Handle grasp: hand tilted away from the carcass about the finger axis (world x).
HANDLE_TILT = 0.35
HANDLE_OFFSET: Vec3 = (0.0, 0.008, 0.004)
DRAWER_FRICTION = 1.5  # N, the tray's slide
ROLLING_FRICTION = 0.002  # m, rolling and spinning resistance of the objects
DRAWER_TOLERANCE = 0.015  # m: how close to fully open / closed the tray must end

# -- collisions -------------------------------------------------------------------------------

COLLISION_FORCE = 8.0  # N
#: Hand, fingers or the held object brushing a container (a bowl's or the box's wall, the
#: drawer's carcass or tray) is a collision only above this force: reaching into a bin, a
#: gripper grazes its walls, and the Panda's own contact detection defaults to about 20 N
#: (franka_ros' nominal Cartesian force thresholds).  Arm links touching anything, and hand or
#: load pressing on the other objects, keep :data:`COLLISION_FORCE`; a container shoved out of
#: place still shows in the read-back.
FIXTURE_FORCE = 20.0  # N

#: how far (and in what steps) an out-of-reach table placement may move towards the base
REACH_NUDGE_MAX = 0.025
REACH_NUDGE_STEP = 0.005
#: most nudged placements whose reach is checked (inverse kinematics) per round
NUDGE_TRIES = 6
#: a table release raised no more than this leaves the fingers room beside the object
PLACE_LIFT_ROOMY = 0.004
#: m: the room for the approach gap a table placement leaves beside an object that the program
#: picks up again (its first grasp pass wants 5 mm, and :data:`GRASP_SLACK` to spare)
REGRASP_ROOM = 0.007


class RobotFailure(Exception):
    """A step the arm could not carry out (a result of the program, not a crash)."""

    def __init__(self, kind: FailureKind, reason: str) -> None:
        self.kind = kind
        self.reason = reason
        super().__init__(reason)


@dataclass(frozen=True)
class Target:
    """Where ``getpos`` says an object goes: the object's centre ``position`` and yaw.

    ``obj``/``rel``: what was asked (``rel`` ``None`` = the object itself, for ``pick``);
    ``support``: what the placed object will rest on or in (``"table"``, an object, a container).
    """

    obj: str
    rel: Relation | None
    position: Vec3
    yaw: float
    support: str

    def to_json(self) -> dict[str, object]:
        return {
            "obj": self.obj,
            "rel": None if self.rel is None else self.rel.value,
            "position": [round(v, 4) for v in self.position],
            "support": self.support,
        }


@dataclass
class Grasp:
    obj: str
    constraint: int
    #: object pose in the tool frame (4x4), fixed while held
    tool_to_obj: Mat
    #: the object's orientation when it was picked up (it is put down the same way)
    rotation: Mat
    #: height of its centre over what it stood on (lying vegetables rest tilted, lower than
    #: their half height)
    rest_height: float


@dataclass
class Touch:
    """A contact the motion did not mean to make (collisions are the hard ones)."""

    step: str
    what: str
    other: str
    force: float

    def to_json(self) -> dict[str, object]:
        return {
            "step": self.step,
            "what": self.what,
            "other": self.other,
            "force": round(self.force, 2),
        }


def panda_urdf() -> Path:
    import pybullet_data

    return Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"


def _quat_of(rot: Mat) -> list[float]:
    """Quaternion (x, y, z, w) of a rotation matrix."""
    m = rot
    tr = float(m[0, 0] + m[1, 1] + m[2, 2])
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = (
            0.25 * s,
            (m[2, 1] - m[1, 2]) / s,
            (m[0, 2] - m[2, 0]) / s,
            (m[1, 0] - m[0, 1]) / s,
        )
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x, y, z = (
            (m[2, 1] - m[1, 2]) / s,
            0.25 * s,
            (m[0, 1] + m[1, 0]) / s,
            (m[0, 2] + m[2, 0]) / s,
        )
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x, y, z = (
            (m[0, 2] - m[2, 0]) / s,
            (m[0, 1] + m[1, 0]) / s,
            0.25 * s,
            (m[1, 2] + m[2, 1]) / s,
        )
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x, y, z = (
            (m[1, 0] - m[0, 1]) / s,
            (m[0, 2] + m[2, 0]) / s,
            (m[1, 2] + m[2, 1]) / s,
            0.25 * s,
        )
    return [float(x), float(y), float(z), float(w)]


def _matrix_of(quat: Floats) -> Mat:
    return np.asarray(pb.getMatrixFromQuaternion(list(quat)), dtype=np.float64).reshape(3, 3)


def pose_matrix(pos: Floats, quat: Floats) -> Mat:
    return transform(_matrix_of(quat), pos)


def down_rotation(finger_axis: Floats, tilt: float = 0.0) -> Mat:
    """Tool orientation pointing down, fingers closing along the horizontal ``finger_axis``,
    tilted by ``tilt`` about that axis (the hand leans towards ``z × finger_axis``)."""
    y = np.asarray(finger_axis, dtype=np.float64)
    y = y / np.linalg.norm(y)
    z = np.array([0.0, 0.0, -1.0])
    x = np.cross(y, z)
    rot = np.column_stack([x, y, z])
    if tilt:
        c, s = math.cos(tilt), math.sin(tilt)
        # rotation about the tool's own y axis
        rot = rot @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return rot


def _lean(rot: Mat) -> float:
    """Angle (rad) between the tool's approach axis and straight down."""
    return math.acos(max(-1.0, min(1.0, -float(rot[2, 2]))))


def yaw_of(rot: Mat) -> float:
    return math.atan2(float(rot[1, 0]), float(rot[0, 0]))


def collider_boxes(client: int, body: int, half: Floats | None = None) -> list[tuple[Rect, float]]:
    """World footprint (x0, y0, x1, y1) and top of each collision part of ``body``: boxes and
    cylinders exactly, a hull by the box of half extents ``half`` around its origin (PyBullet's
    own bounding boxes of hulls are centimetres too loose)."""
    out: list[tuple[Rect, float]] = []
    for link in range(-1, pb.getNumJoints(body, physicsClientId=client)):
        if link < 0:
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=client)
        else:
            s = pb.getLinkState(body, link, physicsClientId=client)
            pos, orn = s[0], s[1]
        frame = pose_matrix(pos, orn)
        for part in pb.getCollisionShapeData(body, link, physicsClientId=client):
            kind, dims = int(part[2]), part[3]
            if kind == pb.GEOM_BOX:
                half = np.asarray(dims[:3], dtype=np.float64) / 2
            elif kind == pb.GEOM_CYLINDER:
                half = np.array([dims[1], dims[1], dims[0] / 2])
            elif half is not None and link < 0:
                world = frame
                ext = np.abs(world[:3, :3]) @ np.asarray(half, dtype=np.float64)
                c = world[:3, 3]
                out.append(
                    (
                        (c[0] - ext[0], c[1] - ext[1], c[0] + ext[0], c[1] + ext[1]),
                        float(c[2] + ext[2]),
                    )
                )
                continue
            else:
                lo, hi = pb.getAABB(body, link, physicsClientId=client)
                out.append(((lo[0], lo[1], hi[0], hi[1]), float(hi[2])))
                continue
            local = pose_matrix(part[5], part[6])
            world = frame @ local
            ext = np.abs(world[:3, :3]) @ half
            c = world[:3, 3]
            out.append(
                ((c[0] - ext[0], c[1] - ext[1], c[0] + ext[0], c[1] + ext[1]), float(c[2] + ext[2]))
            )
    return out


def min_jerk(tau: float) -> tuple[float, float]:
    """Position and speed (per unit duration) of the minimum-jerk profile at τ ∈ [0, 1]."""
    t = min(max(tau, 0.0), 1.0)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    ds = 30 * t**2 - 60 * t**3 + 30 * t**4
    return s, ds


def _slerp(a: Mat, b: Mat, t: float, long_way: bool = False) -> Mat:
    """``a`` turned a fraction ``t`` of the way to ``b`` (``long_way``: the other way round the
    same axis, a full turn less)."""
    vec = rotation_error(a, b)
    ang = float(np.linalg.norm(vec))
    if ang < 1e-9:
        return a
    turn = ang - 2.0 * math.pi if long_way else ang
    out: Mat = axis_angle_matrix(vec / ang, turn * t) @ a
    return out


StepHook = Callable[["Robot"], None]


@dataclass
class Motion:
    """Counters of what the arm did."""

    steps: int = 0
    ik_solves: int = 0
    #: tool paths run leaning from upright or turning the long way (:meth:`Robot._line_fallback`)
    fallback_paths: int = 0

    @property
    def seconds(self) -> float:
        return self.steps * TIME_STEP


class Robot:
    """The Panda on a :class:`~longvil.sim.scene.Scene`; the six functions of the robot language.

    ``visual=False`` loads the arm without its (large) visual meshes, for runs that render nothing.
    ``on_step`` is called after every physics step (a video recorder hooks in here).
    """

    def __init__(
        self,
        scene: Scene,
        *,
        visual: bool = True,
        on_step: StepHook | None = None,
    ) -> None:
        self.scene = scene
        self.client = scene.client
        self.on_step = on_step
        flags = 0 if visual else pb.URDF_IGNORE_VISUAL_SHAPES
        pb.setTimeStep(TIME_STEP, physicsClientId=self.client)
        self.body = int(
            pb.loadURDF(
                str(panda_urdf()),
                list(BASE_POSITION),
                list(pb.getQuaternionFromEuler([0.0, 0.0, BASE_YAW])),
                useFixedBase=True,
                flags=flags,
                physicsClientId=self.client,
            )
        )
        self.chain: Chain = load_chain(
            panda_urdf(),
            "panda_grasptarget",
            transform(rpy_matrix(0.0, 0.0, BASE_YAW), BASE_POSITION),
        )
        self.chain.upper[3] = JOINT4_UPPER
        self.link_names = {
            j: pb.getJointInfo(self.body, j, physicsClientId=self.client)[12].decode()
            for j in range(pb.getNumJoints(self.body, physicsClientId=self.client))
        }
        self.link_names[-1] = "panda_link0"
        self.names = {b: n for n, b in scene.bodies.items()}
        #: containers and the drawer: walls a reaching hand may graze (:data:`FIXTURE_FORCE`)
        self._fixtures = {b for n, b in scene.bodies.items() if scene.specs[n].interior is not None}
        self.names[scene.table] = "table"
        if scene.floor is not None:
            self.names[scene.floor] = "floor"
        for d in scene.drawers.values():
            pb.setJointMotorControl2(
                d.body, d.joint, pb.VELOCITY_CONTROL, targetVelocity=0.0,
                force=DRAWER_FRICTION, physicsClientId=self.client,
            )  # fmt: skip
        self.held: Grasp | None = None
        self.at: Target | None = None
        self.motion = Motion()
        self.touches: list[Touch] = []
        self.warnings: list[str] = []
        #: containers that more objects will go into later in the program (set by the
        #: executor, which knows the program): these are packed like the sampler packs them
        self.pack: set[str] = set()
        #: the object now held is to be picked up again later (set by the executor)
        self.repick = False
        #: objects that are picked up after the current action (set by the executor)
        self.picked_later: set[str] = set()
        #: containers that an ``into`` later in the program fills further
        self.more_into: set[str] = set()
        #: container → the objects an ``into`` later in the program puts there
        self.later_into: dict[str, list[str]] = {}
        self._step_label = "start"
        self._allowed: set[tuple[int, int | None]] = set()
        self._released: set[tuple[int, int | None]] = set()
        self._finger_target = [FINGER_MAX, FINGER_MAX]
        self._finger_force = GRIP_FORCE
        self._dropping = False
        self._q_cmd = np.asarray(HOME_Q, dtype=np.float64)
        for j, v in zip(ARM_JOINTS, HOME_Q, strict=True):
            pb.resetJointState(self.body, j, v, physicsClientId=self.client)
        for j in FINGER_JOINTS:
            pb.resetJointState(self.body, j, FINGER_MAX, physicsClientId=self.client)
        for j in range(pb.getNumJoints(self.body, physicsClientId=self.client)):
            pb.changeDynamics(self.body, j, lateralFriction=1.0, physicsClientId=self.client)
        # real vegetables and blocks do not roll like ideal cylinders once let go of
        for body in scene.bodies.values():
            pb.changeDynamics(
                body, -1, rollingFriction=ROLLING_FRICTION, spinningFriction=ROLLING_FRICTION,
                physicsClientId=self.client,
            )  # fmt: skip

    time_step = TIME_STEP

    # -- state --------------------------------------------------------------------------------

    def q(self) -> NDArray[np.float64]:
        states = pb.getJointStates(self.body, list(ARM_JOINTS), physicsClientId=self.client)
        return np.array([s[0] for s in states], dtype=np.float64)

    def fingers(self) -> tuple[float, float]:
        a, b = pb.getJointStates(self.body, list(FINGER_JOINTS), physicsClientId=self.client)
        return float(a[0]), float(b[0])

    def tool_pose(self) -> Mat:
        """World pose (4x4) of the tool point, from the simulated arm."""
        s = pb.getLinkState(
            self.body, TCP_LINK, computeForwardKinematics=True, physicsClientId=self.client
        )
        return pose_matrix(s[4], s[5])

    def object_pose(self, name: str) -> Mat:
        pos, orn = pb.getBasePositionAndOrientation(
            self.scene.bodies[name], physicsClientId=self.client
        )
        return pose_matrix(pos, orn)

    def aabb(self, name: str) -> tuple[Vec3, Vec3]:
        """World bounding box of an object (:func:`~longvil.sim.readback.body_box`)."""
        from longvil.sim.readback import body_box

        return body_box(self.scene, name)

    def upright_box(self, name: str) -> tuple[Vec3, Vec3]:
        """The catalog box of an object around its centre, turned by its yaw only: what the
        fingers meet at the centre, and its footprint (a resting vegetable's tilt aside)."""
        pose = self.object_pose(name)
        hx, hy, hz = self.spec(name).half
        if abs(math.sin(yaw_of(pose[:3, :3]))) > math.sqrt(0.5):
            hx, hy = hy, hx
        x, y, z = (float(v) for v in pose[:3, 3])
        return (x - hx, y - hy, z - hz), (x + hx, y + hy, z + hz)

    def spec(self, name: str) -> ObjectSpec:
        return self.scene.specs[name]

    # -- physics ------------------------------------------------------------------------------

    def _command(self, q: Floats, dq: Floats | None = None) -> None:
        self._q_cmd = np.asarray(q, dtype=np.float64)
        kwargs: dict[str, object] = {}
        if dq is not None:
            kwargs["targetVelocities"] = list(dq)
        pb.setJointMotorControlArray(
            self.body,
            list(ARM_JOINTS),
            pb.POSITION_CONTROL,
            targetPositions=list(self._q_cmd),
            forces=list(ARM_FORCES),
            positionGains=[0.25] * 7,
            velocityGains=[1.0] * 7,
            physicsClientId=self.client,
            **kwargs,
        )

    def _command_fingers(self) -> None:
        pb.setJointMotorControlArray(
            self.body,
            list(FINGER_JOINTS),
            pb.POSITION_CONTROL,
            targetPositions=list(self._finger_target),
            forces=[self._finger_force] * 2,
            positionGains=[0.2] * 2,
            physicsClientId=self.client,
        )

    def step(self) -> None:
        """One physics step with the current commands, then the collision check."""
        self._command_fingers()
        pb.stepSimulation(physicsClientId=self.client)
        self.motion.steps += 1
        self._check_contacts()
        if self.on_step is not None:
            self.on_step(self)

    def wait(self, steps: int) -> None:
        for _ in range(steps):
            self.step()

    def _describe(self, body: int, link: int) -> str:
        name = self.names.get(body, f"body {body}")
        for dname, d in self.scene.drawers.items():
            if d.body == body:
                part = {-1: "carcass", d.tray_link: "tray", d.handle_link: "handle"}.get(
                    link, "link"
                )
                return f"{dname} {part}"
        return name

    def _check_contacts(self) -> None:
        held_body = self.scene.bodies[self.held.obj] if self.held is not None else None
        hits: list[tuple[str, str, float, bool, bool]] = []
        for c in pb.getContactPoints(bodyA=self.body, physicsClientId=self.client):
            other, link_a, link_b, force = int(c[2]), int(c[3]), int(c[4]), float(c[9])
            if (
                other == held_body
                or (other, link_b) in self._allowed
                or (other, None) in self._allowed
            ):
                continue
            arm_link = link_a < HAND_LINK
            hits.append(
                (
                    self.link_names.get(link_a, str(link_a)),
                    self._describe(other, link_b),
                    force,
                    arm_link,
                    other in self._fixtures,
                )
            )
        if held_body is not None and self.held is not None:
            for c in pb.getContactPoints(bodyA=held_body, physicsClientId=self.client):
                other, link_b, force = int(c[2]), int(c[4]), float(c[9])
                if (
                    other == self.body
                    or (other, link_b) in self._allowed
                    or (other, None) in self._allowed
                ):
                    continue
                hits.append(
                    (
                        f"the held {self.held.obj}",
                        self._describe(other, link_b),
                        force,
                        False,
                        other in self._fixtures,
                    )
                )
        for what, hit, force, hard, fixture in hits:
            if hard or force > (FIXTURE_FORCE if fixture else COLLISION_FORCE):
                raise RobotFailure(
                    "collision", f"{what} hit the {hit} ({force:.1f} N) during {self._step_label}"
                )
            if not self.touches or (
                self.touches[-1].what,
                self.touches[-1].other,
                self.touches[-1].step,
            ) != (
                what,
                hit,
                self._step_label,
            ):
                self.touches.append(Touch(self._step_label, what, hit, force))
            else:
                self.touches[-1].force = max(self.touches[-1].force, force)

    # -- kinematics ---------------------------------------------------------------------------

    def _seeds(self, q_now: NDArray[np.float64], position: Floats) -> list[list[float]]:
        a = math.atan2(position[1] - BASE_POSITION[1], position[0] - BASE_POSITION[0]) - BASE_YAW
        base = [list(q_now)]
        for q2, q4, q6 in (
            (-0.35, -2.3, 1.95),
            (0.3, -1.9, 2.2),
            (0.7, -1.2, 1.9),
            (-0.8, -2.8, 2.0),
        ):
            base.append([a, q2, 0.0, q4, 0.0, q6, 0.785])
        return base

    def solve(
        self,
        position: Floats,
        rotation: Mat,
        seed: NDArray[np.float64],
        thorough: bool = False,
        free_tilt: float = 0.0,
    ) -> IKResult:
        """IK for the tool from ``seed`` (the nearest posture); ``thorough`` also tries a few
        standard postures when that fails; ``free_tilt`` lets the approach axis lean that far."""
        self.motion.ik_solves += 1
        tol_p, tol_r = IK_POSITION_TOLERANCE * 0.5, IK_ROTATION_TOLERANCE * 0.5
        res = self.chain.solve(
            position, rotation, [list(seed)], HOME_Q, tol_p, tol_r, 60, free_tilt
        )
        if res.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE) or not thorough:
            return res
        self.motion.ik_solves += 1
        more = self.chain.solve(
            position, rotation, self._seeds(seed, position), HOME_Q, tol_p, tol_r
        )
        return more if more.position_error < res.position_error else res

    def _line(
        self,
        start: Mat,
        goal: Mat,
        q_start: NDArray[np.float64],
        what: str,
        tilt: tuple[float, float] = (0.0, 0.0),
        long_way: bool = False,
    ) -> list[NDArray[np.float64]]:
        """Joint waypoints along the straight tool path ``start`` → ``goal`` (orientation slerped,
        or turned the ``long_way`` round); ``tilt`` is how far the approach axis may lean from
        it at the start and at the end (interpolated in between)."""
        p0, p1 = start[:3, 3], goal[:3, 3]
        length = float(np.linalg.norm(p1 - p0))
        turn = float(np.linalg.norm(rotation_error(start[:3, :3], goal[:3, :3])))
        if long_way:
            turn = 2.0 * math.pi - turn
        n = max(1, math.ceil(max(length / WAYPOINT_SPACING, turn / 0.05)))
        qs = [q_start]
        q = q_start
        for i in range(1, n + 1):
            t = i / n
            pos = p0 + (p1 - p0) * t
            rot = _slerp(start[:3, :3], goal[:3, :3], t, long_way)
            res = self.solve(pos, rot, q, free_tilt=tilt[0] + (tilt[1] - tilt[0]) * t)
            if not res.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE):
                raise RobotFailure(
                    "unreachable",
                    f"{what}: the arm cannot reach ({pos[0]:+.3f}, {pos[1]:+.3f}, {pos[2]:+.3f}) "
                    f"(IK error {res.position_error * 1000:.0f} mm / {math.degrees(res.rotation_error):.0f}°, "
                    f"tolerance {IK_POSITION_TOLERANCE * 1000:.0f} mm / "
                    f"{math.degrees(IK_ROTATION_TOLERANCE):.0f}°)",
                )
            if np.abs(res.q - q).max() > 0.6:
                raise RobotFailure(
                    "unreachable",
                    f"{what}: no continuous arm motion through ({pos[0]:+.3f}, {pos[1]:+.3f}, "
                    f"{pos[2]:+.3f}) (the wrist would have to flip)",
                )
            q = res.q
            qs.append(q)
        return qs

    def run_path(self, qs: Sequence[NDArray[np.float64]], speed: float, length: float) -> None:
        """Follow joint waypoints with a minimum-jerk time law (bounded steps)."""
        if len(qs) < 2:
            return
        arr = np.asarray(qs)
        seg = np.abs(np.diff(arr, axis=0)).max(axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        total = float(cum[-1])
        duration = max(MIN_SEGMENT, length / speed, total / JOINT_SPEED)
        n_steps = max(2, math.ceil(duration / TIME_STEP))
        for k in range(1, n_steps + 1):
            s, ds = min_jerk(k / n_steps)
            u = s * total
            i = int(np.searchsorted(cum, u, side="right") - 1)
            i = min(max(i, 0), len(arr) - 2)
            w = 0.0 if cum[i + 1] == cum[i] else (u - cum[i]) / (cum[i + 1] - cum[i])
            q = arr[i] + (arr[i + 1] - arr[i]) * w
            direction = arr[i + 1] - arr[i]
            span = cum[i + 1] - cum[i]
            dq = direction / span * ds * total / duration if span > 0 else np.zeros(7)
            self._command(q, dq)
            self.step()
        self._command(arr[-1])
        for _ in range(SETTLE_STEPS):
            if float(np.abs(self.q() - arr[-1]).max()) < 0.002:
                break
            self.step()

    def _joint_line(
        self, start: Mat, goal: Mat, q_start: NDArray[np.float64], deviation: float
    ) -> list[NDArray[np.float64]] | None:
        """Straight in joint space to an IK solution of ``goal`` (any posture), if the tool then
        strays no more than ``deviation`` from the straight line (checked every 1/40)."""
        res = self.solve(goal[:3, 3], goal[:3, :3], q_start, thorough=True)
        if not res.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE):
            return None
        p0, p1 = start[:3, 3], goal[:3, 3]
        seg = p1 - p0
        length2 = float(seg @ seg)
        qs = [q_start + (res.q - q_start) * t for t in np.linspace(0.0, 1.0, 41)]
        for q in qs:
            p = self.chain.forward(q)[:3, 3]
            u = 0.0 if length2 == 0 else min(max(float((p - p0) @ seg) / length2, 0.0), 1.0)
            if float(np.linalg.norm(p - (p0 + u * seg))) > deviation:
                return None
        return qs

    def _line_fallback(
        self,
        start: Mat,
        goal: Mat,
        q0: NDArray[np.float64],
        what: str,
        tilt: tuple[float, float],
    ) -> list[NDArray[np.float64]] | None:
        """The straight tool path with the hand leaning up to ``tilt`` from upright, then (for
        a turn of the hand of more than :data:`LONG_TURN`) turning the other way round, which
        the wrist's last joint may have room for; ``None`` if neither works.  Logged."""
        turn = float(np.linalg.norm(rotation_error(start[:3, :3], goal[:3, :3])))
        tries = [(tilt, False)]
        if turn > LONG_TURN:
            tries += [((0.0, 0.0), True), (tilt, True)]
        for lean_max, long_way in tries:
            try:
                qs = self._line(start, goal, q0, what, lean_max, long_way)
            except RobotFailure:
                continue
            self.motion.fallback_paths += 1
            lean = max(_lean(self.chain.forward(q)[:3, :3]) for q in qs)
            how = []
            if long_way:
                how.append(
                    f"the hand turned {math.degrees(2 * math.pi - turn):.0f}° the long way round"
                )
            if lean > IK_ROTATION_TOLERANCE:
                how.append(f"the hand leant up to {math.degrees(lean):.0f}° from upright")
            self.warnings.append(
                f"{what}: {' and '.join(how) or 'a fallback path'} to stay in reach"
            )
            return qs
        return None

    def move_tool(
        self,
        goal: Mat,
        speed: float,
        what: str,
        deviation: float = 0.0,
        tilt: tuple[float, float] | None = None,
    ) -> None:
        """Move the tool along a straight line to ``goal``; where the arm cannot follow the
        line, a joint-space move whose tool path stays within ``deviation`` of it will do, and
        failing that, given ``tilt``, the same line with the hand leaning that far (at the
        start, at the end) from upright (:data:`TRANSIT_TILT`)."""
        self._step_label = what
        start = self.tool_pose()
        q0 = self.q()
        try:
            qs = self._line(start, goal, q0, what)
        except RobotFailure as exc:
            alt = self._joint_line(start, goal, q0, deviation) if deviation > 0 else None
            if alt is None and tilt is not None:
                alt = self._line_fallback(start, goal, q0, what, tilt)
            if alt is None:
                raise exc from None
            qs = alt
        self.run_path(qs, speed, float(np.linalg.norm(goal[:3, 3] - start[:3, 3])))

    # -- the scene ----------------------------------------------------------------------------

    def supports(self) -> dict[str, tuple[str, str | None]]:
        """Physical read-back of what each object rests on (see :mod:`longvil.sim.readback`)."""
        from longvil.sim.readback import read_supports

        return read_supports(self)

    def _stack_top(self, name: str, sup: dict[str, tuple[str, str | None]]) -> str:
        cur, seen = name, {name}
        while True:
            above = [o for o, (k, ref) in sup.items() if k == "on" and ref == cur and o not in seen]
            if not above:
                return cur
            cur = above[0]
            seen.add(cur)

    def _table_xy(self, name: str, sup: dict[str, tuple[str, str | None]]) -> tuple[float, float]:
        """The table position of ``name``: its own, or that of the stack / container it is in."""
        cur, seen = name, set()
        while cur not in seen:
            seen.add(cur)
            kind, ref = sup.get(cur, ("table", None))
            if kind not in ("on", "in") or ref is None or ref not in self.scene.bodies:
                break
            cur = ref
        p = self.object_pose(cur)[:3, 3]
        return float(p[0]), float(p[1])

    def _obstacle_top(
        self, p0: NDArray[np.float64], p1: NDArray[np.float64], margin: float = 0.09
    ) -> float:
        """Highest point of anything (the held object aside) near the straight path p0 → p1."""
        x0, x1 = min(p0[0], p1[0]) - margin, max(p0[0], p1[0]) + margin
        y0, y1 = min(p0[1], p1[1]) - margin, max(p0[1], p1[1]) + margin
        top = 0.0
        for name in self.scene.bodies:
            if self.held is not None and name == self.held.obj:
                continue
            lo, hi = self.aabb(name)
            if hi[0] < x0 or lo[0] > x1 or hi[1] < y0 or lo[1] > y1:
                continue
            top = max(top, hi[2])
        return top

    def _neighbours(self, exclude: set[str]) -> list[tuple[Rect, float]]:
        """Footprints and tops of the collision parts of every body but ``exclude``."""
        out: list[tuple[Rect, float]] = []
        for name, body in self.scene.bodies.items():
            if name not in exclude:
                out.extend(collider_boxes(self.client, body, self.spec(name).half))
        return out

    # -- targets ------------------------------------------------------------------------------

    def getpos(self, obj: str, rel: Relation | None = None) -> Target:
        """Where ``obj`` is (``rel`` None) or where the held object goes relative to it."""
        if obj not in self.scene.bodies:
            known = ", ".join(sorted(self.scene.bodies))
            raise RobotFailure(
                "no_target", f"getpos({obj!r}): no such object (the scene has: {known})"
            )
        pose = self.object_pose(obj)
        if rel is None:
            p = pose[:3, 3]
            return Target(
                obj, None, (float(p[0]), float(p[1]), float(p[2])), yaw_of(pose[:3, :3]), "itself"
            )
        held = self.held.obj if self.held is not None else None
        half_z = self.held.rest_height if self.held is not None else 0.02
        yaw = yaw_of(self.object_pose(held)[:3, :3]) if held is not None else 0.0
        sup = self.supports()
        if rel is Relation.TOP:
            top = self._stack_top(obj, sup)
            tp = self.object_pose(top)[:3, 3]
            _, hi = self.aabb(top)
            z = hi[2] + half_z + DROP_CLEARANCE
            return Target(obj, rel, (float(tp[0]), float(tp[1]), z), yaw, top)
        if rel is Relation.INTO:
            if self.spec(obj).interior is None:
                raise RobotFailure(
                    "no_target", f"getpos({obj!r},'into'): the {obj} is not a container"
                )
            spot = self._container_spot(obj, held)
            if spot is None:
                what = f"the {held}" if held else "anything"
                raise RobotFailure(
                    "no_room", f"getpos({obj!r},'into'): no room for {what} in the {obj}"
                )
            x, y, floor = spot
            return Target(obj, rel, (x, y, floor + half_z + DROP_CLEARANCE), yaw, obj)
        tx, ty = self._table_xy(obj, sup)
        dx, dy = rel.axis
        x, y = tx + RELATION_DISTANCE * dx, ty + RELATION_DISTANCE * dy
        return Target(obj, rel, (x, y, half_z + DROP_CLEARANCE), yaw, "table")

    def _container_spot(
        self, container: str, held: str | None
    ) -> tuple[float, float, float] | None:
        """A spot (world x, y, floor z) for the held object on ``container``'s usable floor.

        Its footprint must lie on the floor and clear what is inside already.  Of the spots that
        leave the fingers room (between walls, contents and, for the drawer, the carcass) to let
        go of it and pick it up again, the one nearest the wall and the far side wins, leaving
        room for more (the sampler packs containers the same way); without such a spot, the
        roomiest.
        """
        from longvil.sim.readback import interior_frame

        cx, cy, floor, _, interior = interior_frame(self.scene, container)
        offset = (0.0, 0.0)  # of the tool point from the held object's centre
        if held is not None:
            lo, hi = self.upright_box(held)
            half = ((hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2)
            centre = self.object_pose(held)[:3, 3]
            tool = self.tool_pose()
            # the load is turned square to the container before it is let go of
            turn = axis_angle_matrix((0.0, 0.0, 1.0), self._square_turn(container))
            grip = float(tool[2, 3]) - lo[2]
            tool[:3, :3] = turn @ tool[:3, :3]
            axis = tool[:3, 1]
            along_y = abs(axis[1]) >= abs(axis[0])
            off = turn @ (tool[:3, 3] - centre)
            offset = (float(off[0]), float(off[1]))
            reach = max(self.fingers())
        else:
            half, along_y, grip, reach = (0.02, 0.02), True, 0.02, 0.02
            tool = None
        tip = floor + DROP_CLEARANCE + grip - FINGER_TIP_BELOW_TCP
        sup = self.supports()
        taken: list[Rect] = []
        for other, (kind, ref) in sup.items():
            if kind == "in" and ref == container and other != held:
                a, b = self.upright_box(other)
                taken.append((a[0] - 0.003, a[1] - 0.003, b[0] + 0.003, b[1] + 0.003))
        obstacles = self._neighbours({held} if held is not None else set())
        # contents to be picked up again: the new object must leave their fingers room
        repicks: list[tuple[tuple[float, float], tuple[float, float], float, list[float]]] = []
        load_h = (hi[2] - lo[2]) if held is not None else 0.04
        for other, (kind, ref) in sup.items():
            if kind == "in" and ref == container and other in self.picked_later:
                a, b = self.upright_box(other)
                o_c = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
                o_h = ((b[0] - a[0]) / 2, (b[1] - a[1]) / 2)
                o_tip = a[2] + max(b[2] - a[2] - GRASP_DEPTH, GRASP_FLOOR) - FINGER_TIP_BELOW_TCP
                base = []
                for ax_y in (True, False):
                    across = o_h[1] if ax_y else o_h[0]
                    gap = min(REGRASP_GAP, FINGER_MAX - across)
                    if gap < GRASP_MIN_GAP:
                        base.append(-math.inf)
                        continue
                    sd = finger_sides(o_c, o_h, ax_y, obstacles)
                    base.append(finger_margin(sd, o_tip) - gap)
                repicks.append((o_c, o_h, o_tip, base))
        roomy: list[tuple[float, float, float, float]] = []
        tights: list[tuple[float, float, float]] = []
        packed_all: list[tuple[float, float, float]] = []  # the sampler's order, room or not
        n_x, n_y = int(interior.hx / SPOT_STEP), int(interior.hy / SPOT_STEP)
        for i in range(-n_x, n_x + 1):
            for j in range(-n_y, n_y + 1):
                dx, dy = i * SPOT_STEP, j * SPOT_STEP
                if not fits_interior(dx, dy, half, interior):
                    continue
                x, y = cx + dx, cy + dy
                r = rect_at(x, y, half)
                if any(rects_overlap(r, t) for t in taken):
                    continue
                key = (-round(math.hypot(dx, dy), 3), dy, dx)
                fingers_at = (x + offset[0], y + offset[1])
                margin = finger_margin(
                    finger_sides(fingers_at, (reach, reach), along_y, obstacles), tip
                )
                # room for the approach gap of a later grasp, not just for the fingers
                margin -= REGRASP_GAP
                if margin >= 0.0 and tool is not None:
                    # the hand above the fingers must clear the walls (the drawer's carcass) too
                    at = tool.copy()
                    at[:3, 3] = (fingers_at[0], fingers_at[1], tip + FINGER_TIP_BELOW_TCP)
                    if not gripper_clear(at, reach + REGRASP_GAP, obstacles):
                        margin = -1e-3
                if held is not None:
                    # or the fingers closing across its other side, at its centre
                    other_half = half[0] if along_y else half[1]
                    gap_b = min(REGRASP_GAP, FINGER_MAX - other_half)
                    if gap_b >= GRASP_MIN_GAP:
                        sides_b = finger_sides((x, y), half, not along_y, obstacles)
                        margin = max(margin, finger_margin(sides_b, tip) - gap_b)
                if repicks:
                    new_part = [(r, floor + load_h)]
                    for o_c, o_h, o_tip, base in repicks:
                        if max(base) < 0.0:
                            continue  # no room for its fingers wherever this one goes
                        best = -math.inf
                        for ax_y, m0 in zip((True, False), base, strict=True):
                            if m0 == -math.inf:
                                continue
                            across = o_h[1] if ax_y else o_h[0]
                            gap = min(REGRASP_GAP, FINGER_MAX - across)
                            sd = finger_sides(o_c, o_h, ax_y, new_part)
                            best = max(best, min(m0, finger_margin(sd, o_tip) - gap))
                        margin = min(margin, best)
                packed_all.append(key)
                if margin >= 0.0:
                    roomy.append((-round(math.hypot(dx, dy), 3), dy, dx, margin))
                else:
                    tights.append((margin, x, y))
        pack = container in self.pack
        order: list[tuple[float, float]] = []  # (dx, dy), best first
        if pack:
            # more is to go in: against the wall, far side first, as the sampler packs it; the
            # object is let go of higher where the fingers have no room beside it
            order = [(o[2], o[1]) for o in sorted(packed_all)]
        else:
            # like a person filling a box: against the wall, the far side first (room is left
            # for more), wherever the fingers still fit; an object to be picked up again when
            # nothing else goes in: the roomiest spot; without room for the fingers: the least
            # tight
            if self.repick and container not in self.more_into:
                roomy.sort(key=lambda r: (-round(r[3], 3), r[:3]))
            else:
                roomy.sort()
            order = [(r[2], r[1]) for r in roomy]
            order += [(t[1] - cx, t[2] - cy) for t in sorted(tights, reverse=True)]
        if not order:
            return None
        later = [
            o
            for o in self.later_into.get(container, [])
            if o != held and sup.get(o, ("", None)) != ("in", container)
        ]
        if later:
            # leave room for what the program puts in later (by footprint, squared)
            for dx, dy in order[:LOOKAHEAD_SPOTS]:
                mine = rect_at(cx + dx, cy + dy, half)
                if self._room_for(later, [*taken, mine], cx, cy, interior):
                    return (cx + dx, cy + dy, floor)
        dx, dy = order[0]
        return (cx + dx, cy + dy, floor)

    def _room_for(
        self, objs: Sequence[str], taken: list[Rect], cx: float, cy: float, interior: Interior
    ) -> bool:
        """Do ``objs`` all still fit (footprints, squared, 3 mm apart, packed outwards one by
        one)?"""
        return packs([self.spec(o).footprint for o in objs], taken, interior, 0.003, (cx, cy))

    def _obstacles(self, exclude: set[str]) -> list[tuple[Rect, float]]:
        """Collision parts of everything but ``exclude``, and the table top."""
        x, y = TABLE_CENTRE
        hx, hy, _ = TABLE_HALF
        return [*self._neighbours(exclude), ((x - hx, y - hy, x + hx, y + hy), -0.002)]

    def _grasp_search(
        self,
        half: tuple[float, float],
        half_across: float,
        centre: tuple[float, float],
        rot: Mat,
        lo_z: float,
        hi_z: float,
        obstacles: list[tuple[Rect, float]],
    ) -> tuple[Mat, float] | None:
        """The lowest grasp with the widest approach gap at hand orientation ``rot`` whose
        fingers and hand clear everything around; ``None`` when none does.  ``half``: the
        object's footprint (world axes), ``half_across``: its half extent along the fingers."""
        max_gap = min(GRASP_GAP, FINGER_MAX - half_across)
        if max_gap < GRASP_MIN_GAP:
            return None
        axis = rot[:3, 1]
        aligned = min(abs(axis[0]), abs(axis[1])) < math.sin(0.1)
        # walls along an axis-aligned finger axis are checked exactly; else by the finger points
        sides = (
            finger_sides(centre, half, abs(axis[1]) >= abs(axis[0]), obstacles)
            if aligned
            else ([], [])
        )
        z0 = max(hi_z - GRASP_DEPTH, lo_z + GRASP_FLOOR)
        z_top = max(z0, hi_z - GRASP_MIN_DEPTH)
        gaps = [float(g) for g in np.arange(max_gap, GRASP_MIN_GAP - 1e-9, -0.001)]
        for min_gap in (min(0.005, max_gap), GRASP_MIN_GAP):
            for z in np.arange(z0, z_top + 1e-9, 0.002):
                tool = transform(rot, (centre[0], centre[1], float(z)))
                tip = float(z) - FINGER_TIP_BELOW_TCP
                for gap in gaps:
                    if gap < min_gap - 1e-9:
                        break
                    if fingers_clear(sides, gap, tip) and gripper_clear(
                        tool, half_across + gap, obstacles
                    ):
                        if gap < max_gap - 1e-9:
                            # what is beside it sets the gap: keep some room on the outside
                            gap = max(gap - GRASP_SLACK, min(gap, GRASP_MIN_GAP + 0.001))
                        return tool, half_across + gap
        return None

    def _grasp_plans(self, obj: str) -> list[tuple[Mat, float]]:
        """Tool poses (and approach openings) to grasp ``obj``, best first.

        Fingers across the object's narrow side (or its other side, when that fits the
        gripper too); the hand level, else tilted about its across axis (the 0.21 m long hand
        then clears a tall neighbour), else with the finger axis turned a little; fingers and
        hand clear of everything around.  The plain level grasp closes the list as a last
        resort (if it does not clear, the collision check reports it).
        """
        pose = self.object_pose(obj)
        spec = self.spec(obj)
        rot_obj = pose[:3, :3]
        lo, hi = self.upright_box(obj)
        half = ((hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2)
        centre = (float(pose[0, 3]), float(pose[1, 3]))
        locals_ = [np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])]
        if spec.half[0] < spec.half[1]:
            locals_.reverse()
        obstacles = self._obstacles({obj})
        candidates: list[tuple[Mat, float]] = []  # (level rotation, half across)
        for local in locals_:
            axis = rot_obj @ local
            axis[2] = 0.0
            if np.linalg.norm(axis) < 1e-6:
                continue
            axis = axis / np.linalg.norm(axis)
            for yaw in GRASP_YAWS:
                turned = axis_angle_matrix((0.0, 0.0, 1.0), yaw) @ axis
                t_local = rot_obj.T @ turned
                half_across = spec.half[0] * abs(t_local[0]) + spec.half[1] * abs(t_local[1])
                if half_across + GRASP_MIN_GAP <= FINGER_MAX:
                    candidates.append((down_rotation(turned), half_across))
        if not candidates:
            raise RobotFailure(
                "grasp",
                f"the {obj} is {2 * min(spec.half[:2]):.3f} m across; the gripper opens "
                f"{2 * FINGER_MAX:.2f} m",
            )
        plans: list[tuple[Mat, float]] = []
        level = [c for c in candidates]
        for tilt in GRASP_TILTS:
            c, s = math.cos(tilt), math.sin(tilt)
            tilt_rot = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
            for rot, half_across in level:
                plan = self._grasp_search(
                    half, half_across, centre, rot @ tilt_rot, lo[2], hi[2], obstacles
                )
                if plan is not None:
                    plans.append(plan)
            if len(plans) >= 3:
                break
        rot, half_across = candidates[0]
        z = max(hi[2] - GRASP_DEPTH, lo[2] + GRASP_FLOOR)
        tool = transform(rot, (centre[0], centre[1], z))
        plans.append((tool, half_across + min(GRASP_GAP, FINGER_MAX - half_across)))
        return plans

    def _place_plan(self, target: Target) -> tuple[Mat, float, float]:
        """Tool pose to let go of the held object at ``target``, the release opening and how
        far it is raised for fingers, hand and load to clear everything there (``inf``: they
        do not clear): the object as it was picked
        up, over the target, raised (a drop) only as far as fingers and hand need to clear what
        is beside it (into a container: over its rim, :meth:`_drop_lift`)."""
        assert self.held is not None
        held = self.held.obj
        into = target.rel is Relation.INTO
        rotation = self.held.rotation
        if into:
            turn = self._square_turn(target.obj)
            rotation = axis_angle_matrix((0.0, 0.0, 1.0), turn) @ rotation
        goal_obj = transform(rotation, target.position)
        tool: Mat = goal_obj @ np.linalg.inv(self.held.tool_to_obj)
        axis = tool[:3, 1]
        along_y = abs(axis[1]) >= abs(axis[0])
        obstacles = self._obstacles({held})
        # the fingers as they are (an object is rarely held dead centre), around the tool point
        fingers = max(self.fingers())
        sides = finger_sides(tool[:2, 3], (fingers, fingers), along_y, obstacles)
        load_clear = into or self._load_clear(target, obstacles)
        lift = self._drop_lift(target, obstacles) if into else 0.0
        max_lift = lift + (RELEASE_LIFT_CONTAINER if into else RELEASE_LIFT_TABLE)
        if into and self.repick:
            # to be picked out again from where it is put: the hand reaches in for it then, so
            # it can now, and a low release keeps it where it was aimed (a dropped tomato
            # rolls); the lowest release whose fingers and hand clear wins
            lift = 0.0
        while lift <= max_lift + 1e-9:
            out = tool.copy()
            out[2, 3] += lift
            for opening in ((DROP_OPEN,) if into else ()) + (0.006, 0.005, 0.004, 0.003):
                tip = tool[2, 3] + lift - FINGER_TIP_BELOW_TCP
                if fingers_clear(sides, opening, tip) and gripper_clear(
                    out, fingers + opening, obstacles
                ):
                    return out, opening, lift if load_clear else math.inf
            lift += 0.002
        return tool, RELEASE_OPEN, math.inf

    def _square_turn(self, container: str) -> float:
        """The turn (rad, about the vertical) that squares the held object with a box-shaped
        container's walls (the nearest quarter turn); 0 for a bowl or with nothing held."""
        interior = self.spec(container).interior
        if self.held is None or interior is None or interior.round:
            return 0.0
        rel = yaw_of(self.held.rotation) - yaw_of(self.object_pose(container)[:3, :3])
        quarter = math.pi / 2
        return float(round(rel / quarter) * quarter - rel)

    def _load_clear(self, target: Target, obstacles: Sequence[tuple[Rect, float]]) -> bool:
        """Does the held object's footprint at a table ``target`` keep clear of everything
        standing there (its own support aside)?"""
        assert self.held is not None
        lo, hi = self.upright_box(self.held.obj)
        hx, hy = (hi[0] - lo[0]) / 2 + 0.002, (hi[1] - lo[1]) / 2 + 0.002
        x, y, _ = target.position
        area = (x - hx, y - hy, x + hx, y + hy)
        return not any(t > 0.0 and rects_overlap(area, r) for r, t in obstacles)

    def _drop_lift(self, target: Target, obstacles: Sequence[tuple[Rect, float]]) -> float:
        """How far above ``target`` an object put into a container is let go of: its lowest
        point :data:`DROP_OVER_RIM` above every wall (and content) within
        :data:`DROP_MARGIN` of its footprint there, so the fingers never reach into the
        container; the object drops onto the spot and settles (bin picking's usual release)."""
        assert self.held is not None
        lo, hi = self.upright_box(self.held.obj)
        centre = self.object_pose(self.held.obj)[:3, 3]
        box_lo, _ = self.aabb(self.held.obj)
        below = float(centre[2]) - box_lo[2]  # the held object's lowest point under its centre
        hx, hy = (hi[0] - lo[0]) / 2 + DROP_MARGIN, (hi[1] - lo[1]) / 2 + DROP_MARGIN
        x, y, z = target.position
        area = (x - hx, y - hy, x + hx, y + hy)
        top = max((t for r, t in obstacles if rects_overlap(area, r)), default=0.0)
        return max(0.0, top + DROP_OVER_RIM - (z - below))

    def _goal_choice(
        self, goal: Mat, what: str, pivot: Floats | None = None, ahead: Floats | None = None
    ) -> Mat:
        """``goal`` or its twin with the fingers swapped (the gripper is symmetric): whichever the
        arm reaches with the smaller turn of the wrist.  The twin turns the hand half a turn
        about its own axis, or, given a ``pivot``, about the vertical through it (a held object
        then lands on the same spot, turned round).  Given ``ahead`` (a move of the tool still
        to come from there, such as pulling the drawer's tray), one from which the arm also
        reaches the end of that move, hand unturned, comes first."""
        q_now = self.q()
        options = []
        best: IKResult | None = None
        flip = np.diag([-1.0, -1.0, 1.0])
        if pivot is None:
            twin = transform(goal[:3, :3] @ flip, goal[:3, 3])
        else:
            c = np.asarray(pivot, dtype=np.float64)
            twin = transform(flip @ goal[:3, :3], c + flip @ (goal[:3, 3] - c))
        for cand in (goal, twin):
            res = self.solve(cand[:3, 3], cand[:3, :3], q_now, thorough=True)
            if res.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE):
                cost = float(np.abs(res.q - q_now).max())
                if ahead is not None:
                    end = cand[:3, 3] + np.asarray(ahead, dtype=np.float64)
                    then = self.solve(end, cand[:3, :3], res.q)
                    if not then.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE):
                        cost += 10.0
                options.append((cost, cand))
            best = res if best is None or res.position_error < best.position_error else best
        if not options:
            p = goal[:3, 3]
            assert best is not None
            res = best
            raise RobotFailure(
                "unreachable",
                f"{what}: the arm cannot reach ({p[0]:+.3f}, {p[1]:+.3f}, {p[2]:+.3f}) "
                f"(IK error {res.position_error * 1000:.0f} mm, "
                f"tolerance {IK_POSITION_TOLERANCE * 1000:.0f} mm)",
            )
        return min(options, key=lambda o: o[0])[1]

    def _reachable_place(self, target: Target, label: str) -> tuple[Mat, float, Target]:
        """The place pose of ``target``.  A table placement whose fingers, hand or load would
        not clear what is beside it (a box wall next to a ``behind`` spot), or that the arm
        cannot reach (the front corners, at full stretch), may move by up to
        :data:`REACH_NUDGE_MAX` (half the benchmark's final-state tolerance) away from the
        reference along the relation's axis and towards the arm's base; the shift is logged
        in :attr:`warnings`.  Anything further is reported as unreachable (or, if it does not
        clear, by the collision check)."""
        goal, release, _ = self._place_plan(target)
        if target.support != "table":
            return goal, release, target
        p = np.asarray(target.position, dtype=np.float64)
        towards = np.array([BASE_POSITION[0] - p[0], BASE_POSITION[1] - p[1], 0.0])
        towards /= max(float(np.linalg.norm(towards)), 1e-9)
        away = np.zeros(3)
        if target.rel is not None and target.rel is not Relation.TOP:
            dx, dy = target.rel.axis
            away = np.array([float(dx), float(dy), 0.0])
        steps = np.arange(0.0, REACH_NUDGE_MAX + 1e-9, REACH_NUDGE_STEP)
        shifts = sorted(
            {
                (round(float(a), 4), round(float(b), 4))
                for a in (steps if away.any() else [0.0])
                for b in steps
                if float(np.linalg.norm(away * a + towards * b)) <= REACH_NUDGE_MAX + 1e-9
            },
            key=lambda ab: (float(np.linalg.norm(away * ab[0] + towards * ab[1])), ab),
        )
        first: RobotFailure | None = None
        reason = "out of reach at full stretch"
        again = self.held is not None and self.held.obj in self.picked_later
        if self._place_plan(target)[2] > PLACE_LIFT_ROOMY:
            reason = "to clear what is beside it"
        elif again and self._regrasp_margin(target) < REGRASP_ROOM:
            reason = "to leave the fingers room to pick it up again"
        plans = []
        for a, b in shifts:
            moved = Target(
                target.obj, target.rel,
                tuple(float(v) for v in p + away * a + towards * b),  # type: ignore[arg-type]
                target.yaw, target.support,
            )  # fmt: skip
            goal, release, lift = self._place_plan(moved)
            # fingers with room at the natural height first (the object can be picked up there
            # again; if it will be, with room for the approach gap of that grasp), then the
            # least raised release that clears, then (nearer the arm only) whatever is in reach
            tier = 0 if lift <= PLACE_LIFT_ROOMY else 2 if math.isfinite(lift) else 3
            key = lift if tier == 2 else 0.0
            if tier == 0 and again:
                margin = self._regrasp_margin(moved)
                if margin < REGRASP_ROOM:
                    tier, key = 1, -round(margin, 3)
            if tier == 3 and a > 0:
                continue
            plans.append((tier, key, a, b, goal, release, moved))
        plans.sort(key=lambda t: t[:2])
        tries: Counter[int] = Counter()
        tried: set[tuple[float, float]] = set()
        # each tier's first few, then (out of reach) every spot nearer the arm
        for i, (tier, _, a, b, goal, release, moved) in enumerate(
            plans + [pl for pl in plans if pl[2] == 0.0]
        ):
            if (a, b) in tried or (i < len(plans) and tries[tier] >= NUDGE_TRIES):
                continue
            tries[tier] += 1
            tried.add((a, b))
            try:
                self._goal_choice(goal, label, moved.position)
            except RobotFailure as exc:
                first = first or exc
                continue
            shift = float(np.linalg.norm(away * a + towards * b))
            if shift > 0:
                rel = target.rel.value if target.rel else ""
                self.warnings.append(
                    f"{label}: placed {shift * 1000:.0f} mm from getpos({target.obj!r},"
                    f"{rel!r}) ({reason})"
                )
            return goal, release, moved
        assert first is not None
        raise first

    def _regrasp_margin(self, target: Target) -> float:
        """The room the fingers would have to spare (for the approach gap) picking the held
        object up again where ``target`` puts it on the table: closing across it as they hold
        it now, tips at the grasp height (:func:`~longvil.sim.grasp.finger_margin`)."""
        assert self.held is not None
        held = self.held.obj
        lo, hi = self.upright_box(held)
        half = ((hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2)
        axis = self.tool_pose()[:3, 1]
        along_y = abs(axis[1]) >= abs(axis[0])
        height = hi[2] - lo[2]
        tip = max(height - GRASP_DEPTH, GRASP_FLOOR) - FINGER_TIP_BELOW_TCP
        x, y, _ = target.position
        sides = finger_sides((x, y), half, along_y, self._obstacles({held}))
        return finger_margin(sides, tip)

    def _first_reachable(self, plans: list[tuple[Mat, float]], what: str) -> tuple[Mat, float]:
        failure: RobotFailure | None = None
        for goal, opening in plans:
            try:
                return self._goal_choice(goal, what), opening
            except RobotFailure as exc:
                failure = failure or exc
        assert failure is not None
        raise failure

    # -- the six functions --------------------------------------------------------------------

    def moveto(self, target: Target, label: str = "moveto") -> None:
        """Hover, cross and descend to ``target`` (a grasp pose for a pick, a place pose else)."""
        self._step_label = label
        allow_down: set[tuple[int, int | None]] = set()
        self._release_open = RELEASE_OPEN
        self._dropping = target.rel is Relation.INTO and self.held is not None
        if target.rel is None:
            if self.held is not None and target.obj == self.held.obj:
                raise RobotFailure("no_target", f"{label}: the {target.obj} is in the gripper")
            try:
                plans = self._grasp_plans(target.obj)
            except RobotFailure as exc:
                raise RobotFailure(exc.kind, f"{label}: {exc.reason}") from None
            goal, opening = self._first_reachable(plans, label)
            allow_down = {(self.scene.bodies[target.obj], None)}
        elif self.held is not None:
            goal, self._release_open, target = self._reachable_place(target, label)
            opening = -1.0
        else:
            p = target.position
            goal = transform(down_rotation((0.0, 1.0, 0.0)), (p[0], p[1], p[2] + 0.05))
            opening = -1.0
        if target.rel is not None:
            pivot = target.position if self.held is not None else None
            goal = self._goal_choice(goal, label, pivot)
        self._travel(goal, label, opening, allow_down)
        self.at = target

    def _lowest_below_tool(self) -> float:
        """How far the lowest point of fingers or load hangs below the tool point."""
        below = FINGER_TIP_BELOW_TCP
        if self.held is not None:
            lo, _ = self.aabb(self.held.obj)
            below = max(below, float(self.tool_pose()[2, 3]) - lo[2])
        return below

    def _travel(
        self, goal: Mat, label: str, opening: float, allow_down: set[tuple[int, int | None]]
    ) -> None:
        start = self.tool_pose()
        p0, p1 = start[:3, 3], goal[:3, 3]
        below = self._lowest_below_tool()
        # a drop over a container's rim is already above everything there
        descent = DROP_DESCENT if self._dropping else MIN_DESCENT
        hover = max(
            p0[2],
            p1[2] + descent,
            self._obstacle_top(p0, p1) + HOVER_CLEARANCE + below,
        )
        hover = max(min(hover, MAX_HOVER), p1[2], p0[2])
        up = start.copy()
        up[2, 3] = hover
        across = goal.copy()
        across[2, 3] = hover
        # lifting off may brush what was just let go of (or what the load stood on)
        self._allowed = set(self._released)
        try:
            if hover - p0[2] > 1e-3:
                self.move_tool(
                    up, SPEED_APPROACH, f"{label} (up)", DEVIATION_VERTICAL, (0.0, TRANSIT_TILT)
                )
            self._allowed = set()
            self._released = set()
            if opening > 0:
                self._finger_target = [opening, opening]
            self.move_tool(
                across, SPEED_TRAVEL, f"{label} (across)", DEVIATION_ACROSS,
                (TRANSIT_TILT, TRANSIT_TILT),
            )  # fmt: skip
            if opening > 0:
                self._wait_fingers(opening)
            self._allowed = allow_down
            self.move_tool(
                goal, SPEED_APPROACH, f"{label} (down)", DEVIATION_VERTICAL, (TRANSIT_TILT, 0.0)
            )
        finally:
            self._allowed = set()

    def _wait_fingers(self, target: float) -> None:
        for _ in range(FINGER_STEPS):
            a, b = self.fingers()
            if abs(a - target) < 5e-4 and abs(b - target) < 5e-4:
                return
            self.step()

    def pick(self, label: str = "pick()") -> str:
        """Close the gripper on the object at the tool; constrain it once both fingers touch it."""
        self._step_label = label
        if self.held is not None:
            raise RobotFailure(
                "not_held", f"{label}: the gripper already holds the {self.held.obj}"
            )
        if self.at is None or self.at.rel is not None:
            raise RobotFailure("no_target", f"{label}: the arm was not moved to an object")
        obj = self.at.obj
        body = self.scene.bodies[obj]
        self._allowed = {(body, None)}
        try:
            self._close_on(body, None, f"the {obj}", label)
        finally:
            self._allowed = set()
        tool = self.tool_pose()
        hand = self._link_com(self.body, HAND_LINK)
        objp = self.object_pose(obj)
        below = [
            c
            for c in pb.getContactPoints(bodyA=body, physicsClientId=self.client)
            if int(c[2]) != self.body
        ]
        lowest = min((float(c[5][2]) for c in below), default=objp[2, 3] - self.spec(obj).half[2])
        cid = self._fix(HAND_LINK, hand, body, -1, objp)
        self.held = Grasp(
            obj, cid, np.linalg.inv(tool) @ objp, objp[:3, :3].copy(), float(objp[2, 3]) - lowest
        )
        # what it stood on or in may still touch it while it is lifted off
        self._released = {(int(c[2]), int(c[4])) for c in below}
        return obj

    def _link_com(self, body: int, link: int) -> Mat:
        """World pose of a link's inertial frame (PyBullet's constraint frames are relative to it)."""
        if link < 0:
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
            return pose_matrix(pos, orn)
        s = pb.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=self.client)
        return pose_matrix(s[0], s[1])

    def _fix(self, link: int, link_pose: Mat, child: int, child_link: int, child_pose: Mat) -> int:
        """A fixed constraint holding ``child`` where it is relative to the hand."""
        rel = np.linalg.inv(link_pose) @ child_pose
        cid = int(
            pb.createConstraint(
                self.body, link, child, child_link, pb.JOINT_FIXED, [0.0, 0.0, 0.0],
                list(rel[:3, 3]), [0.0, 0.0, 0.0], _quat_of(rel[:3, :3]), [0.0, 0.0, 0.0, 1.0],
                physicsClientId=self.client,
            )
        )  # fmt: skip
        pb.changeConstraint(cid, maxForce=CONSTRAINT_FORCE, physicsClientId=self.client)
        return cid

    def _close_on(self, body: int, link: int | None, what: str, label: str) -> None:
        """Close the fingers until both touch ``body`` (``link``) or the gripper stalls."""
        self._finger_target = [0.0, 0.0]
        self._finger_force = GRIP_FORCE
        last = self.fingers()
        still = 0
        touching = [False, False]
        for _ in range(CLOSE_STEPS):
            self.step()
            touching = [False, False]
            for i, fj in enumerate(FINGER_JOINTS):
                for c in pb.getContactPoints(self.body, body, fj, physicsClientId=self.client):
                    if link is None or int(c[4]) == link:
                        touching[i] = True
                        break
            now = self.fingers()
            if all(touching):
                self._finger_target = [max(now[0] - 0.002, 0.0), max(now[1] - 0.002, 0.0)]
                self.wait(6)
                return
            if max(abs(now[0] - last[0]), abs(now[1] - last[1])) < 2e-5:
                still += 1
                if still > 12:
                    break
            else:
                still = 0
            last = now
        left, right = touching
        if not left and not right:
            raise RobotFailure("grasp", f"{label}: the gripper closed without touching {what}")
        side = "left" if left else "right"
        raise RobotFailure("grasp", f"{label}: only the {side} finger touched {what}; no grasp")

    def place(self, label: str = "place()") -> str:
        """Let go of the held object where the arm is."""
        self._step_label = label
        if self.held is None:
            raise RobotFailure("not_held", f"{label}: the gripper holds nothing")
        if self.at is None or self.at.rel is None:
            raise RobotFailure("no_target", f"{label}: the arm was not moved to a place target")
        obj = self.held.obj
        pb.removeConstraint(self.held.constraint, physicsClientId=self.client)
        body = self.scene.bodies[obj]
        self.held = None
        self._allowed = {(body, None)}
        now = self.fingers()
        opening = self._release_open
        self._finger_target = [min(now[0] + opening, FINGER_MAX), min(now[1] + opening, FINGER_MAX)]
        try:
            for _ in range(RELEASE_STEPS):
                self.step()
                a, b = self.fingers()
                if (
                    abs(a - self._finger_target[0]) < 5e-4
                    and abs(b - self._finger_target[1]) < 5e-4
                ):
                    break
            self.wait(SETTLE_OBJECT_STEPS)
            if self.at.rel is Relation.INTO:
                # dropped in over the rim: wait for it to come to rest
                for _ in range(DROP_SETTLE_STEPS):
                    v, w = pb.getBaseVelocity(body, physicsClientId=self.client)
                    if max(abs(c) for c in (*v, *w)) < 0.01:
                        break
                    self.step()
            if not self._rests(body):
                # still hanging between the fingers (friction): open them all the way
                self._finger_target = [FINGER_MAX, FINGER_MAX]
                self.wait(FINGER_STEPS)
                self.wait(SETTLE_OBJECT_STEPS)
                if not self._rests(body):
                    raise RobotFailure(
                        "grasp", f"{label}: the {obj} did not come free of the fingers"
                    )
        finally:
            self._allowed = set()
        self._released = {(body, None)}
        return obj

    def _rests(self, body: int) -> bool:
        """Does ``body`` touch anything but the arm (it is not hanging in the gripper)?"""
        return any(
            int(c[2]) != self.body
            for c in pb.getContactPoints(bodyA=body, physicsClientId=self.client)
        )

    def retreat(self, label: str = "retreat") -> None:
        """Lift the hand clear of everything below it (the end of a program)."""
        self._step_label = label
        start = self.tool_pose()
        p = start[:3, 3]
        below = self._lowest_below_tool()
        hover = min(
            max(p[2] + 0.02, self._obstacle_top(p, p, 0.06) + HOVER_CLEARANCE + below), MAX_HOVER
        )
        if hover - p[2] > 1e-3:
            up = start.copy()
            up[2, 3] = hover
            self._allowed = set(self._released)
            try:
                self.move_tool(up, SPEED_APPROACH, label)
            finally:
                self._allowed = set()
                self._released = set()

    def _drawer(self) -> str:
        if not self.scene.drawers:
            raise RobotFailure("no_target", "there is no drawer in the scene")
        return next(iter(self.scene.drawers))

    def drawer(self, to_open: bool, label: str | None = None) -> None:
        """``open()`` / ``close()``: pull or push the tray by its handle along the joint axis."""
        name = self._drawer()
        d = self.scene.drawers[name]
        verb = "open" if to_open else "close"
        label = label or f"{verb}()"
        self._step_label = label
        if self.held is not None:
            raise RobotFailure("not_held", f"{label}: the gripper holds the {self.held.obj}")
        goal_ext = d.travel if to_open else 0.0
        ext = self.scene.drawer_extension(name)
        handle = np.asarray(self.scene.handle_position(name), dtype=np.float64)
        rot = down_rotation((1.0, 0.0, 0.0), HANDLE_TILT)
        # the hand must lean away from the carcass (+y), so the approach axis points to −y
        if rot[1, 2] > 0:
            rot = down_rotation((1.0, 0.0, 0.0), -HANDLE_TILT)
        orn = pb.getBasePositionAndOrientation(d.body, physicsClientId=self.client)[1]
        slide = _matrix_of(orn)[:, 1] * (goal_ext - ext)
        grasp = self._goal_choice(
            transform(rot, handle + np.asarray(HANDLE_OFFSET)), label, ahead=slide
        )
        parts: set[tuple[int, int | None]] = {(d.body, d.handle_link), (d.body, d.tray_link)}
        self._travel(grasp, f"{label} (reach the handle)", FINGER_MAX, parts)
        self._allowed = set(parts)
        try:
            self._close_on(d.body, d.handle_link, f"the {name}'s handle", label)
        finally:
            self._allowed = set()
        hand = self._link_com(self.body, HAND_LINK)
        cid = self._fix(
            HAND_LINK, hand, d.body, d.handle_link, self._link_com(d.body, d.handle_link)
        )
        riders = self._riders(name)
        self._allowed = parts | {(self.scene.bodies[r], None) for r in riders}
        try:
            start = self.tool_pose()
            goal = start.copy()
            orn = pb.getBasePositionAndOrientation(d.body, physicsClientId=self.client)[1]
            axis = _matrix_of(orn)[:, 1]
            goal[:3, 3] = start[:3, 3] + axis * (goal_ext - ext)
            self.move_tool(goal, SPEED_DRAWER, f"{label} (slide)")
        finally:
            pb.removeConstraint(cid, physicsClientId=self.client)
        try:
            now = self.fingers()
            self._finger_target = [min(now[0] + 0.01, FINGER_MAX), min(now[1] + 0.01, FINGER_MAX)]
            self.wait(30)
        finally:
            self._allowed = set()
        self.at = None
        self._released = set(parts)
        self.retreat(f"{label} (let go)")
        final = self.scene.drawer_extension(name)
        if abs(final - goal_ext) > DRAWER_TOLERANCE:
            raise RobotFailure(
                "drawer",
                f"{label}: the tray ended {final:.3f} m out (wanted {goal_ext:.3f} m)",
            )

    def _riders(self, drawer: str) -> list[str]:
        sup = self.supports()
        return [o for o, (k, ref) in sup.items() if k == "in" and ref == drawer]
