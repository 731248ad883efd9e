"""Whether the arm can pick a stick (or place one) top-down, before it tries."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_bridge import lab
from drake_bridge.kinematics import UR3Kinematics, top_down_pose
from drake_bridge.layout import stick_poses
from drake_bridge.motion.primitives import APPROACH_HEIGHT, HOVER
from drake_bridge.motion.slide_in import slide_in_side
from drake_bridge.robot import MIN_PICK_RADIUS, base_radius


@dataclass(frozen=True)
class Reach:
    """Reachability of one top-down pose: which cup yaws (deg) the arm can take there."""

    name: str
    x: float
    y: float
    z: float
    yaws_deg: tuple[float, ...]

    @property
    def reachable(self) -> bool:
        return bool(self.yaws_deg)

    def describe(self) -> str:
        where = f"{self.name} at ({self.x:.3f}, {self.y:.3f}) m"
        if self.reachable:
            return f"{where}: reachable at {len(self.yaws_deg)} of 24 cup yaws"
        return (f"{where} is out of reach: no top-down pose there (nor 5 cm above it) fits the "
                f"joint limits at any cup yaw")


def top_down_reach(kin: UR3Kinematics, name: str, x: float, y: float, top_z: float) -> Reach:
    """The cup yaws (every 15 deg) at which both the pose at the stick top and the pose
    5 cm above it have IK solutions within the joint limits (joint-6 window included);
    none within MIN_PICK_RADIUS of the base axis."""
    if base_radius(kin, x, y) < MIN_PICK_RADIUS:
        return Reach(name, x, y, top_z, ())
    yaws = np.arange(-180.0, 180.0, 15.0)
    X_at = np.array([top_down_pose(x, y, top_z + HOVER, math.radians(a)) for a in yaws])
    X_up = np.array([top_down_pose(x, y, top_z + HOVER + APPROACH_HEIGHT, math.radians(a))
                     for a in yaws])
    ok = kin.ik_batch(X_at)[1].any(axis=1) & kin.ik_batch(X_up)[1].any(axis=1)
    return Reach(name, x, y, top_z, tuple(float(a) for a in yaws[ok]))


def unreachable_placements(kin: UR3Kinematics, design) -> list[int]:
    """The indices of a design's placements the arm cannot reach top-down (at the placed
    stick's top)."""
    return [i for i, (x, y, z, _) in enumerate(design.world_targets())
            if not top_down_reach(kin, f"placement {i + 1}", x, y,
                                  z + lab.STICK_HEIGHT / 2).reachable]


def stick_reach(kin: UR3Kinematics, scenario) -> list[Reach]:
    """Reachability of every stick of a scenario's layout, named stick_k."""
    return [top_down_reach(kin, f"stick_{k}", p.x, p.y, lab.STICK_HEIGHT)
            for k, p in enumerate(stick_poses(scenario))]


@dataclass(frozen=True)
class SlideIn:
    """A stick placed against a neighbour of its level: the side it slides in from."""

    stick: int          # numbered from 1, in build order
    side: str           # "+y" or "-y"


@dataclass(frozen=True)
class Placeability:
    """Whether a scenario's arm places every stick of a design: the placements out of its
    top-down reach (numbered from 1) and the sticks that slide in against a neighbour."""

    out_of_reach: tuple[int, ...]
    slide_ins: tuple[SlideIn, ...]

    def to_json(self) -> dict:
        return {"out_of_reach": list(self.out_of_reach),
                "slide_in": [{"stick": s.stick, "from": s.side} for s in self.slide_ins]}

    def describe(self) -> str:
        reach = ("every placement in the arm's top-down reach" if not self.out_of_reach else
                 "OUT OF REACH: sticks " + ", ".join(map(str, self.out_of_reach)))
        slides = "; ".join(f"stick {s.stick} slides in from {s.side} (it is placed against "
                           "a neighbour)" for s in self.slide_ins)
        return reach + (f"; {slides}" if slides else "")


def placeability(kin: UR3Kinematics, design) -> Placeability:
    """Top-down reach at each of the design's targets, and the side each stick placed
    against a neighbour of its level (end to end) slides in from (slide_in.py)."""
    slide_ins = []
    for i, p in enumerate(design.placements):
        touching = [q for q in design.placements[:i] if q.level >= p.level and
                    abs(abs(q.y_mm - p.y_mm) - 1000 * lab.STICK_LENGTH) < 1.0]
        if touching:
            slide_ins.append(SlideIn(i + 1, "+y" if slide_in_side(design, i) > 0 else "-y"))
    return Placeability(tuple(i + 1 for i in unreachable_placements(kin, design)),
                        tuple(slide_ins))
