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
from drake_bridge.motion.arm_clearance import (
    CHECK_STEP,
    ArmClearance,
    ArmContact,
    sample_times,
)
from drake_bridge.motion.planning_world import PARKED, PlanningWorld
from drake_bridge.motion.primitives import (
    CARRY_CLEARANCE,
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
# The arm (links, the cup's bracket; the cup's body while it holds nothing) keeps this far
# from every built stick: the carry's clearance (primitives.CARRY_CLEARANCE), for the same
# errors. Measured before this check (lab + lab, seed 1): picking from the regrasp spot
# with the cup at 180 deg ran the wrist 14.6 mm into a level-4 stick of the tower beside
# it, and a pick next to a tower took the towers down.
BUILT_CLEARANCE = CARRY_CLEARANCE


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
            args = (stick, pick_xy, split, place_xyz, built_design, index, q, t, slide_in,
                    built, pick_top_z, name, cfg)
            found, error, clearance_hit = self._plan_split(*args, over_built=False)
            if found is None and clearance_hit:   # then with the transit over what is built
                found, _, _ = self._plan_split(*args, over_built=True)
            if found is not None:
                return found, errors
            errors.append(error)
        return None, errors

    def _plan_split(self, stick, pick_xy, split, place_xyz, built_design, index, q, t,
                    slide_in, built, pick_top_z, name, cfg, over_built):
        """(PlannedPlacement, "", False) or (None, the error naming the split, whether the
        arm's clearance checks were what failed)."""
        clearance_hit = False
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
                                       name=name or f"placement_{index}", built=built,
                                       over_built=over_built)
            home = self.way_home(move.waypoints[-1].q, move.end_time)
            trajectory = concatenate([move.trajectory, home])
            clearance_hit = kind == "top_down"
            if self.arm_clearance is not None:
                hit = self.arm_clearance.check(trajectory)
                if hit is not None:
                    raise PlanningError(hit.describe())
            hit = self.built_contact(move, trajectory, built)
            if hit:
                raise PlanningError(hit)
            return PlannedPlacement(move, home, trajectory, kind, split, note,
                                    descent), "", False
        except (RotationError, PlanningError) as e:
            # Named by its split, so that a caller reporting the retry (a split TOPPRA
            # could not time, or that runs the arm into itself) says which one failed.
            return None, (f"split turning {split.turn_deg:+.0f} deg (cup "
                          f"{split.pick_yaw_deg:+.0f} -> {split.place_yaw_deg:+.0f} deg): "
                          f"{e}"), clearance_hit

    def built_contact(self, move: PlannedMove, trajectory, built,
                      step: float = CHECK_STEP) -> str:
        """Where the arm comes closer to a built stick (`built`: (x, y, z, yaw) centres)
        than BUILT_CLEARANCE along the trajectory (move, then home), said in one line; ""
        where it keeps clear. The cup's body counts only while it holds nothing and is not
        rising off the stick it let go: holding, it lies inside the held stick's
        footprint, whose carry and descent are checked on their own; just let go, it rises
        from the placed stick's top, beside any stick of the same level by the design's
        own gap."""
        if not len(built):
            return ""
        built = list(built)[:self.world.slots]
        self.world.set(built, PARKED)
        on = [t for t, is_on in move.suction if is_on]
        off = [t for t, is_on in move.suction if not is_on]
        t_pick = on[0] if on else np.inf
        t_off = off[-1] if off else np.inf
        t_risen = min((w.time for w in move.waypoints if w.time > t_off + 1e-9), default=np.inf)
        for t in sample_times(trajectory, step):
            arm, cup = self.world.arm_to_built(trajectory.value(t).ravel())
            cup_counts = t <= t_pick or t >= t_risen
            for c in (arm, cup) if cup_counts else (arm,):
                if c.distance < BUILT_CLEARANCE:
                    x, y, z, _ = built[c.slot]
                    stick = (f"the built stick at ({x:.3f}, {y:.3f}) m, level "
                             f"{round(z / lab.STICK_HEIGHT + 0.5)},")
                    return (ArmContact(float(t), c.distance, c.part, stick).describe() +
                            f" (needs {1000 * BUILT_CLEARANCE:.0f} mm)")
        return ""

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
