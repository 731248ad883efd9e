"""One placement, planned: the pick-rotate-place of a stick onto its target and the way back
home, the one path both the open-loop plan (build_plan.py) and the closed-loop planner
(task/planner.py) take.

For each rotation split to try (the report's rule first): where a straight top-down descent
would pass closer than the slide-in clearance to what is built, the diagonal slide-in
(slide_in.py); otherwise, or where the slide-in cannot be planned, the report's
rotate-and-move, its carry checked against what is built. The way home rises to CARRY_UP and
returns in joint space; the whole motion is checked against the arm running into itself
(arm_clearance.py). The first split that passes every check is the plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from drake_bridge import lab
from drake_bridge.kinematics import UR3Kinematics
from drake_bridge.motion.arm_clearance import ArmClearance
from drake_bridge.motion.planning_world import PlanningWorld
from drake_bridge.motion.primitives import (
    MotionLimits,
    PlannedMove,
    PlanningError,
    cartesian_segment,
    concatenate,
    rotate_and_move,
    time_parameterize,
)
from drake_bridge.motion.rotation import (
    REPORT_BIAS_DEG,
    RotationError,
    RotationSplit,
    plan_rotation,
)
from drake_bridge.motion.slide_in import (
    SlideInConfig,
    slide_in_move,
    top_down_clearance,
)
from drake_bridge.robot import home_q, robot_kinematics
from drake_bridge.scenario import Scenario, StickPose
from drake_bridge.station import make_planning_plant

CARRY_UP = 0.20          # m: the cup rises to this height before heading home


@dataclass(frozen=True)
class PlannedPlacement:
    """A planned placement: the move (pick to above the placed stick), the way home, both
    as one trajectory, which primitive placed it ("top_down" or "slide_in"), the split
    used and, where a slide-in was tried, its note (planned, or why not) and the straight
    descent's clearance (m) that made it needed."""

    move: PlannedMove
    home: PiecewisePolynomial
    trajectory: PiecewisePolynomial
    kind: str
    split: RotationSplit
    note: str = ""
    descent_clearance: float | None = None


class PlacementPlanner:
    """Plans placements for one scenario and one design size: the kinematics, the arm's
    timing plant, the self-clearance check and the planning world are made once here.

    `slots`: how many built sticks the planning world holds (the design's placements)."""

    def __init__(self, scenario: Scenario, slots: int, limits: MotionLimits = MotionLimits(),
                 slide_in: SlideInConfig = SlideInConfig(),
                 kinematics: UR3Kinematics | None = None,
                 check_arm: bool = True):
        self.scenario = scenario
        self.kin = kinematics or robot_kinematics(scenario)
        diagram, self.arm_plant, _, models = make_planning_plant(scenario)
        self.arm_clearance = ArmClearance(diagram, self.arm_plant, models) if check_arm else None
        self.world = PlanningWorld(scenario, slots)
        self.limits, self.slide_in = limits, slide_in
        self.q_home = home_q(scenario)

    def splits(self, stick_xy, stick_yaw_deg: float, place_xyz, target_yaw_deg: float,
               pick_z: float = lab.STICK_HEIGHT) -> list[RotationSplit]:
        """Rotation splits to try: the report's rule (either end first), then each end
        first on its own (a sequence can fail on an IK branch the other avoids)."""
        pick_xyz = (stick_xy[0], stick_xy[1], pick_z)
        out = []
        for yaw, symmetric in ((target_yaw_deg, True), (target_yaw_deg, False),
                               (target_yaw_deg + 180.0, False)):
            try:
                split = plan_rotation(self.kin, pick_xyz, place_xyz, stick_yaw_deg, yaw,
                                      REPORT_BIAS_DEG, symmetric)
            except (RotationError, PlanningError):
                continue
            if all(abs(split.pick_yaw_deg - o.pick_yaw_deg) > 1e-6 or
                   abs(split.place_yaw_deg - o.place_yaw_deg) > 1e-6 for o in out):
                out.append(split)
        return out

    def plan(self, stick: StickPose, pick_xy, splits, place_xyz, built_design, index: int,
             q, t: float, slide_in: bool = True, built=None,
             pick_top_z: float = lab.STICK_HEIGHT, name: str | None = None):
        """The first split whose move (top-down, or the slide-in where a straight descent
        passes too close to what is built) and way home plan and keep the arm clear:
        (PlannedPlacement, errors), or (None, errors). `built_design`'s first `index`
        placements are what is built; the carry clears `built` ((x, y, z, yaw) centres;
        default: those placements' targets)."""
        errors = []
        if built is None:
            built = built_design.world_targets()[:index]
        cfg = self.slide_in
        for split in splits:
            try:
                move, kind, note, descent = None, "top_down", "", None
                if index > 0 and slide_in:
                    clearance = top_down_clearance(self.world, self.kin, stick, split,
                                                   built_design, index, cfg)
                    if clearance < cfg.clearance:
                        move, note = slide_in_move(
                            self.world, self.kin, self.arm_plant, q,
                            StickPose(pick_xy[0], pick_xy[1], stick.yaw_deg), split,
                            built_design, index, t, self.limits, cfg)
                        descent = clearance
                        kind = "slide_in" if move is not None else "top_down"
                if move is None:
                    move = rotate_and_move(self.kin, self.arm_plant, q, pick_xy, pick_top_z,
                                           place_xyz[:2], place_xyz[2], split, t, self.limits,
                                           name=name or f"placement_{index}", built=built)
                home = self.way_home(move.waypoints[-1].q, move.end_time)
                trajectory = concatenate([move.trajectory, home])
                if self.arm_clearance is not None:
                    hit = self.arm_clearance.check(trajectory)
                    if hit is not None:
                        raise PlanningError(hit.describe())
                return PlannedPlacement(move, home, trajectory, kind, split, note,
                                        descent), errors
            except (RotationError, PlanningError) as e:
                # Named by its split, so that a caller reporting the retry (a split TOPPRA
                # could not time, or that runs the arm into itself) says which one failed.
                errors.append(f"split turning {split.turn_deg:+.0f} deg (cup "
                              f"{split.pick_yaw_deg:+.0f} -> {split.place_yaw_deg:+.0f} deg): {e}")
        return None, errors

    def way_home(self, q_from, t0: float) -> PiecewisePolynomial:
        """Up to CARRY_UP, then in joint space to home (out of the camera's view)."""
        X = self.kin.fk(q_from)
        pieces = []
        t = t0
        if X[2, 3] < CARRY_UP:
            X_up = X.copy()
            X_up[2, 3] = CARRY_UP
            Q = cartesian_segment(self.kin, X, X_up, q_from)
            pieces.append(time_parameterize(self.arm_plant, Q, self.limits, t))
            q_from, t = Q[-1], pieces[-1].end_time()
        pieces.append(time_parameterize(self.arm_plant, np.linspace(q_from, self.q_home, 25),
                                        self.limits, t))
        return concatenate(pieces)
