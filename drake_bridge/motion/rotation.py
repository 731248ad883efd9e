"""The report's stick rotation rule.

A stick is turned by joint 6 while it is carried. The turn is the smallest one that brings
the stick from its yaw to the target yaw:

    minimumAngle = (target_yaw - start_yaw + 180) % 360 - 180          (in [-180, 180))

and it is split between pick and place so that joint 6 stays inside its window
(-170..170 deg on the lab's robot), with a bias toward positive angles that the lab found
widens the workspace at its tower site:

    cup yaw at pick  = -minimumAngle / 2 + bias
    cup yaw at place = +minimumAngle / 2 + bias          (bias = 45 deg in the report)

The cup yaw is the world angle of the cup tip frame's x axis (see kinematics.top_down_pose).
Sticks are symmetric in shape but not in colour: with `symmetric=True` ("any end first") a
target yaw and the same yaw + 180 deg are equally good, and the smaller turn is taken;
`symmetric=False` keeps the colour order (for a bridge along world Y with the yellow end
toward -Y, the target yaw is +90 deg).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_bridge import lab
from drake_bridge.errors import InternalError
from drake_bridge.kinematics import UR3Kinematics, top_down_pose

REPORT_BIAS_DEG = 45.0


class RotationError(InternalError):
    """No pick/place split fits the arm's joint limits (joint-6 window included)."""


def minimum_angle(target_deg: float, start_deg: float) -> float:
    """The report's formula: the turn (deg, in [-180, 180)) from start to target."""
    return (target_deg - start_deg + 180.0) % 360.0 - 180.0


@dataclass(frozen=True)
class RotationSplit:
    turn_deg: float          # minimumAngle
    pick_yaw_deg: float      # cup yaw at the pick
    place_yaw_deg: float     # cup yaw at the place
    target_yaw_deg: float    # the stick's yaw after placing (the target, or target + 180)


def rotation_split(start_yaw_deg: float, target_yaw_deg: float,
                   bias_deg: float = REPORT_BIAS_DEG, symmetric: bool = True) -> RotationSplit:
    """The report's split of the turn between pick and place."""
    targets = [target_yaw_deg] + ([target_yaw_deg + 180.0] if symmetric else [])
    turn, target = min(((minimum_angle(t, start_yaw_deg), t) for t in targets),
                       key=lambda item: abs(item[0]))
    return RotationSplit(turn, -turn / 2 + bias_deg, turn / 2 + bias_deg,
                         (target + 180.0) % 360.0 - 180.0)


def _reachable_yaw(kin: UR3Kinematics, xyz, yaw_deg: float, q_ref=None) -> bool:
    return bool(kin.ik(top_down_pose(xyz[0], xyz[1], xyz[2], math.radians(yaw_deg)), q_ref))


def plan_rotation(kin: UR3Kinematics, pick_xyz, place_xyz, start_yaw_deg: float,
                  target_yaw_deg: float, bias_deg: float = REPORT_BIAS_DEG,
                  symmetric: bool = True, biases=None) -> RotationSplit:
    """The report's split, checked against the arm: both cup poses must have an IK solution
    inside the joint limits (the joint-6 window included).

    If the report's bias does not fit, the other biases in `biases` are tried (and, for a
    symmetric stick, the other end first); raises RotationError saying why when none fits.
    """
    tried = []
    bias_list = [bias_deg] + [b for b in (biases if biases is not None else
                                          np.arange(-180.0, 180.0, 15.0)) if b != bias_deg]
    targets = [target_yaw_deg] + ([target_yaw_deg + 180.0] if symmetric else [])
    # The smaller turn first, as the report does.
    targets.sort(key=lambda t: abs(minimum_angle(t, start_yaw_deg)))
    for target in targets:
        for bias in bias_list:
            split = rotation_split(start_yaw_deg, target, bias, symmetric=False)
            pick_ok = _reachable_yaw(kin, pick_xyz, split.pick_yaw_deg)
            place_ok = _reachable_yaw(kin, place_xyz, split.place_yaw_deg)
            if pick_ok and place_ok:
                return split
            tried.append((target, bias, pick_ok, place_ok))
    window = (math.degrees(kin.limits.lower[5]), math.degrees(kin.limits.upper[5]))
    report = tried[0]
    split = rotation_split(start_yaw_deg, report[0], bias_deg, False)
    raise RotationError(
        f"no pick/place split turns the stick from {start_yaw_deg:.1f} to "
        f"{target_yaw_deg:.1f} deg within the joint limits (joint 6 in "
        f"[{window[0]:.0f}, {window[1]:.0f}] deg): with the report's bias of {bias_deg:g} deg "
        f"the pick at cup yaw {split.pick_yaw_deg:.1f} deg is "
        f"{'reachable' if report[2] else 'out of reach'} and the place at "
        f"{split.place_yaw_deg:.1f} deg is "
        f"{'reachable' if report[3] else 'out of reach'}; {len(tried)} splits tried")


def stick_top_z(level: int = 1) -> float:
    """Height of a flat stick's top face at a level (1 = on the table)."""
    return level * lab.STICK_HEIGHT
