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
from drake_bridge.motion.placement import NoPlacement, PlacementPlanner, PlacementRequest
from drake_bridge.motion.primitives import MotionLimits, PlannedMove, PlanningError
from drake_bridge.motion.reachability import Reach, stick_reach
from drake_bridge.motion.rotation import REPORT_BIAS_DEG, RotationError, plan_rotation
from drake_bridge.motion.slide_in import SlideInConfig
from drake_bridge.scenario import Scenario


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


def plan_build(scenario: Scenario, design: BridgeDesign, *, symmetric: bool = True,
               bias_deg: float = REPORT_BIAS_DEG, limits: MotionLimits = MotionLimits(),
               slide_in: bool = True, slide_in_config=None,
               planner: PlacementPlanner | None = None) -> BuildPlan:
    """The open-loop plan: every placement planned by the placement planner (placement.py,
    the closed-loop build's own path) with one rotation split per stick (the rule's, with
    `bias_deg` and `symmetric`), each move starting where the last one ended."""
    planner = planner or PlacementPlanner(scenario, len(design.placements), limits,
                                          slide_in_config or SlideInConfig())
    kin = planner.kin
    sticks = stick_poses(scenario)
    reach = stick_reach(kin, scenario)
    unreachable = [r for r in reach if not r.reachable]
    events = [f"unreachable: {r.describe()}" for r in unreachable]
    free = [k for k, r in enumerate(reach) if r.reachable]
    q = planner.q_home
    t = 0.0
    moves, assignments = [], []
    targets = design.world_targets()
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
            except (RotationError, PlanningError) as e:
                events.append(f"placement {i + 1}: stick_{k} skipped: {e}")
                continue
            found = planner.plan(PlacementRequest(
                stick=stick, pick_xy=(stick.x, stick.y), place_xyz=(x, y, top_z),
                built_design=design, index=i, q=q, t=t, slide_in=slide_in,
                name=f"stick_{k}->placement_{i}"), [split])
            if isinstance(found, NoPlacement):
                events.extend(f"placement {i + 1}: stick_{k} skipped: {f.describe()}"
                              for f in found.failures)
                continue
            if found.descent_clearance is not None:
                events.append(f"placement {i + 1}: a top-down descent passes "
                              f"{found.descent_clearance * 1000:.1f} mm from the built "
                              f"sticks; {found.note}")
            planned = (k, found)
            break
        if planned is None:
            events.append(f"placement {i + 1}: no stick can be planned to it; the plan stops")
            break
        k, found = planned
        free.remove(k)
        moves.append(found.move)
        assignments.append(Assignment(i, k, found.split.turn_deg))
        q = found.move.waypoints[-1].q
        t = found.move.end_time
    return BuildPlan(moves, assignments, unreachable, events)
