"""BridgePlanner: the lab's task as a state machine inside the diagram.

  observe  the arm is at home, out of the camera's view; on the first camera frame taken
           after it got there: measure where the last stick landed, re-solve the next
           placement on the measured build (receding.py), choose the nearest detected
           stick the arm can reach and turn as the rotation rule allows, and plan its
           pick-rotate-place (top-down, or the diagonal slide-in where a straight descent
           would pass too close to what is built) followed by the way back home; every
           motion is checked against the arm running into itself (arm_clearance.py).
           When no stick places as it lies, one is first turned where it lies.
  execute  follow that trajectory; switch the suction on its schedule; check the grip
           after the pick (nothing held: an empty pick, retried once, then the stick is
           skipped; sealed off centre: let go, the same) and during the carry (lost: a
           dropped stick, looked for where it fell, even on the bridge's site, where it
           must not stay). A placed stick is measured near where it was released; gone
           from there, it fell off and the placement is tried again once.
  settle   after the last release (or when the build stops): hold home for the settling
           window the outcome is measured over.
  done     nothing more to do.

Every fault is an event in the state (time, kind, detail); none raises.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.trajectories import PiecewisePolynomial

from drake_bridge import lab
from drake_bridge.design.bridge import BridgeDesign
from drake_bridge.motion.placement import PlacementPlanner
from drake_bridge.motion.primitives import (
    HOVER,
    SUCTION_DWELL,
    MotionLimits,
    PlannedMove,
    PlanningError,
    Waypoint,
    time_parameterize,
)
from drake_bridge.motion.rotation import RotationError, plan_rotation
from drake_bridge.motion.slide_in import (
    SlideInConfig,
)
from drake_bridge.perception.system import Detections
from drake_bridge.robot import MIN_PICK_RADIUS, base_radius
from drake_bridge.scenario import Random, Scenario, StickPose, footprint_gap, stick_fits
from drake_bridge.station.arm_controller import hold_trajectory
from drake_bridge.task.receding import (
    MeasuredStick,
    NextTarget,
    measured_placements,
    next_target,
    target_pose,
)

SAME_STICK = 0.015       # m: detections this close are the same stick
BRIDGE_SITE_MARGIN = 0.015  # m around the design's footprint where no stick is picked
OFF_CENTRE = 0.003       # m: a seal farther than this from the stick is let go
RELEASE_GATE = 0.006     # m: the placed stick is seen this close to where it was released
BUILT_SEEN = 0.003       # m: a detection this close to a built stick is that stick
TURN_STEPS_DEG = (90.0, -90.0, 45.0, -45.0, 135.0, -135.0)  # a stick turned where it lies
TURN_CLEARANCE = 0.005   # m: a turned stick's footprint keeps this far from the others
# A stick may be turned where it lies this many times: the placement is planned from the
# yaw the turn aims at, and the yaw it lands at can fall in a narrow pocket where the IK
# branch flips (measured: optimal seed 24 at 2 ms, turned to 177.29 deg, plans from 177.0
# and 178.0 deg but not from there).
MAX_TURNS = 2
DROP_SEARCH = 0.10       # m: a stick lost in the carry is looked for this far from the cup
# A detection not seen whole (a built stick partly hidden by the ones above it) is that
# built stick if, carried along its camera ray to its level, it is this close to where it
# was measured (SAME_STICK plus the 5 mm a stick on a stack is seen off its true place);
# one seen whole must be within BUILT_SEEN, its axis within FOREIGN_YAW_DEG.
BUILT_MATCH = SAME_STICK + 0.005
FOREIGN_YAW_DEG = 15.0
CLEAR_GRID = 0.02        # m: spacing of the table spots tried for a stick picked off the towers


class Phase(enum.Enum):
    """Where the task is (see the module docstring)."""

    OBSERVE = "observe"
    EXECUTE = "execute"
    SETTLE = "settle"
    DONE = "done"


@dataclass(frozen=True)
class Event:
    time: float
    kind: str
    detail: str
    placement: int | None = None


@dataclass(frozen=True)
class PlacementRecord:
    """One placement as planned and as seen: design, re-solved target, where the arm held
    it at release (the arm's measured joints through the kinematics, the stick centred
    under the cup as picked), and where the camera then saw it."""

    placement: int
    level: int
    design_xyz_yaw_rad: tuple[float, float, float, float]
    target_xyz_yaw_rad: tuple[float, float, float, float]
    shift_mm: float
    predicted_margin_mm: float
    measured: MeasuredStick | None = None
    kind: str = "top_down"
    released_xyz_yaw_deg: tuple[float, float, float, float] | None = None


@dataclass(frozen=True)
class Cycle:
    """One pick-place in progress."""

    placement: int
    stick_xy: tuple[float, float]    # where the camera saw the stick
    pick_xy: tuple[float, float]     # where the cup went down (the same, unless injected)
    grip_check_time: float     # the suction has had its dwell: something must be held
    release_time: float
    end_time: float            # back home
    aborted: bool = False
    grip_confirmed: bool = False
    kind: str = "place"        # or "turn": the stick is put back down where it lay, turned;
    #                            or "clear": a stick lying on the towers is put on the table


@dataclass(frozen=True)
class SentMove:
    """A trajectory the planner sent to the arm: when, for what (a "place", "turn" or
    "clear" cycle, or an "abort" straight home) and the move itself (its waypoints, its
    suction switching; the trajectory includes the way home)."""

    time: float
    kind: str
    placement: int
    move: PlannedMove


@dataclass(frozen=True)
class TaskState:
    phase: Phase
    trajectory: PiecewisePolynomial
    suction: tuple[tuple[float, bool], ...] = ()
    ready_time: float = 0.0
    next_placement: int = 0
    cycle: Cycle | None = None
    built: tuple[MeasuredStick, ...] = ()
    records: tuple[PlacementRecord, ...] = ()
    attempts: tuple[tuple[tuple[float, float], int], ...] = ()
    avoid: tuple[tuple[float, float], ...] = ()   # sticks never to pick again
    turned: tuple[tuple[float, float], ...] = ()  # sticks turned where they lay, once a turn
    dropped_at: tuple[tuple[float, float], ...] = ()  # where the cup was when a stick was lost
    reported: tuple[tuple[str, tuple[float, float]], ...] = ()  # (kind, where): said once
    # Counters the decisions use (never the event log):
    fell_retried: tuple[int, ...] = ()   # placements tried again after their stick fell off
    clear_tries: int = 0                 # picks of a lost stick off the towers
    events: tuple[Event, ...] = ()
    settle_start: float = math.nan
    done_time: float = math.nan
    stop_reason: str = ""
    last_release: float = math.nan
    sent: tuple[SentMove, ...] = ()   # every trajectory sent to the arm, in order

    def __deepcopy__(self, memo):
        # Never changed once made (frozen, tuples, trajectories only ever replaced), so the
        # copies Drake makes of the abstract state at every update can share it: deep-
        # copying the trajectory there cost ~9 % of a build's wall time.
        return self


@dataclass
class PlannerConfig:
    update_period: float = 0.05
    settle_before_observe: float = 0.2  # s at home before a frame counts
    settle_window: float = 3.0
    max_pick_attempts: int = 2
    limits: MotionLimits = field(default_factory=MotionLimits)
    slide_in: SlideInConfig = field(default_factory=SlideInConfig)
    friction: float = 0.0


def _cycle(placement: int, stick_xy, pick_xy, move, home, kind: str = "place") -> Cycle:
    """The cycle of a planned move: the grip is checked after the suction's dwell at the
    pick, the release is when it switches off, the cycle ends back home."""
    on_time = next(when for when, on in move.suction if on)
    off_time = next(when for when, on in move.suction if not on)
    return Cycle(placement, stick_xy, pick_xy, on_time + SUCTION_DWELL, off_time,
                 home.end_time(), kind=kind)


def _seen_whole(d) -> bool:
    """A detection with all three blocks fitted and a yaw (not one end, not unresolved)."""
    return d.resolved and len(d.blocks) == 3 and math.isfinite(d.yaw_deg)


def same_stick(a, b) -> bool:
    """Whether two table positions (x, y) are the same stick: closer than SAME_STICK. The
    one definition the planner's per-stick memory (attempts, turns, sticks to avoid, faults
    said once) uses."""
    return math.hypot(a[0] - b[0], a[1] - b[1]) < SAME_STICK


class BridgePlanner(LeafSystem):
    """The task planner (see the module docstring).

    Input ports:
      detections: Detections from the PerceptionSystem.
      arm_state: [q, v] of the arm (12).
      sealed: 1 while the suction cup holds something (its vacuum sensor) (1).
    Output ports:
      trajectory: the joint trajectory command (abstract PiecewisePolynomial).
      suction_on: 1 while the vacuum is commanded on (1).
      perceive: 1 while the planner is looking (observe phase), for the perception's
        `enabled` input: frames are rendered only then (1).
      settle_start: when the settling window opened (s; NaN before) (1).
      status: the TaskState (abstract): phase, events, placements, settling window.
    State (abstract): the TaskState, advanced by periodic unrestricted updates.
    """

    def __init__(self, scenario: Scenario, design: BridgeDesign, camera_centre=None,
                 config: PlannerConfig | None = None, progress=None,
                 placements: PlacementPlanner | None = None):
        super().__init__()
        self._cfg = config or PlannerConfig()
        # Plans every move (the open-loop plan's own path); made here unless given.
        self._placements = placements or PlacementPlanner(
            scenario, len(design.placements), self._cfg.limits, self._cfg.slide_in)
        self._scenario, self._design = scenario, design
        self._kin = self._placements.kin
        self._arm_plant = self._placements.arm_plant
        self._q_home = self._placements.q_home
        self._camera_centre = None if camera_centre is None else np.asarray(camera_centre, float)
        self._progress = progress
        self._targets = design.world_targets()
        ys = [t[1] for t in self._targets]
        hx = design.centre_xy[0]
        across = BRIDGE_SITE_MARGIN + lab.STICK_WIDTH / 2
        along = BRIDGE_SITE_MARGIN + lab.STICK_LENGTH / 2
        self._site = (hx - across, hx + across, min(ys) - along, max(ys) + along)

        self.DeclareAbstractInputPort("detections", AbstractValue.Make(Detections()))
        self.DeclareVectorInputPort("arm_state", 12)
        self.DeclareVectorInputPort("sealed", 1)
        initial = TaskState(Phase.OBSERVE, hold_trajectory(self._q_home),
                            ready_time=self._cfg.settle_before_observe)
        self._state = self.DeclareAbstractState(AbstractValue.Make(initial))
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._cfg.update_period, 0.0, self._update)
        self.DeclareAbstractOutputPort(
            "trajectory", lambda: AbstractValue.Make(hold_trajectory(self._q_home)),
            self._calc_trajectory, {self.abstract_state_ticket(self._state)})
        self.DeclareVectorOutputPort(
            "suction_on", 1, self._calc_suction,
            {self.abstract_state_ticket(self._state), self.time_ticket()})
        self.DeclareVectorOutputPort(
            "perceive", 1, lambda context, out: out.SetAtIndex(
                0, 1.0 if self._task(context).phase is Phase.OBSERVE else 0.0),
            {self.abstract_state_ticket(self._state)})
        self.DeclareVectorOutputPort(
            "settle_start", 1, lambda context, out: out.SetAtIndex(
                0, self._task(context).settle_start),
            {self.abstract_state_ticket(self._state)})
        self.DeclareStateOutputPort("status", self._state)

    # ---- outputs ----

    def _task(self, context) -> TaskState:
        return context.get_abstract_state(self._state).get_value()

    def _calc_trajectory(self, context, output) -> None:
        output.set_value(self._task(context).trajectory)

    def _calc_suction(self, context, output: BasicVector) -> None:
        t, on = context.get_time(), False
        for when, value in self._task(context).suction:
            if when <= t + 1e-9:
                on = value
        output.SetAtIndex(0, 1.0 if on else 0.0)

    # ---- the state machine ----

    def _update(self, context, state) -> None:
        s = self._task(context)
        t = context.get_time()
        if s.phase is Phase.OBSERVE:
            detections: Detections = self.get_input_port(0).Eval(context)
            if t + 1e-9 < s.ready_time or not detections.time >= s.ready_time - 1e-9:
                return
            q = self.get_input_port(1).Eval(context)[:6]
            s = self._observe_and_plan(s, detections, q, t)
        elif s.phase is Phase.EXECUTE:
            s = self._watch(s, context, t)
        elif s.phase is Phase.SETTLE and t >= s.done_time - 1e-9:
            s = dataclasses.replace(s, phase=Phase.DONE)
            self._say(f"done at t = {t:.1f} s: {s.stop_reason}")
        else:
            return
        state.get_mutable_abstract_state(self._state).set_value(s)

    def _say(self, text: str) -> None:
        if self._progress is not None:
            self._progress(text)

    def _event(self, s: TaskState, t: float, kind: str, detail: str,
               placement: int | None = None) -> TaskState:
        self._say(f"t = {t:6.1f} s  {kind}: {detail}")
        return dataclasses.replace(s, events=s.events + (Event(t, kind, detail, placement),))

    def _send(self, s: TaskState, t: float, kind: str, placement: int, move: PlannedMove,
              trajectory, home_end: float) -> TaskState:
        """Record a trajectory sent to the arm: `move`'s waypoints and suction, then home."""
        waypoints = list(move.waypoints) + [
            Waypoint("home", home_end, self._q_home, self._kin.fk(self._q_home))]
        sent = SentMove(t, kind, placement, PlannedMove(
            f"{kind}_{placement}", move.kind, trajectory, waypoints, list(move.suction)))
        return dataclasses.replace(s, sent=s.sent + (sent,))

    def _report_once(self, s: TaskState, t, kind, xy, detail, placement=None) -> TaskState:
        if any(k == kind and same_stick(xy, where) for k, where in s.reported):
            return s
        s = dataclasses.replace(s, reported=s.reported + ((kind, tuple(xy)),))
        return self._event(s, t, kind, detail, placement)

    def _stop(self, s: TaskState, t: float, reason: str) -> TaskState:
        """Into the settling window: from now (the arm home, after the last release) for
        settle_window seconds; the outcome is measured over it."""
        return dataclasses.replace(s, phase=Phase.SETTLE, settle_start=t, stop_reason=reason,
                                   done_time=t + self._cfg.settle_window, cycle=None)

    # -- observe: measure, re-solve, choose, plan --

    def _at_height(self, d, top_z: float) -> tuple[float, float]:
        """A detection (seen on the block-top plane at table level) moved along its camera
        ray to the plane z = top_z: where a stick on a stack really is."""
        if self._camera_centre is None:
            return d.x, d.y
        c = self._camera_centre
        k = (top_z - c[2]) / (lab.STICK_HEIGHT - c[2])
        return c[0] + k * (d.x - c[0]), c[1] + k * (d.y - c[1])

    def _measure_last(self, s: TaskState, detections: Detections, t: float) -> TaskState:
        """Where the last stick landed: the resolved detection nearest to where the arm
        released it (within RELEASE_GATE). None there, but the stick below seen whole
        where it was built: the new one fell off, and the placement is tried again (once).
        (Position alone cannot tell a stick from the one below it when the level's offset
        equals the camera's parallax over one level, ~8 mm at the default camera; the
        release pose decides: a stick seen where it was released is the new one.)"""
        c = s.cycle
        record = s.records[-1]
        x, y, z, _ = record.target_xyz_yaw_rad
        released = record.released_xyz_yaw_deg
        ref = released[:2] if released is not None else (x, y)
        top_z = z + lab.STICK_HEIGHT / 2
        best, nearest = None, math.inf
        for d in detections.sticks:
            p = self._at_height(d, top_z)
            dist = math.hypot(p[0] - ref[0], p[1] - ref[1])
            if not d.resolved:
                continue
            nearest = min(nearest, dist)
            if dist < RELEASE_GATE and (best is None or dist < best[0]):
                best = (dist, p, d.yaw_deg)
        if best is None:
            below = [d for d in detections.sticks if d.resolved and
                     math.dist(self._at_height(d, top_z), (x, y)) < 0.03 and
                     self._built_seen(d, s) < BUILT_SEEN]
            if below and c.placement not in s.fell_retried:
                s = self._event(s, t, "placement_fell",
                                f"placement {c.placement}: no stick seen within "
                                f"{1000 * RELEASE_GATE:.0f} mm of its release (nearest "
                                f"{1000 * nearest:.0f} mm), and the stick below is seen whole "
                                "where it was built: the new one fell off; the placement is "
                                "tried again", c.placement)
                return dataclasses.replace(s, records=s.records[:-1], cycle=None,
                                           fell_retried=s.fell_retried + (c.placement,))
            unresolved = [d.reason for d in detections.sticks if not d.resolved and
                          math.dist(self._at_height(d, top_z), (x, y)) < 0.03]
            s = self._event(s, t, "placement_not_seen",
                            f"placement {c.placement}: no stick seen within "
                            f"{1000 * RELEASE_GATE:.0f} mm of where it was released "
                            f"(nearest {1000 * nearest:.0f} mm; frame at "
                            f"t = {detections.time:.2f} s"
                            + (f"; unresolved there: {unresolved[0]}" if unresolved else "")
                            + ")", c.placement)
            return self._stop(s, t, f"placement {c.placement} was not where it was put")
        _, (mx, my), yaw = best
        m = MeasuredStick(c.placement, record.level, mx, my, yaw)
        records = s.records[:-1] + (dataclasses.replace(record, measured=m),)
        self._say(f"t = {t:6.1f} s  placed {c.placement + 1} of {len(self._targets)}: seen "
                  f"{1000 * (my - y):+.1f} mm along the axis, {1000 * (mx - x):+.1f} mm across")
        return dataclasses.replace(s, built=s.built + (m,), records=records,
                                   next_placement=c.placement + 1, cycle=None)

    def _observe_and_plan(self, s: TaskState, detections: Detections, q, t: float) -> TaskState:
        if s.cycle is not None and not s.cycle.aborted and s.cycle.kind == "place":
            s = self._measure_last(s, detections, t)
            if s.phase is not Phase.OBSERVE:
                return s
        s = dataclasses.replace(s, cycle=None)
        index = s.next_placement
        foreign = self._dropped_on_towers(detections, s)
        if foreign:
            d = foreign[0]
            where = (f"seen at ({d.x:.3f}, {d.y:.3f}) m"
                     + (f", yaw {d.yaw_deg:.0f} deg" if d.resolved else f" ({d.reason})"))
            tries = s.clear_tries
            planned = None
            if _seen_whole(d) and tries < 2:
                planned, s = self._plan_clear(s, d, index, q, t, detections.sticks, where)
            if planned is not None:
                return planned
            s = self._event(s, t, "stick_on_bridge",
                            f"placement {index}: a stick lost in the carry lies on the built "
                            f"towers, {where}; it cannot be picked off"
                            + (f" ({tries} tries)" if tries else
                               " (not seen whole, or no move lifts it clear)")
                            + ": the build stops", index)
            return self._stop(s, t, "a dropped stick lies on the built towers")
        if index >= len(self._targets):
            return self._stop(s, t, "built")
        target = next_target(self._design, list(s.built), index, self._cfg.friction)
        if target.collapse_predicted:
            s = self._event(s, t, "predicted_collapse",
                            f"placement {index}: the analysis predicts the build falls with "
                            f"any placement within 3 mm (best margin "
                            f"{target.predicted_margin_mm:.2f} mm); the build stops", index)
            return self._stop(s, t, "predicted collapse")
        if target.shift_mm:
            s = self._event(s, t, "replanned",
                            f"placement {index}: shifted {target.shift_mm:+.0f} mm to keep "
                            f"{target.predicted_margin_mm:.2f} mm margin (design offset: "
                            f"{target.design_margin_mm:.2f} mm)", index)
        x, y, z, yaw = target_pose(self._design, target.placement)
        candidates = []
        for d in detections.sticks:
            xy = (d.x, d.y)
            if self._on_bridge(d, s) and not self._lost_on_site(d, s):
                continue
            if any(same_stick(xy, a) for a in s.avoid):
                continue
            if not d.resolved:
                s = self._report_once(s, t, "unresolved_stick", xy,
                                      f"stick at ({d.x:.3f}, {d.y:.3f}) m not resolved by "
                                      f"perception ({d.reason}); not picked")
                continue
            candidates.append(d)
        candidates.sort(key=lambda d: math.hypot(d.x - x, d.y - y))
        for d in candidates:
            planned, s = self._plan_cycle(s, d, target, index, q, t)
            if planned is not None:
                return planned
        for d in candidates:  # none places as it lies: turn one where it lies first
            if sum(same_stick((d.x, d.y), a) for a in s.turned) >= MAX_TURNS:
                continue
            planned, s = self._plan_turn(s, d, target, index, q, t, detections.sticks)
            if planned is not None:
                return planned
        s = self._event(s, t, "no_stick",
                        f"placement {index}: no detected stick can be picked and placed there",
                        index)
        return self._stop(s, t, f"no stick left for placement {index}")

    def _built_seen(self, d, s: TaskState) -> float:
        """How far (m) a detection is from the nearest built stick, carried along its camera
        ray to that stick's top."""
        return min((math.dist(self._at_height(d, m.level * lab.STICK_HEIGHT), (m.x, m.y))
                    for m in s.built), default=math.inf)

    def _on_bridge(self, d, s: TaskState) -> bool:
        """Whether a detection is part of what is built: inside the bridge's footprint, or,
        carried along its camera ray to a built level's height, on a built stick (a stick
        on a stack is seen off the footprint on the table-level plane)."""
        site = self._site
        if site[0] <= d.x <= site[1] and site[2] <= d.y <= site[3]:
            return True
        return self._built_seen(d, s) < SAME_STICK + 0.005

    def _is_built(self, d, s: TaskState) -> bool:
        """Whether a detection is one of the built sticks seen again: a stick seen whole
        within BUILT_SEEN of where one was measured (carried along its ray to that
        stick's level) with its axis; a stick not seen whole (a built one partly hidden
        by those above it) near one. A stick lying on top of a built one, seen whole a few
        mm off it, is not."""
        for m in s.built:
            dist = math.dist(self._at_height(d, m.level * lab.STICK_HEIGHT), (m.x, m.y))
            if not _seen_whole(d):
                if dist < BUILT_MATCH:
                    return True
                continue
            axis = abs((d.yaw_deg - m.yaw_deg + 90.0) % 180.0 - 90.0)
            if dist < BUILT_SEEN and axis < FOREIGN_YAW_DEG:
                return True
        return False

    def _built_centres(self, s: TaskState) -> list:
        """The built sticks as measured, as world (x, y, z, yaw) centres (what a carry clears)."""
        return BridgeDesign(self._design.name, measured_placements(self._design, list(s.built)),
                            self._design.centre_xy).world_targets()

    def _resting_level(self, d, s: TaskState) -> int:
        """The level a stick lying on the towers rests at: one above the highest built
        stick it is seen over (carried along its ray to that stick's top)."""
        under = [m.level for m in s.built
                 if math.dist(self._at_height(d, m.level * lab.STICK_HEIGHT), (m.x, m.y))
                 < lab.STICK_LENGTH / 2]
        return max(under, default=0) + 1

    def _plan_clear(self, s: TaskState, d, index: int, q, t: float, others, where: str):
        """Pick a stick lying on the towers off them (its top at its resting level) and put
        it down on the table at the nearest free spot, out of the bridge's site and clear
        of the other sticks: (the new state in 'execute', s) or (None, s)."""
        level = self._resting_level(d, s)
        top_z = level * lab.STICK_HEIGHT
        px, py = self._at_height(d, top_z)
        built = self._built_centres(s)
        x0, x1, y0, y1 = Random().region   # where random layouts put sticks to pick
        spots = [(x, y) for x in np.arange(x0, x1 + 1e-9, CLEAR_GRID)
                 for y in np.arange(y0, y1 + 1e-9, CLEAR_GRID)]
        spots.sort(key=lambda p: math.hypot(p[0] - px, p[1] - py))
        site = self._site
        tried = 0
        for sx, sy in spots:
            if site[0] - 0.05 <= sx <= site[1] + 0.05 and site[2] - 0.05 <= sy <= site[3] + 0.05:
                continue
            if base_radius(self._kin, sx, sy) < MIN_PICK_RADIUS + 0.02:
                continue
            footprint = StickPose(float(sx), float(sy), d.yaw_deg)
            if not stick_fits(footprint, self._scenario.markers) or any(
                    footprint_gap(footprint, StickPose(o.x, o.y, o.yaw_deg)) < TURN_CLEARANCE
                    for o in others if o is not d and math.isfinite(o.yaw_deg)):
                continue
            place_xyz = (float(sx), float(sy), lab.STICK_HEIGHT)
            splits = self._splits(d, place_xyz, d.yaw_deg, pick_z=top_z)
            found, _ = self._find_move(StickPose(px, py, d.yaw_deg), (px, py), splits,
                                       place_xyz, self._design, 0, q, t, slide_in=False,
                                       built=built, pick_top_z=top_z)
            tried += 1
            if found is None:
                if tried >= 8:
                    break
                continue
            move, home, trajectory = found.move, found.home, found.trajectory
            cycle = _cycle(index, (d.x, d.y), (px, py), move, home, kind="clear")
            s = self._event(s, t, "stick_off_bridge",
                            f"placement {index}: a stick lost in the carry lies on the built "
                            f"towers ({where}, resting at level {level}); it is picked off "
                            f"and put down at ({sx:.3f}, {sy:.3f}) m", index)
            s = dataclasses.replace(s, clear_tries=s.clear_tries + 1)
            s = self._send(s, t, "clear", index, move, trajectory, home.end_time())
            return dataclasses.replace(s, phase=Phase.EXECUTE, trajectory=trajectory,
                                       suction=tuple(move.suction), cycle=cycle), s
        return None, s

    def _dropped_on_towers(self, detections: Detections, s: TaskState) -> list:
        """Sticks lost in the carry that lie on the built towers: detections on the bridge,
        within DROP_SEARCH of where a stick was lost, that are not a built stick seen
        again and not lying on the table at the site (those are picked up)."""
        if not s.dropped_at or not s.built:
            return []
        return [d for d in detections.sticks
                if any(math.hypot(d.x - p[0], d.y - p[1]) < DROP_SEARCH for p in s.dropped_at)
                and self._on_bridge(d, s) and not self._lost_on_site(d, s)
                and not self._is_built(d, s)]

    def _lost_on_site(self, d, s: TaskState) -> bool:
        """Whether a detection on the bridge's site is a stick lost from the cup there, not a
        built one: it must be picked up (it lies where the bridge goes)."""
        return d.resolved and self._built_seen(d, s) > SAME_STICK + 0.005 and any(
            math.hypot(d.x - p[0], d.y - p[1]) < DROP_SEARCH for p in s.dropped_at)

    def _attempts(self, s: TaskState, xy) -> int:
        return max([n for key, n in s.attempts if same_stick(key, xy)], default=0)

    def _plan_cycle(self, s: TaskState, d, target: NextTarget, index: int, q, t: float):
        """(the new state in 'execute', s) if the stick could be planned, else (None, s)."""
        x, y, z, yaw = target_pose(self._design, target.placement)
        top_z = z + lab.STICK_HEIGHT / 2
        stick = StickPose(d.x, d.y, d.yaw_deg)
        attempt = self._attempts(s, (d.x, d.y)) + 1
        r = base_radius(self._kin, d.x, d.y)
        if r < MIN_PICK_RADIUS:
            s = self._report_once(s, t, "unreachable_stick", (d.x, d.y),
                                  f"stick at ({d.x:.3f}, {d.y:.3f}) m is {r:.3f} m from the "
                                  f"arm's base axis (< {MIN_PICK_RADIUS} m: a top-down pick "
                                  "there folds the arm onto its base)")
            return None, dataclasses.replace(s, avoid=s.avoid + ((d.x, d.y),))
        splits = self._splits(d, (x, y, top_z), math.degrees(yaw))
        if not splits:
            s = self._report_once(s, t, "unreachable_stick", (d.x, d.y),
                                  f"stick at ({d.x:.3f}, {d.y:.3f}) m: no pick/place split "
                                  "turns it onto the placement within the joint limits")
            s = dataclasses.replace(s, avoid=s.avoid + ((d.x, d.y),))
            return None, s
        pick = (d.x, d.y)
        built_design = BridgeDesign(self._design.name,
                                    measured_placements(self._design, list(s.built))
                                    + [target.placement],
                                    self._design.centre_xy)
        found, errors = self._find_move(stick, pick, splits, (x, y, top_z), built_design,
                                        index, q, t)
        if found is None:
            s = self._report_once(s, t, "plan_failed", (d.x, d.y),
                                  f"placement {index} with the stick at ({d.x:.3f}, {d.y:.3f})"
                                  f" m: {'; '.join(errors)}", index)
            return None, s
        move, home, trajectory = found.move, found.home, found.trajectory
        kind, note, split = found.kind, found.note, found.split
        if note:
            s = self._event(s, t, "slide_in" if kind == "slide_in" else "slide_in_fallback",
                            note, index)
        cycle = _cycle(index, (d.x, d.y), pick, move, home)
        suction = tuple(move.suction)
        design_pose = self._targets[index]
        record = PlacementRecord(index, target.placement.level, tuple(design_pose),
                                 (x, y, z, yaw), target.shift_mm, target.predicted_margin_mm,
                                 None, kind)
        self._say(f"t = {t:6.1f} s  placement {index + 1} of {len(self._targets)}: stick at "
                  f"({d.x:.3f}, {d.y:.3f}) m, turn {split.turn_deg:+.0f} deg, {kind}"
                  + (f" (attempt {attempt})" if attempt > 1 else ""))
        attempts = tuple((k, n) for k, n in s.attempts if not same_stick(k, (d.x, d.y))) + \
            (((d.x, d.y), attempt),)
        sent = self._send(s, t, "place", index, move, trajectory, home.end_time())
        return dataclasses.replace(sent, phase=Phase.EXECUTE, trajectory=trajectory,
                                   suction=suction, cycle=cycle,
                                   records=s.records + (record,), attempts=attempts), s

    def _find_move(self, stick: StickPose, pick, splits, place_xyz, built_design, index: int,
                   q, t: float, slide_in: bool = True, built=None,
                   pick_top_z: float = lab.STICK_HEIGHT):
        """PlacementPlanner.plan: (PlannedPlacement, errors) or (None, errors)."""
        return self._placements.plan(stick, pick, splits, place_xyz, built_design, index, q,
                                     t, slide_in=slide_in, built=built,
                                     pick_top_z=pick_top_z)

    def _plan_turn(self, s: TaskState, d, target: NextTarget, index: int, q, t: float,
                   others):
        """Turn a stick no split can place where it lies (pick, turn by TURN_STEPS_DEG,
        put down), when the placement then plans from its new yaw and its turned footprint
        keeps clear of the other sticks: (the new state in 'execute', s) or (None, s)."""
        x, y, z, yaw = target_pose(self._design, target.placement)
        place_xyz = (x, y, z + lab.STICK_HEIGHT / 2)
        here = (d.x, d.y, lab.STICK_HEIGHT)
        built = self._built_centres(s)
        for delta in TURN_STEPS_DEG:
            turned = dataclasses.replace(d, yaw_deg=d.yaw_deg + delta)
            footprint = StickPose(d.x, d.y, turned.yaw_deg)
            if not stick_fits(footprint, self._scenario.markers) or any(
                    footprint_gap(footprint, StickPose(o.x, o.y, o.yaw_deg)) < TURN_CLEARANCE
                    for o in others if o is not d and math.isfinite(o.yaw_deg)):
                continue
            if self._find_move(StickPose(d.x, d.y, turned.yaw_deg), (d.x, d.y),
                               self._splits(turned, place_xyz, math.degrees(yaw)), place_xyz,
                               self._design, 0, q, t, slide_in=False, built=built)[0] is None:
                continue
            # Every bias: the rule's own split can turn the cup through a yaw out of reach.
            splits = []
            for bias in np.arange(-180.0, 180.0, 30.0):
                try:
                    splits.append(plan_rotation(self._kin, here, here, d.yaw_deg,
                                                turned.yaw_deg, bias, False, biases=[bias]))
                except (RotationError, PlanningError):
                    continue
            found, _ = self._find_move(StickPose(d.x, d.y, d.yaw_deg), (d.x, d.y), splits,
                                       here, self._design, 0, q, t, slide_in=False, built=built)
            if found is None:
                continue
            move, home, trajectory = found.move, found.home, found.trajectory
            cycle = _cycle(index, (d.x, d.y), (d.x, d.y), move, home, kind="turn")
            s = self._event(s, t, "turned_stick",
                            f"placement {index}: no split places the stick at ({d.x:.3f}, "
                            f"{d.y:.3f}) m from its yaw {d.yaw_deg:.0f} deg; it is turned "
                            f"{delta:+.0f} deg where it lies first", index)
            # A failed plan from the new yaw is news: report it again.
            here = (d.x, d.y)
            s = self._send(s, t, "turn", index, move, trajectory, home.end_time())
            return dataclasses.replace(
                s, phase=Phase.EXECUTE, trajectory=trajectory, suction=tuple(move.suction),
                cycle=cycle, turned=s.turned + ((d.x, d.y),),
                reported=tuple((k, w) for k, w in s.reported
                               if not (k == "plan_failed" and same_stick(w, here)))), s
        return None, s

    def _splits(self, d, place_xyz, target_yaw_deg: float, pick_z: float = lab.STICK_HEIGHT):
        return self._placements.splits((d.x, d.y), d.yaw_deg, place_xyz, target_yaw_deg, pick_z)

    # -- execute: watch the grip, abort on a fault --

    def _watch(self, s: TaskState, context, t: float) -> TaskState:
        c = s.cycle
        holding = self.get_input_port(2).Eval(context)[0] > 0.5
        if c.grip_check_time <= t < c.release_time:
            if holding and not c.grip_confirmed:
                X = self._kin.fk(self.get_input_port(1).Eval(context)[:6])
                off = math.hypot(X[0, 3] - c.pick_xy[0], X[1, 3] - c.pick_xy[1])
                if off > OFF_CENTRE:  # the arm did not get where it was sent
                    attempts = self._attempts(s, c.stick_xy)
                    s = self._event(s, t, "off_centre_grip",
                                    f"placement {c.placement}: the cup sealed {1000 * off:.0f} mm"
                                    f" from where it was sent, at ({X[0, 3]:.3f}, {X[1, 3]:.3f})"
                                    f" m (attempt {attempts}); released where it lies",
                                    c.placement)
                    if attempts >= self._cfg.max_pick_attempts:
                        s = self._skip(s, t, c, f"{attempts} picks that did not reach it")
                    return self._abort(s, context, t)
                return dataclasses.replace(s, cycle=dataclasses.replace(c, grip_confirmed=True))
            if not holding and not c.grip_confirmed:
                attempts = self._attempts(s, c.stick_xy)
                s = self._event(s, t, "empty_pick",
                                f"placement {c.placement}: the cup holds nothing after the pick "
                                f"at ({c.pick_xy[0]:.3f}, {c.pick_xy[1]:.3f}) m of the stick at "
                                f"({c.stick_xy[0]:.3f}, {c.stick_xy[1]:.3f}) m (attempt "
                                f"{attempts})", c.placement)
                if attempts >= self._cfg.max_pick_attempts:
                    s = self._skip(s, t, c, f"{attempts} empty picks")
                return self._abort(s, context, t)
            if not holding and c.grip_confirmed:
                X = self._kin.fk(self.get_input_port(1).Eval(context)[:6])
                s = self._event(s, t, "dropped",
                                f"placement {c.placement}: the stick was lost during the carry"
                                f", the cup at ({X[0, 3]:.3f}, {X[1, 3]:.3f}) m", c.placement)
                s = dataclasses.replace(s, dropped_at=s.dropped_at + ((X[0, 3], X[1, 3]),))
                return self._abort(s, context, t)
        if t >= c.release_time and not s.last_release >= c.release_time and c.kind == "place":
            X = self._kin.fk(self.get_input_port(1).Eval(context)[:6])
            held = (float(X[0, 3]), float(X[1, 3]),
                    float(X[2, 3] - HOVER - lab.STICK_HEIGHT / 2),
                    math.degrees(math.atan2(X[1, 0], X[0, 0])))
            records = s.records[:-1] + (dataclasses.replace(s.records[-1],
                                                            released_xyz_yaw_deg=held),)
            s = dataclasses.replace(s, last_release=c.release_time, records=records)
        if t >= c.end_time - 1e-9:
            return dataclasses.replace(s, phase=Phase.OBSERVE,
                                       ready_time=t + self._cfg.settle_before_observe)
        return s

    def _skip(self, s: TaskState, t: float, c: Cycle, why: str) -> TaskState:
        s = self._event(s, t, "skipped_stick", f"stick at ({c.stick_xy[0]:.3f}, "
                        f"{c.stick_xy[1]:.3f}) m: {why}; not tried again", c.placement)
        return dataclasses.replace(s, avoid=s.avoid + (c.stick_xy,))

    def _abort(self, s: TaskState, context, t: float) -> TaskState:
        """Suction off, up and home; the placement is tried again from a new frame."""
        q = self.get_input_port(1).Eval(context)[:6]
        try:
            home = self._placements.way_home(q, t)
        except PlanningError:
            home = time_parameterize(self._arm_plant, np.linspace(q, self._q_home, 25),
                                     self._cfg.limits, t)
        cycle = dataclasses.replace(s.cycle, aborted=True, end_time=home.end_time())
        start = Waypoint("start", t, np.asarray(q, dtype=float), self._kin.fk(q))
        s = self._send(s, t, "abort", s.cycle.placement,
                       PlannedMove("abort", "way_home", home, [start]), home, home.end_time())
        return dataclasses.replace(
            s, trajectory=home, suction=((t, False),), cycle=cycle,
            records=s.records[:-1] if s.cycle.kind == "place" else s.records,
            phase=Phase.OBSERVE, ready_time=home.end_time() + self._cfg.settle_before_observe)
