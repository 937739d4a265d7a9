"""Where can the Panda reach the table top with an upright gripper, for a given base pose?

Inverse kinematics (:mod:`longvil.sim.kinematics`, the executor's seeds and tolerances) on a grid
over the catalog's workspace: 7 x positions x 7 y positions x 3 tool heights (3, 10, 18 cm:
grasp, low hover, high hover) x 2 finger axes (along x, along y).  Prints the misses per base
pose, split into the near half (y < -0.5, in front of the base) and the far half.

    .venv/bin/python benchmarks/execute_reach.py -0.95,0.10 -0.95,0.0 -0.95,0.20 -1.0,0.05

``--radial``: for the executor's base pose, the share of poses reached at each distance from the
base (rings, every 10 degrees inside the workspace, tool heights 3, 10, 18, 25 cm, both finger
axes) -- where :data:`longvil.sim.catalog.REACH_MIN` / ``REACH_MAX`` come from.

    .venv/bin/python benchmarks/execute_reach.py --radial
"""

from __future__ import annotations

import argparse
import itertools
import math
from collections.abc import Sequence

from longvil.sim.catalog import REACH_MAX, REACH_MIN, WORKSPACE
from longvil.sim.kinematics import Chain, load_chain, rpy_matrix, transform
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

XS = (-0.40, -0.30, -0.15, 0.0, 0.15, 0.30, 0.40)
YS = (-0.78, -0.72, -0.62, -0.45, -0.30, -0.22, -0.18)
ZS = (0.03, 0.10, 0.18)
AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))


def chain_at(base: tuple[float, float, float]) -> Chain:
    chain = load_chain(
        panda_urdf(), "panda_grasptarget", transform(rpy_matrix(0.0, 0.0, BASE_YAW), base)
    )
    chain.upper[3] = JOINT4_UPPER
    return chain


def seeds(base: Sequence[float], p: Sequence[float]) -> list[list[float]]:
    a = math.atan2(p[1] - base[1], p[0] - base[0]) - BASE_YAW
    postures = ((-0.35, -2.3, 1.95), (0.3, -1.9, 2.2), (0.7, -1.2, 1.9), (-0.8, -2.8, 2.0))
    return [[a, q2, 0.0, q4, 0.0, q6, 0.785] for q2, q4, q6 in postures]


def reached(
    chain: Chain,
    base: tuple[float, float, float],
    xyz: tuple[float, float, float],
    axis: tuple[float, float, float],
) -> bool:
    """Does inverse kinematics put the upright tool at ``xyz`` with its fingers along ``axis``
    within the executor's tolerances (solved to half of them, as the executor does)?"""
    res = chain.solve(
        xyz, down_rotation(axis), seeds(base, (xyz[0], xyz[1])), HOME_Q,
        IK_POSITION_TOLERANCE * 0.5, IK_ROTATION_TOLERANCE * 0.5,
    )  # fmt: skip
    return bool(res.within(IK_POSITION_TOLERANCE, IK_ROTATION_TOLERANCE))


def misses(base: tuple[float, float, float]) -> tuple[int, list[tuple[float, float, float]]]:
    chain = chain_at(base)
    out: list[tuple[float, float, float]] = []
    n = 0
    for x, y, z in itertools.product(XS, YS, ZS):
        for axis in AXES:
            n += 1
            if not reached(chain, base, (x, y, z), axis):
                out.append((x, y, z))
    return n, out


RADII = (0.18, 0.20, 0.22, 0.24, 0.26, 0.28, 0.30, 0.50, 0.75, 0.78, 0.80, 0.82, 0.84)
RADIAL_ZS = (0.03, 0.10, 0.18, 0.25)


def radial() -> None:
    """Reached / tried poses per distance from the executor's base and tool height."""
    base = BASE_POSITION
    chain = chain_at(base)
    x0, _, x1, y1 = WORKSPACE
    print("tool z  " + "  ".join(f"{r:>6.2f}" for r in RADII))
    for z in RADIAL_ZS:
        cells = []
        for r in RADII:
            ok = n = 0
            for deg in range(-80, 81, 10):
                a = math.radians(90 + deg)
                x, y = base[0] + r * math.cos(a), base[1] + r * math.sin(a)
                if y > y1 or not x0 <= x <= x1:
                    continue
                for axis in AXES:
                    n += 1
                    ok += reached(chain, base, (x, y, z), axis)
            cells.append(f"{ok:>2}/{n:<3}")
        print(f"{z:6.2f}  " + "  ".join(cells), flush=True)
    print(f"the catalog's reachable ring: {REACH_MIN:.2f} .. {REACH_MAX:.2f} m from the base")


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("bases", nargs="*", help="base poses y,z (x = 0), e.g. -0.95,0.10")
    ap.add_argument("--radial", action="store_true", help="reach by distance from the base")
    args = ap.parse_args(argv)
    if args.radial:
        radial()
    for spec in args.bases:
        by, bz = (float(v) for v in spec.split(","))
        n, miss = misses((0.0, by, bz))
        near = sorted({m for m in miss if m[1] < -0.5})
        far = sorted({m for m in miss if m[1] >= -0.5})
        print(f"base y={by:+.2f} z={bz:.2f}: {len(miss)}/{n} poses missed", flush=True)
        print(f"   near ({len(near)} points): {near}")
        print(f"   far ({len(far)} points): {far}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
