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

import dataclasses
import enum
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from drake_bridge import lab
from drake_bridge.design.bridge import BridgeDesign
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
    MoveKind,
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


@dataclass(frozen=True, kw_only=True)
class PlacementRequest:
    """One placement to plan: the stick as seen (`stick`: where it lies, its yaw), where
    the cup goes down on it (`pick_xy`; the top at `pick_top_z`), where its centre's top
    goes (`place_xyz`), the design whose first `index` placements are built, and the arm's
    joints `q` at time `t`. The carry clears `built` ((x, y, z, yaw) centres; default: the
    built placements' targets); `slide_in`: whether the slide-in may be tried."""

    stick: StickPose
    pick_xy: tuple[float, float]
    place_xyz: tuple[float, float, float]
    built_design: BridgeDesign
    index: int
    q: np.ndarray
    t: float
    slide_in: bool = True
    built: Sequence[Sequence[float]] | None = None
    pick_top_z: float = lab.STICK_HEIGHT
    name: str | None = None


class FailureKind(enum.StrEnum):
    """Which check a rotation split failed."""

    MOVE = "move"                   # the move itself: a split, IK, a carry, TOPPRA's timing
    SELF_CONTACT = "self_contact"   # the arm runs into itself (arm_clearance.py)
    BUILT_CONTACT = "built_contact"  # the arm comes too close to a built stick


@dataclass(frozen=True)
class SplitFailure:
    """One rotation split that did not plan: the split, which check failed, and why; and
    which primitive's move was checked (None where the move itself failed)."""

    split: RotationSplit
    kind: FailureKind
    message: str
    move_kind: MoveKind | None = None

    def describe(self) -> str:
        """Named by its split: a caller reporting the retry (a split TOPPRA could not
        time, or that runs the arm into itself) says which one failed."""
        return (f"split turning {self.split.turn_deg:+.0f} deg (cup "
                f"{self.split.pick_yaw_deg:+.0f} -> {self.split.place_yaw_deg:+.0f} deg): "
                f"{self.message}")

    def to_json(self) -> dict[str, object]:
        return {"turn_deg": self.split.turn_deg, "pick_yaw_deg": self.split.pick_yaw_deg,
                "place_yaw_deg": self.split.place_yaw_deg, "kind": str(self.kind),
                "message": self.message}


@dataclass(frozen=True, kw_only=True)
class PlannedPlacement:
    """A planned placement: the move (pick to above the placed stick), the way home, both
    as one trajectory, which primitive placed it, the split used, the splits tried before
    it that did not plan and, where a slide-in was tried, its note (planned, or why not;
    without the placement's number) and the straight descent's clearance (m) that made it
    needed."""

    move: PlannedMove
    home: PiecewisePolynomial
    trajectory: PiecewisePolynomial
    kind: MoveKind
    split: RotationSplit
    failed_first: tuple[SplitFailure, ...] = ()
    note: str = ""
    descent_clearance: float | None = None


@dataclass(frozen=True)
class NoPlacement:
    """No split planned: each one's failure, in the order tried."""

    failures: tuple[SplitFailure, ...]


PlacementPlan = PlannedPlacement | NoPlacement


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

    def splits(self, stick_xy: Sequence[float], stick_yaw_deg: float,
               place_xyz: Sequence[float], target_yaw_deg: float,
               pick_z: float = lab.STICK_HEIGHT) -> list[RotationSplit]:
        """Rotation splits to try: the report's rule (either end first), then each end
        first on its own (a sequence can fail on an IK branch the other avoids)."""
        pick_xyz = (stick_xy[0], stick_xy[1], pick_z)
        out: list[RotationSplit] = []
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

    def plan(self, request: PlacementRequest, splits: Iterable[RotationSplit]) -> PlacementPlan:
        """The first of `splits` whose move (top-down, or the slide-in where a straight
        descent passes too close to what is built) and way home plan and keep the arm
        clear (PlannedPlacement, with the failures of the splits before it), or
        NoPlacement with every split's failure."""
        failures: list[SplitFailure] = []
        if request.built is None:
            request = dataclasses.replace(
                request, built=request.built_design.world_targets()[:request.index])
        for split in splits:
            found = self._plan_split(request, split, over_built=False)
            if isinstance(found, SplitFailure) and found.kind is not FailureKind.MOVE and \
                    found.move_kind == MoveKind.TOP_DOWN:
                # A top-down move the arm's checks refused: then with the transit over
                # what is built.
                retry = self._plan_split(request, split, over_built=True)
                if isinstance(retry, PlannedPlacement):
                    found = retry
            if isinstance(found, PlannedPlacement):
                return dataclasses.replace(found, failed_first=tuple(failures))
            failures.append(found)
        return NoPlacement(tuple(failures))

    def _plan_split(self, r: PlacementRequest, split: RotationSplit,
                    over_built: bool) -> PlannedPlacement | SplitFailure:
        """The placement with this split, or its failure (which check failed)."""
        cfg = self.slide_in
        kind, stage = MoveKind.TOP_DOWN, FailureKind.MOVE
        try:
            move, note, descent = None, "", None
            if r.index > 0 and r.slide_in:
                clearance = top_down_clearance(self.world, self.kin, r.stick, split,
                                               r.built_design, r.index, cfg)
                if clearance < cfg.clearance:
                    move, note = slide_in_move(
                        self.world, self.kin, self.arm_plant, r.q,
                        StickPose(r.pick_xy[0], r.pick_xy[1], r.stick.yaw_deg), split,
                        r.built_design, r.index, r.t, self.limits, cfg)
                    descent = clearance
                    kind = MoveKind.SLIDE_IN if move is not None else MoveKind.TOP_DOWN
            if move is None:
                move = rotate_and_move(self.kin, self.arm_plant, r.q, r.pick_xy, r.pick_top_z,
                                       r.place_xyz[:2], r.place_xyz[2], split, r.t,
                                       self.limits, name=r.name or f"placement_{r.index}",
                                       built=r.built, over_built=over_built)
            home = self.way_home(move.waypoints[-1].q, move.end_time)
            trajectory = concatenate([move.trajectory, home])
            if self.arm_clearance is not None:
                stage = FailureKind.SELF_CONTACT
                hit = self.arm_clearance.check(trajectory)
                if hit is not None:
                    raise PlanningError(hit.describe())
            stage = FailureKind.BUILT_CONTACT
            contact = self.built_contact(move, trajectory,
                                         r.built if r.built is not None else [])
            if contact:
                raise PlanningError(contact)
            return PlannedPlacement(move=move, home=home, trajectory=trajectory, kind=kind,
                                    split=split, note=note, descent_clearance=descent)
        except (RotationError, PlanningError) as e:
            return SplitFailure(split, stage, str(e),
                                None if stage is FailureKind.MOVE else kind)

    def built_contact(self, move: PlannedMove, trajectory: PiecewisePolynomial,
                      built: Sequence[Sequence[float]], step: float = CHECK_STEP) -> str:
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

    def way_home(self, q_from: np.ndarray, t0: float) -> PiecewisePolynomial:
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
