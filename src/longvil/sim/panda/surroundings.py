"""What stands around the simulated Panda's hand: stacks, table positions, obstacle heights and
the footprints of every collision part (read from the scene; nothing moves)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from longvil.sim.catalog import TABLE_CENTRE, TABLE_HALF
from longvil.sim.grasp import Rect
from longvil.sim.panda.geometry import collider_boxes

if TYPE_CHECKING:
    from longvil.sim.panda.arm import Arm


def stack_top(name: str, sup: dict[str, tuple[str, str | None]]) -> str:
    """The top object of the stack ``name`` stands in (by the supports ``sup``)."""
    cur, seen = name, {name}
    while True:
        above = [o for o, (k, ref) in sup.items() if k == "on" and ref == cur and o not in seen]
        if not above:
            return cur
        cur = above[0]
        seen.add(cur)


def table_xy(arm: Arm, name: str, sup: dict[str, tuple[str, str | None]]) -> tuple[float, float]:
    """The table position of ``name``: its own, or that of the stack / container it is in."""
    cur, seen = name, set()
    while cur not in seen:
        seen.add(cur)
        kind, ref = sup.get(cur, ("table", None))
        if kind not in ("on", "in") or ref is None or ref not in arm.scene.bodies:
            break
        cur = ref
    p = arm.object_pose(cur)[:3, 3]
    return float(p[0]), float(p[1])


def obstacle_top(
    arm: Arm, p0: NDArray[np.float64], p1: NDArray[np.float64], margin: float = 0.09
) -> float:
    """Highest point of anything (the held object aside) near the straight path p0 → p1."""
    x0, x1 = min(p0[0], p1[0]) - margin, max(p0[0], p1[0]) + margin
    y0, y1 = min(p0[1], p1[1]) - margin, max(p0[1], p1[1]) + margin
    top = 0.0
    for name in arm.scene.bodies:
        if arm.held is not None and name == arm.held.obj:
            continue
        lo, hi = arm.aabb(name)
        if hi[0] < x0 or lo[0] > x1 or hi[1] < y0 or lo[1] > y1:
            continue
        top = max(top, hi[2])
    return top


def neighbours(arm: Arm, exclude: set[str]) -> list[tuple[Rect, float]]:
    """Footprints and tops of the collision parts of every body but ``exclude``."""
    out: list[tuple[Rect, float]] = []
    for name, body in arm.scene.bodies.items():
        if name not in exclude:
            out.extend(collider_boxes(arm.client, body, arm.spec(name).half))
    return out


def obstacles_of(arm: Arm, exclude: set[str]) -> list[tuple[Rect, float]]:
    """Collision parts of everything but ``exclude``, and the table top."""
    x, y = TABLE_CENTRE
    hx, hy, _ = TABLE_HALF
    return [*neighbours(arm, exclude), ((x - hx, y - hy, x + hx, y + hy), -0.002)]
