"""A simulated Franka Emika Panda that runs the robot language on the PyBullet scene of a task.

**Where the arm stands.**  The Panda (``pybullet_data``'s ``franka_panda/panda.urdf``) is bolted to
the table's far edge, where the demonstrator stands: base at :data:`~longvil.sim.panda.arm.BASE_POSITION` =
(0, −0.95, 0.10), 10 cm above the table top (the table's far edge is y = −0.97), facing the
camera (+y).  A fixed arm cannot reach a
0.86 m × 0.64 m table top with a vertical gripper from outside it — the near row needs the base at
least ~0.2 m away, the front corners at most ~0.82 m — and y = −0.95 is the base line that reached
the most of the ~1600 distinct grasp, place, hover and handle poses of 180 synthetic tasks
(11 misses, all at the two front corners or hovering right in front of the base; see
``benchmarks/execute_gt.py``).  Moving the base trades near misses for far ones
(``benchmarks/execute_reach.py``: of 294 upright poses over the workspace, 56 missed at
(−0.95, 0.10), 58 at height 0, 68 at height 0.20, 77 at (−1.0, 0.05)), so the base stays; where
an upright path misses, the hand may lean up to :data:`~longvil.sim.panda.motion.TRANSIT_TILT` in transit (see
:func:`~longvil.sim.panda.motion.move_tool`).  Poses still out of reach are reported as unreachable, never faked.

**The six functions** (:class:`Panda`, a :class:`~longvil.robot.Robot`):

* ``getpos(obj[, rel])`` → a :class:`Target`: where the *object* would be — its own centre
  (``pick``), or, for a place, the held object's centre on the table 0.10 m from the reference's
  table position along the relation's axis (the strict world's relation distance), resting on the
  top of the reference's stack (``top``), or on a free spot of a container's floor or an open
  drawer's tray (``into``; the spot leaves room for the fingers).  Heights come from the objects'
  sizes.  A target is evaluated again when ``moveto`` uses it, so it knows what is held.
* ``moveto(target)`` — up to a hover height that clears everything along the way, across, down:
  three straight tool paths, each turned into joint waypoints by inverse kinematics
  (:mod:`longvil.sim.kinematics`, tolerance :data:`~longvil.sim.panda.motion.IK_POSITION_TOLERANCE`) and run with
  minimum-jerk timing under position control, one physics step (1/240 s) at a time.  For a pick
  the tool goes to a grasp pose on the object (fingers across its narrow side); for a place, to
  the pose that holds the object :data:`~longvil.sim.panda.placement.DROP_CLEARANCE` above where it must rest.
* ``pick()`` — close the parallel gripper until it stalls; only when **both** fingers touch the
  object is a fixed constraint created between the hand and the object (PyBullet friction grasps
  slip; the constraint is the usual stand-in for a firm grasp, and it is made only for a grasp a
  real gripper would have).  Otherwise the grasp failed.
* ``place()`` — remove the constraint, open the fingers a little, let the object settle.  Into a
  container the fingers never reach in: the load, turned square to the walls, is let go of
  :data:`~longvil.sim.panda.placement.DROP_OVER_RIM` above the rim and drops in (:func:`~longvil.sim.panda.placement.drop_lift`).
* ``open()`` / ``close()`` — grasp the drawer's handle (fingers on its two ends, the hand tilted
  away from the carcass), constrain it to the hand the same way, move the tool along the drawer's
  joint axis (+y out, −y in) by the tray's travel, let go and back off.

**Failures are results.**  An unreachable pose, a failed grasp, a drawer that did not follow or a
collision raise :class:`~longvil.robot.RobotFailure` (kind and reason); a collision is any contact of the arm's
links with anything, or of the hand, fingers or held object with something other than what the
step means to touch, pressing harder than :data:`~longvil.sim.panda.arm.COLLISION_FORCE` (:data:`~longvil.sim.panda.arm.FIXTURE_FORCE` on a
container's walls or the drawer); lighter touches are logged in
:attr:`Panda.touches`.  Every loop is bounded by a number of physics steps.

**The package**, one job per module: :mod:`~longvil.sim.panda.arm` (the body, physics steps, the
collision check), :mod:`~longvil.sim.panda.motion` (inverse kinematics and tool paths),
:mod:`~longvil.sim.panda.surroundings` (what stands around the hand),
:mod:`~longvil.sim.panda.placement` (``getpos`` targets, container spots, release poses),
:mod:`~longvil.sim.panda.grasping` (grasp poses, closing the fingers),
:mod:`~longvil.sim.panda.drawer` (``open()`` / ``close()``) and :mod:`~longvil.sim.panda.robot`
(the verbs together: :class:`Panda`).  What the rest of the program does reaches ``getpos`` and
``moveto`` as a value (:class:`~longvil.robot.LookAhead`).
"""

from longvil.robot import LookAhead, RobotFailure
from longvil.sim.panda.arm import Arm, Motion
from longvil.sim.panda.robot import Panda
from longvil.sim.panda.values import Grasp, Target, Touch

__all__ = ["Arm", "Grasp", "LookAhead", "Motion", "Panda", "RobotFailure", "Target", "Touch"]
