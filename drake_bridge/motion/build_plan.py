"""The plan of a whole build: which stick goes where, and every move that puts it there.

Open loop, from the scenario's true stick poses (the closed-loop task re-plans from what the
camera sees). Each design placement, in build order, takes the nearest reachable stick not
yet used whose rotation split fits the joint limits. A placement whose straight top-down
descent would pass closer than the slide-in clearance to what is already built (in the
report's bridge, the penultimate stick, which closes the gap between the towers) slides in
diagonally instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from drake_bridge import lab
from drake_bridge.design.bridge import BridgeDesign
from drake_bridge.layout import stick_poses
from drake_bridge.motion.primitives import (
    MotionLimits,
    PlannedMove,
    PlanningError,
    rotate_and_move,
)
from drake_bridge.motion.reachability import Reach, stick_reach
from drake_bridge.motion.rotation import REPORT_BIAS_DEG, RotationError, plan_rotation
from drake_bridge.motion.slide_in import (
    SlideInConfig,
    slide_in_move,
    top_down_clearance,
)
from drake_bridge.robot import home_q, robot_kinematics
from drake_bridge.scenario import Scenario
from drake_bridge.station import make_planning_plant


@dataclass
class Assignment:
    placement: int
    stick: int
    turn_deg: float


@dataclass
class BuildPlan:
    moves: list[PlannedMove]
    assignments: list[Assignment]
    unreachable: list[Reach]
    events: list[str] = field(default_factory=list)

    @property
    def duration(self) -> float:
        return self.moves[-1].end_time if self.moves else 0.0


def plan_build(scenario: Scenario, design: BridgeDesign, symmetric: bool = True,
               bias_deg: float = REPORT_BIAS_DEG, limits: MotionLimits = MotionLimits(),
               slide_in: bool = True, slide_in_config=None) -> BuildPlan:
    kin = robot_kinematics(scenario)
    _, plant, _, _ = make_planning_plant(scenario)
    sticks = stick_poses(scenario)
    reach = stick_reach(kin, scenario)
    unreachable = [r for r in reach if not r.reachable]
    events = [f"unreachable: {r.describe()}" for r in unreachable]
    free = [k for k, r in enumerate(reach) if r.reachable]
    q = home_q(scenario)
    t = 0.0
    moves, assignments = [], []
    targets = design.world_targets()
    cfg = slide_in_config or SlideInConfig()
    for i, (x, y, z, yaw) in enumerate(targets):
        top_z = z + lab.STICK_HEIGHT / 2
        order = sorted(free, key=lambda k: math.hypot(sticks[k].x - x, sticks[k].y - y))
        planned = None
        for k in order:
            stick = sticks[k]
            try:
                split = plan_rotation(kin, (stick.x, stick.y, lab.STICK_HEIGHT),
                                      (x, y, top_z), stick.yaw_deg, math.degrees(yaw),
                                      bias_deg, symmetric)
                move = None
                if slide_in and i > 0:
                    clearance = top_down_clearance(scenario, kin, stick, split, design, i, cfg)
                    if clearance < cfg.clearance:
                        move, note = slide_in_move(scenario, kin, q, stick, split, design, i,
                                                   t, limits, cfg)
                        events.append(f"placement {i}: a top-down descent passes "
                                      f"{clearance * 1000:.1f} mm from the built sticks; "
                                      + note.split(": ", 1)[1])
                if move is None:
                    move = rotate_and_move(kin, plant, q, (stick.x, stick.y), lab.STICK_HEIGHT,
                                           (x, y), top_z, split, t, limits,
                                           name=f"stick_{k}->placement_{i}",
                                           built=targets[:i])
                planned = (k, split, move)
                break
            except (RotationError, PlanningError) as e:
                events.append(f"placement {i}: stick_{k} skipped: {e}")
        if planned is None:
            events.append(f"placement {i}: no stick can be planned to it; the plan stops")
            break
        k, split, move = planned
        free.remove(k)
        moves.append(move)
        assignments.append(Assignment(i, k, split.turn_deg))
        q = move.waypoints[-1].q
        t = move.end_time
    return BuildPlan(moves, assignments, unreachable, events)

