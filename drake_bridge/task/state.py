"""The planner's state (declared abstract state of the BridgePlanner: frozen, replaced
whole at every update), its phases, its records, its configuration, and the tolerances its
policies use."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from pydrake.trajectories import PiecewisePolynomial

from drake_bridge import lab
from drake_bridge.errors import InternalError
from drake_bridge.motion.primitives import SUCTION_DWELL, MotionLimits, MoveKind, PlannedMove
from drake_bridge.motion.slide_in import SlideInConfig
from drake_bridge.options import Loop
from drake_bridge.perception.system import Detections
from drake_bridge.task.events import Event
from drake_bridge.task.receding import REQUIRED_MARGIN_MM, Completion, MeasuredStick

SAME_STICK = 0.015       # m: detections this close are the same stick
BRIDGE_SITE_MARGIN = 0.015  # m around the design's footprint where no stick is picked
# m around the site where no stick is ever put down (the planner's table spots keep out of
# it): a stick that appears there, not built, fell from the towers.
FALL_ZONE = 0.05
OFF_CENTRE = 0.003       # m: a seal farther than this from the stick is let go
# m: a placed stick lands this close to where it was released; it is looked for within
# this plus the pipeline's expected position error (PlannerConfig.position_error).
RELEASE_GATE = 0.006
BUILT_SEEN = 0.003       # m: a detection this close to a built stick is that stick
# m: a built stick seen whole again, nothing placed on it, is detected this close to where
# it was measured: the detection's repeatability (measured: <= 0.19 mm frame to frame on a
# still table, 4 pipelines x 4 seeds; <= 0.62 mm for untouched built sticks over four
# builds, lab + lab and robust + full). A stick partly covered is seen ~3.4 mm off, and a
# new stick landed on one is seen 1.7-2.6 mm from it (lab + lab, nearly vertical towers).
SEEN_AGAIN = 0.001
TURN_STEPS_DEG = (90.0, -90.0, 45.0, -45.0, 135.0, -135.0)  # a stick turned where it lies
TURN_CLEARANCE = 0.005   # m: a turned stick's footprint keeps this far from the others
# A stick may be turned where it lies this many times: the placement is planned from the
# yaw the turn aims at, and the yaw it lands at can fall in a narrow pocket where the IK
# branch flips (measured: optimal seed 24 at 2 ms, turned to 177.29 deg, plans from 177.0
# and 178.0 deg but not from there).
MAX_TURNS = 2
# A stick the report's arcsin gives no yaw lies more than 45 deg from the x axis; turned
# 90 deg it is within 45 deg of it. One a 90 deg turn leaves unread lay on the edge, ~45 or
# ~135 deg (measured: lab + lab seed 9, a stick at 44.4 deg after its first turn, 134.4 after
# a second 90 deg one, and never read): a 45 deg turn puts one of the two on the x axis,
# and a third turn of 90 deg the other.
BLIND_TURNS_DEG = (90.0, 45.0, 90.0)
# A stick turned where it lies from a yaw read where the method is trusted, by a turn the
# arm makes (TURN_STEPS_DEG), is at the yaw it was turned to; seen again without a yaw the
# method trusts (the report's arcsin reads none within 45 deg of the y axis), it is taken
# there (the detection's reason says so). Measured: lab + lab seed 0 (lab design), its
# fifth stick, at -1 deg on the regrasp spot, turned +90 deg there for want of a split,
# had no yaw, took its three blind turns to 134, 224 and 314 deg, every one on the
# arcsin's 45 deg edge, and was left on the spot.
CARRIED_YAW = "its yaw is the one it was turned to (the method reads none it trusts)"
# m: regrasping, how far a stick lands from its aim relative to the rest of the bridge.
# Every stick carries the same offset from the cup (the camera's error at the spot) and
# the bridge moves with it as a whole; what differs from stick to stick is measured:
# every stick's distance from its target within 1.23 mm of its build's median, over the
# ten lab + lab builds that stood (benchmarks/results/regrasp/, 110 sticks), and a yaw
# read at the spot within 1 deg turns a stick's ends +-0.65 mm about the cup: 1.9 mm,
# inside the default +-2 mm, which it is. It is the margin the re-plan asks of a stage;
# the optimal design keeps the pipeline's own error (task.build.design_error_mm).
REGRASP_PLACEMENT_ERROR = 0.002
MAX_RESTAGES = 1         # a stick at the regrasp spot put down there again, per placement
# Towers that fell are rebuilt around what still stands this many times; a second fall
# stops the build (a tower that creeps at the simulation's 3 ms step keeps creeping).
MAX_REBUILDS = 1
DROP_SEARCH = 0.10       # m: a stick lost in the carry is looked for this far from the cup
# A detection not seen whole (a built stick partly hidden by the ones above it) is that
# built stick if, carried along its camera ray to its level, it is this close to where it
# was measured (SAME_STICK plus the 5 mm a stick on a stack is seen off its true place);
# one seen whole must be within BUILT_SEEN, its axis within FOREIGN_YAW_DEG.
BUILT_MATCH = SAME_STICK + 0.005
FOREIGN_YAW_DEG = 15.0
CLEAR_GRID = 0.02        # m: spacing of the table spots tried for a stick picked off the towers
# The regrasp spot (PlannerConfig.regrasp): every stick is first put down there along the
# x axis, where every method reads its yaw true, and picked from there for its placement
# with the cup turning by REGRASP_TURN_DEG, so that every stick carries the same offset
# from the cup (the camera's error at that one spot: measured for the lab's calibration,
# 4.8-6.1 mm at four spots, repeatable to <= 0.4 mm there, sticks up to 8 mm and 4 deg
# apart). A turn of -90 instead would carry that offset to the other side of the axis.
REGRASP_YAW_DEG = 0.0
REGRASP_TURN_DEG = 90.0


class Phase(enum.Enum):
    """Where the task is (see the module docstring)."""

    OBSERVE = "observe"
    EXECUTE = "execute"
    SETTLE = "settle"
    DONE = "done"


class CycleKind(enum.StrEnum):
    """What a cycle (a pick and a put-down) is for; a sent move is one of these or an abort."""

    PLACE = "place"       # onto its placement
    TURN = "turn"         # put down turned, where it lay or at a free spot
    REGRASP = "regrasp"   # put down at the regrasp spot
    CLEAR = "clear"       # a stick lost on the towers, picked off and put down
    ABORT = "abort"       # a sent move only: a cycle given up, straight home


@dataclass(frozen=True, kw_only=True)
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
    kind: MoveKind = MoveKind.TOP_DOWN
    released_xyz_yaw_deg: tuple[float, float, float, float] | None = None
    completion: Completion | None = None   # the re-optimized rest it was committed from
    regrasped: bool = False   # picked from the regrasp spot with the cup turning REGRASP_TURN_DEG


@dataclass(frozen=True)
class Cycle:
    """One pick-place in progress."""

    placement: int
    stick_xy: tuple[float, float]    # where the camera saw the stick
    pick_xy: tuple[float, float]     # where the cup went down (for a stick on the towers,
    #                                  the detection carried along its ray to its level)
    grip_check_time: float     # the suction has had its dwell: something must be held
    release_time: float
    end_time: float            # back home
    aborted: bool = False
    grip_confirmed: bool = False
    kind: CycleKind = CycleKind.PLACE
    yaw_after_deg: float = math.nan  # a turn's: the yaw the stick is put down at
    yaw_known: bool = False    # ... turned from a yaw read where the method is trusted


@dataclass(frozen=True)
class SentMove:
    """A trajectory the planner sent to the arm: when, for what (its cycle's kind, or an
    abort straight home) and the move itself (its waypoints, its suction switching; the
    trajectory includes the way home)."""

    time: float
    kind: CycleKind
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
    # One entry per turn: where the stick lay and, carried, where it was put (times_turned)
    turned: tuple[tuple[tuple[float, float], ...], ...] = ()
    dropped_at: tuple[tuple[float, float], ...] = ()  # where the cup was when a stick was lost
    seen_before: tuple[tuple[float, float], ...] = ()  # every stick of the last frame (x, y)
    reported: tuple[tuple[str, tuple[float, float]], ...] = ()  # (kind, where): said once
    # The regrasp spot (x, y), chosen at the first frame clear of every stick; () while
    # none is chosen, or regrasping is off.
    regrasp_xy: tuple[float, ...] = ()
    # Counters the decisions use (never the event log):
    fell_retried: tuple[int, ...] = ()   # placements tried again after their stick fell off
    restaged: tuple[int, ...] = ()       # placements whose stick was re-put at the spot
    clear_tries: int = 0                 # picks of a lost stick off the towers
    rebuilds: int = 0                    # falls the build went on from (MAX_REBUILDS)
    events: tuple[Event, ...] = ()
    settle_start: float = math.nan
    done_time: float = math.nan
    stop_reason: str = ""
    last_release: float = math.nan
    frame: Detections | None = None   # the open loop's one frame: seen once, at the start
    sent: tuple[SentMove, ...] = ()   # every trajectory sent to the arm, in order

    def __deepcopy__(self, memo):
        # Never changed once made (frozen, tuples, trajectories only ever replaced), so the
        # copies Drake makes of the abstract state at every update can share it: deep-
        # copying the trajectory there cost ~9 % of a build's wall time.
        return self

    def in_cycle(self) -> Cycle:
        """The cycle in progress; InternalError where there is none (its callers run in
        one)."""
        if self.cycle is None:
            raise InternalError("no pick-place cycle in progress")
        return self.cycle


@dataclass
class PlannerConfig:
    update_period: float = 0.05
    settle_before_observe: float = 0.2  # s at home before a frame counts
    settle_window: float = 3.0
    max_pick_attempts: int = 2
    limits: MotionLimits = field(default_factory=MotionLimits)
    slide_in: SlideInConfig = field(default_factory=SlideInConfig)
    friction: float = 0.0
    # m: how far the perception pipeline may see a stick from where it is; the build sets
    # it from its calibration and method (perception.calibration.expected_position_error).
    position_error: float = 0.0
    # closed: every placement measured and the rest re-planned on what was built;
    # open: the lab's way, one frame at the start and every placement taken as planned.
    loop: Loop = Loop.CLOSED
    # deg from the x axis within which the perception method's yaw is trusted (the build
    # sets it from the method: perception.detection.YAW_TRUSTED_DEG); the closed loop
    # first turns a stick read farther out so that it reads within it.
    yaw_trusted_deg: float = 90.0
    # Every stick put down at one spot first and picked from there (REGRASP_YAW_DEG): the
    # build turns it on where the pipeline's error could tip a stick off the one below
    # (task.build.regrasp_needed); closed loop only (the stick is seen again there).
    regrasp: bool = False
    # The closed loop's re-plan (options.Replan): off, every target stays the design's.
    replan: bool = True

    def placement_error(self) -> float:
        """How far (m) this pipeline may place a stick from its target relative to the rest
        of the bridge: its expected position error (the cup picks where the camera saw the
        stick), or, regrasping, at most REGRASP_PLACEMENT_ERROR (every stick the same
        offset off)."""
        if self.regrasp:
            return min(self.position_error, REGRASP_PLACEMENT_ERROR)
        return self.position_error

    def required_margin_mm(self) -> float:
        """The margin every remaining stage must keep (mm): the placement error, and never
        less than REQUIRED_MARGIN_MM."""
        return max(REQUIRED_MARGIN_MM, 1000.0 * self.placement_error())

    def release_gate(self) -> float:
        """How far from its release a placed stick is looked for (m)."""
        return RELEASE_GATE + self.position_error

    def replan_deadband_mm(self) -> float:
        """How far from where it was aimed a placed stick may be seen and still be taken to
        lie there by the re-plan (task.receding.measured_placements): regrasping, the
        pipeline's expected error (the camera's at the site: every stick is placed with the
        same offset from the cup, ~1 mm apart); else 0 (every measurement is used)."""
        return 1000.0 * self.position_error if self.regrasp else 0.0

    def regrasp_gate(self) -> float:
        """How far from the regrasp spot a stick put down there is seen (m): it lands as far
        as the cup held it off (its first pick's error) and is seen as far off as the
        camera errs there (each up to the pipeline's expected error)."""
        return RELEASE_GATE + 2 * self.position_error


def make_cycle(placement: int, stick_xy, pick_xy, move, home,
               kind: CycleKind = CycleKind.PLACE) -> Cycle:
    """The cycle of a planned move: the grip is checked after the suction's dwell at the
    pick, the release is when it switches off, the cycle ends back home."""
    on_time = next(when for when, on in move.suction if on)
    off_time = next(when for when, on in move.suction if not on)
    return Cycle(placement, stick_xy, pick_xy, on_time + SUCTION_DWELL, off_time,
                 home.end_time(), kind=kind)


def seen_whole(d) -> bool:
    """A detection with all three blocks fitted and a yaw (not one end, not unresolved)."""
    return d.resolved and len(d.blocks) == 3 and math.isfinite(d.yaw_deg)


def same_stick(a, b) -> bool:
    """Whether two table positions (x, y) are the same stick: closer than SAME_STICK. The
    one definition the planner's per-stick memory (attempts, turns, sticks to avoid, faults
    said once) uses."""
    return math.hypot(a[0] - b[0], a[1] - b[1]) < SAME_STICK


def times_turned(s: TaskState, xy) -> int:
    """How many turns the stick at xy has had: a turn counts once, whether the stick is seen
    where it lay or where it was put (a short carry leaves both within SAME_STICK)."""
    return sum(any(same_stick(xy, w) for w in turn) for turn in s.turned)


def uncovered(m: MeasuredStick, built) -> bool:
    """Whether nothing built lies on built stick m (no stick of the level above overlaps
    it along the axis and across): only such a stick can be seen whole."""
    return not any(b.level == m.level + 1 and abs(b.y - m.y) < lab.STICK_LENGTH and
                   abs(b.x - m.x) < lab.STICK_WIDTH for b in built)
