"""The simulated Panda's body: the URDF on the table, joint and finger commands, physics steps,
the collision check after each step, grasp constraints and what the hand holds.

:class:`Arm` is the state the rest of :mod:`longvil.sim.panda` reads and moves: motion
(:mod:`~longvil.sim.panda.motion`), placement planning (:mod:`~longvil.sim.panda.placement`),
grasps (:mod:`~longvil.sim.panda.grasping`) and the drawer (:mod:`~longvil.sim.panda.drawer`);
:class:`~longvil.sim.panda.robot.Panda` puts them together as the robot language's verbs.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from longvil.robot import RobotFailure
from longvil.sim._pybullet import pb
from longvil.sim.catalog import ARM_BASE_XY, ObjectSpec
from longvil.sim.kinematics import Chain, Floats, Mat, load_chain, rpy_matrix, transform
from longvil.sim.panda.geometry import Vec3, panda_urdf, pose_matrix, quat_of, yaw_of
from longvil.sim.panda.values import Grasp, Target, Touch
from longvil.sim.readback import body_box, read_state
from longvil.sim.scene import Scene

StepHook = Callable[["Arm"], None]


#: Base of the arm: on the table's far edge, centred, facing +y (see :mod:`longvil.sim.panda`).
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
CONSTRAINT_FORCE = 300.0  # N, the grasp constraint's strength
DRAWER_FRICTION = 1.5  # N, the tray's slide
ROLLING_FRICTION = 0.002  # m, rolling and spinning resistance of the objects

# -- collisions -------------------------------------------------------------------------------

COLLISION_FORCE = 8.0  # N
#: Hand, fingers or the held object brushing a container (a bowl's or the box's wall, the
#: drawer's carcass or tray) is a collision only above this force: reaching into a bin, a
#: gripper grazes its walls, and the Panda's own contact detection defaults to about 20 N
#: (franka_ros' nominal Cartesian force thresholds).  Arm links touching anything, and hand or
#: load pressing on the other objects, keep :data:`COLLISION_FORCE`; a container shoved out of
#: place still shows in the read-back.
FIXTURE_FORCE = 20.0  # N

FINGER_STEPS = 120  # most steps to wait for the fingers to open


@dataclass
class Motion:
    """Counters of what the arm did."""

    steps: int = 0
    ik_solves: int = 0
    #: tool paths run leaning from upright or turning the long way
    #: (:func:`~longvil.sim.panda.motion.line_fallback`)
    fallback_paths: int = 0

    @property
    def seconds(self) -> float:
        return self.steps * TIME_STEP


class Arm:
    """The Panda on a :class:`~longvil.sim.scene.Scene`: its body, state and physics steps.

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
        self.fixtures = {b for n, b in scene.bodies.items() if scene.specs[n].interior is not None}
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
        self.step_label = "start"
        self.allowed: set[tuple[int, int | None]] = set()
        self.released: set[tuple[int, int | None]] = set()
        self.finger_target = [FINGER_MAX, FINGER_MAX]
        self.finger_force = GRIP_FORCE
        self.q_cmd = np.asarray(HOME_Q, dtype=np.float64)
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

    def command(self, q: Floats, dq: Floats | None = None) -> None:
        self.q_cmd = np.asarray(q, dtype=np.float64)
        kwargs: dict[str, object] = {}
        if dq is not None:
            kwargs["targetVelocities"] = list(dq)
        pb.setJointMotorControlArray(
            self.body,
            list(ARM_JOINTS),
            pb.POSITION_CONTROL,
            targetPositions=list(self.q_cmd),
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
            targetPositions=list(self.finger_target),
            forces=[self.finger_force] * 2,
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
                or (other, link_b) in self.allowed
                or (other, None) in self.allowed
            ):
                continue
            arm_link = link_a < HAND_LINK
            hits.append(
                (
                    self.link_names.get(link_a, str(link_a)),
                    self._describe(other, link_b),
                    force,
                    arm_link,
                    other in self.fixtures,
                )
            )
        if held_body is not None and self.held is not None:
            for c in pb.getContactPoints(bodyA=held_body, physicsClientId=self.client):
                other, link_b, force = int(c[2]), int(c[4]), float(c[9])
                if (
                    other == self.body
                    or (other, link_b) in self.allowed
                    or (other, None) in self.allowed
                ):
                    continue
                hits.append(
                    (
                        f"the held {self.held.obj}",
                        self._describe(other, link_b),
                        force,
                        False,
                        other in self.fixtures,
                    )
                )
        for what, hit, force, hard, fixture in hits:
            if hard or force > (FIXTURE_FORCE if fixture else COLLISION_FORCE):
                raise RobotFailure(
                    "collision", f"{what} hit the {hit} ({force:.1f} N) during {self.step_label}"
                )
            if not self.touches or (
                self.touches[-1].what,
                self.touches[-1].other,
                self.touches[-1].step,
            ) != (
                what,
                hit,
                self.step_label,
            ):
                self.touches.append(Touch(self.step_label, what, hit, force))
            else:
                self.touches[-1].force = max(self.touches[-1].force, force)

    # -- kinematics ---------------------------------------------------------------------------

    def link_com(self, body: int, link: int) -> Mat:
        """World pose of a link's inertial frame (PyBullet's constraint frames are relative to it)."""
        if link < 0:
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
            return pose_matrix(pos, orn)
        s = pb.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=self.client)
        return pose_matrix(s[0], s[1])

    def fix(self, link: int, link_pose: Mat, child: int, child_link: int, child_pose: Mat) -> int:
        """A fixed constraint holding ``child`` where it is relative to the hand."""
        rel = np.linalg.inv(link_pose) @ child_pose
        cid = int(
            pb.createConstraint(
                self.body, link, child, child_link, pb.JOINT_FIXED, [0.0, 0.0, 0.0],
                list(rel[:3, 3]), [0.0, 0.0, 0.0], quat_of(rel[:3, :3]), [0.0, 0.0, 0.0, 1.0],
                physicsClientId=self.client,
            )
        )  # fmt: skip
        pb.changeConstraint(cid, maxForce=CONSTRAINT_FORCE, physicsClientId=self.client)
        return cid

    def supports(self) -> dict[str, tuple[str, str | None]]:
        """Physical read-back of what each object rests on (see :mod:`longvil.sim.readback`)."""
        held = self.held.obj if self.held is not None else None
        state = read_state(self.scene, held, self.body)
        return {n: (r.support, r.ref) for n, r in state.objects.items()}

    def lowest_below_tool(self) -> float:
        """How far the lowest point of fingers or load hangs below the tool point."""
        below = FINGER_TIP_BELOW_TCP
        if self.held is not None:
            lo, _ = self.aabb(self.held.obj)
            below = max(below, float(self.tool_pose()[2, 3]) - lo[2])
        return below

    def wait_fingers(self, target: float) -> None:
        """Step until both fingers reach ``target`` (at most :data:`FINGER_STEPS` steps)."""
        for _ in range(FINGER_STEPS):
            a, b = self.fingers()
            if abs(a - target) < 5e-4 and abs(b - target) < 5e-4:
                return
            self.step()

    def rests(self, body: int) -> bool:
        """Does ``body`` touch anything but the arm (it is not hanging in the gripper)?"""
        return any(
            int(c[2]) != self.body
            for c in pb.getContactPoints(bodyA=body, physicsClientId=self.client)
        )
