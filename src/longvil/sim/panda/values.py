"""What the simulated Panda's verbs pass around: targets, the grasp it holds, stray contacts."""

from __future__ import annotations

from dataclasses import dataclass

from longvil.domain import Relation
from longvil.sim.kinematics import Mat
from longvil.sim.panda.geometry import Vec3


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
