"""Motion primitives: joint-space trajectories through closed-form IK waypoints, timed by
TOPPRA within the UR3's velocity and acceleration limits.

Rotate-and-move, as in the report: from the pick pose rise to a waypoint 5 cm above, move
and turn at once to 5 cm above the target, descend top-down, release, rise. Every
Cartesian segment is sampled densely and solved with the IK branch nearest the previous
sample, so the arm stays on one branch and never flips its wrist; each segment starts and
ends at rest.
"""

from __future__ import annotations

import copy
import enum
import logging
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.optimization import CalcGridPointsOptions, Toppra
from pydrake.multibody.plant import MultibodyPlant
from pydrake.trajectories import PiecewisePolynomial

from drake_bridge import lab
from drake_bridge.errors import InternalError
from drake_bridge.kinematics import UR3Kinematics, top_down_pose
from drake_bridge.motion.rotation import RotationSplit

APPROACH_HEIGHT = 0.05   # the report's waypoints, 5 cm above pick and place
HOVER = 0.001            # cup lip above the stick's top face when the suction switches
SUCTION_DWELL = 0.3      # s at rest while the vacuum builds or releases
# The held stick's underside keeps this far above every built stick it passes over during
# the carry. At the carry height it is at least 25 mm above the highest built level (5 cm
# over the target's top, less the held stick); 10 mm bounds what the check's model leaves
# out: the arm's tracking error (< 1 mm measured), the cup's sag (0.15 mm) and the built
# sticks' measured poses (p95 0.45 mm with the default pipeline, 7.6 mm with the lab's).
CARRY_CLEARANCE = 0.010
# The held stick's footprint as a disc about the cup axis (half its diagonal): the carry
# check does not depend on how the stick turns on the way.
HELD_RADIUS = 0.5 * math.hypot(lab.STICK_LENGTH, lab.STICK_WIDTH)


class PlanningError(InternalError):
    """A move cannot be planned (unreachable pose, branch change, failed timing)."""


@dataclass(frozen=True)
class MotionLimits:
    """Joint speed and acceleration limits for planning (rad/s, rad/s^2).

    Defaults: half the UR3's rated joint speeds (180/360 deg/s), as the lab ran its robot,
    and accelerations a UR3 reaches comfortably with a light payload.
    """

    velocity: tuple[float, ...] = tuple(0.5 * math.radians(v) for v in (180, 180, 180, 360, 360, 360))
    acceleration: tuple[float, ...] = (3.0, 3.0, 3.0, 6.0, 6.0, 6.0)


@dataclass
class Waypoint:
    label: str
    time: float
    q: np.ndarray
    X_WT: np.ndarray


class MoveKind(enum.StrEnum):
    """How a move reaches its placement, or that it only goes home."""

    TOP_DOWN = "top_down"     # the report's rotate-and-move, straight down onto the target
    SLIDE_IN = "slide_in"     # the diagonal slide-in beside a neighbour (slide_in.py)
    WAY_HOME = "way_home"     # a cycle given up: straight home


@dataclass
class PlannedMove:
    """One pick-and-place: the joint trajectory, its waypoints and the suction switching."""

    name: str
    kind: MoveKind
    trajectory: PiecewisePolynomial
    waypoints: list[Waypoint]
    suction: list[tuple[float, bool]] = field(default_factory=list)  # (time, on)
    notes: list[str] = field(default_factory=list)

    @property
    def start_time(self) -> float:
        return self.trajectory.start_time()

    @property
    def end_time(self) -> float:
        return self.trajectory.end_time()


def tip_pose(x, y, z, yaw_deg) -> np.ndarray:
    return top_down_pose(x, y, z, math.radians(yaw_deg))


def _interpolate_poses(X_a: np.ndarray, X_b: np.ndarray, n: int) -> list[np.ndarray]:
    """Straight-line positions and linearly interpolated yaw between two top-down poses."""
    yaw_a = math.atan2(X_a[1, 0], X_a[0, 0])
    yaw_b = math.atan2(X_b[1, 0], X_b[0, 0])
    dyaw = (yaw_b - yaw_a + math.pi) % (2 * math.pi) - math.pi
    out: list[np.ndarray] = []
    for s in np.linspace(0.0, 1.0, n):
        p = (1 - s) * X_a[:3, 3] + s * X_b[:3, 3]
        out.append(top_down_pose(p[0], p[1], p[2], yaw_a + s * dyaw))
    return out


def cartesian_segment(kin: UR3Kinematics, X_a: np.ndarray, X_b: np.ndarray, q_start,
                      step: float = 0.005, max_joint_step: float = 0.15) -> np.ndarray:
    """Joint samples (N x 6) along the straight top-down segment X_a -> X_b, staying on the
    IK branch of q_start. Raises PlanningError where no IK solution or a branch jump."""
    yaw_a = math.atan2(X_a[1, 0], X_a[0, 0])
    yaw_b = math.atan2(X_b[1, 0], X_b[0, 0])
    turn = abs((yaw_b - yaw_a + math.pi) % (2 * math.pi) - math.pi)
    length = np.linalg.norm(X_b[:3, 3] - X_a[:3, 3]) + 0.05 * turn
    n = max(2, int(math.ceil(length / step)) + 1)
    q_prev = np.asarray(q_start, dtype=float)
    samples: list[np.ndarray] = []
    for X in _interpolate_poses(X_a, X_b, n):
        solutions = kin.ik(X, q_prev)
        if not solutions:
            p = X[:3, 3]
            raise PlanningError(f"no IK solution at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m "
                                f"within the joint limits")
        q = solutions[0]
        if np.abs(q - q_prev).max() > max_joint_step and samples:
            raise PlanningError("the IK branch changes along a straight segment "
                                f"(joint step {np.abs(q - q_prev).max():.2f} rad)")
        samples.append(q)
        q_prev = q
    return np.array(samples)


class _UntimedPathFilter(logging.Filter):
    """TOPPRA logs an ERROR for every path it cannot time. Here such a path is a candidate
    (a split, a turn) that _toppra turns into a PlanningError, which the planner drops for
    the next candidate or reports as an event: the line in the middle of a build that goes
    on is noise. Kept out of the terminal and counted (`untimed`)."""

    untimed = 0

    def filter(self, record: logging.LogRecord) -> bool:
        if record.getMessage().startswith("Toppra failed to find"):
            type(self).untimed += 1
            return False
        return True


if not any(isinstance(f, _UntimedPathFilter) for f in logging.getLogger("drake").filters):
    logging.getLogger("drake").addFilter(_UntimedPathFilter())


def _toppra(path, plant, v, a):
    grid = Toppra.CalcGridPoints(path, CalcGridPointsOptions())
    toppra = Toppra(path, plant, grid)
    toppra.AddJointVelocityLimit(-v, v)
    toppra.AddJointAccelerationLimit(-a, a)
    s_of_t = toppra.SolvePathParameterization()
    if s_of_t is None:
        raise PlanningError("TOPPRA found no timing within the joint limits")
    check_timing(s_of_t.end_time())
    return s_of_t


# s: no path of a placement takes this long (the longest, a joint's whole range at the
# velocity limit, takes ~5 s). A timing longer than this is a path that stalls.
MAX_PATH_DURATION_S = 60.0


def check_timing(duration_s: float) -> None:
    """PlanningError for a timing no move of the lab has: infinite (a path stalled at a
    knot) or longer than MAX_PATH_DURATION_S (sampled, it would fill the memory)."""
    if not math.isfinite(duration_s) or duration_s > MAX_PATH_DURATION_S:
        raise PlanningError(f"TOPPRA's timing takes {duration_s:.3g} s (more than "
                            f"{MAX_PATH_DURATION_S:.0f} s): the path stalls")


def _sample(path, s_of_t, dt):
    """TOPPRA's timing sampled every dt: knot times (from 0), positions and velocities."""
    T = s_of_t.end_time()
    times = np.linspace(0.0, T, max(2, int(math.ceil(T / dt)) + 1))
    s = np.clip(s_of_t.vector_values(times)[0], path.start_time(), path.end_time())
    sdot = s_of_t.MakeDerivative(1).vector_values(times)[0]
    q = path.vector_values(s).T
    qdot = path.MakeDerivative(1).vector_values(s).T * sdot[:, None]
    qdot[0] = qdot[-1] = 0.0
    return times, q, qdot


def hermite_limit_ratios(times, q, qdot, limits: MotionLimits) -> tuple[float, float]:
    """Largest |velocity| and |acceleration| over the limits of the cubic Hermite spline
    through knots (times, rows of q and qdot), exactly: in each segment the acceleration is
    linear, so it peaks at an end, and the velocity peaks at an end or where the
    acceleration crosses zero."""
    h = np.diff(times)[:, None]
    dq = np.diff(q, axis=0)
    v0, v1 = qdot[:-1], qdot[1:]
    a0 = (6.0 * dq / h - 4.0 * v0 - 2.0 * v1) / h
    a1 = (-6.0 * dq / h + 2.0 * v0 + 4.0 * v1) / h
    crossing = a0 * a1 < 0.0
    tau = np.where(crossing, a0 * h / np.where(crossing, a0 - a1, 1.0), 0.0)
    v_turn = v0 + a0 * tau + (a1 - a0) / (2.0 * h) * tau ** 2
    v_max = np.maximum(np.abs(qdot).max(axis=0), np.abs(v_turn).max(axis=0))
    a_max = np.maximum(np.abs(a0).max(axis=0), np.abs(a1).max(axis=0))
    return (float((v_max / np.asarray(limits.velocity)).max()),
            float((a_max / np.asarray(limits.acceleration)).max()))


def limit_ratios(trajectory, limits: MotionLimits, samples_per_s: int = 500):
    """Largest |velocity| and |acceleration| over the limits, on a dense check."""
    t0, t1 = trajectory.start_time(), trajectory.end_time()
    ts = np.linspace(t0, t1, max(50, int((t1 - t0) * samples_per_s)))
    if hasattr(trajectory, "get_segment_times"):
        # A cubic's acceleration is linear, so its extremes sit at the segment ends: check
        # just inside both ends of every segment as well.
        breaks = np.asarray(trajectory.get_segment_times())
        ts = np.clip(np.concatenate([ts, breaks + 1e-9, breaks - 1e-9]), t0, t1)
    v = trajectory.MakeDerivative(1).vector_values(ts)
    a = trajectory.MakeDerivative(2).vector_values(ts)
    return (float((np.abs(v).T / np.asarray(limits.velocity)).max()),
            float((np.abs(a).T / np.asarray(limits.acceleration)).max()))


def time_parameterize(plant: MultibodyPlant, Q: np.ndarray, limits: MotionLimits,
                      t0: float = 0.0, dt: float = 0.02) -> PiecewisePolynomial:
    """Time-optimal timing of a joint path (rows of Q) by TOPPRA, at rest at both ends.

    Returned as a cubic Hermite spline sampled every dt (what is executed is what is stored
    and compared). TOPPRA's acceleration is bang-bang, which the spline rounds off with
    some overshoot: where the spline (checked exactly) goes over a limit, its time is
    stretched uniformly until it keeps 98 % of it (as short as re-running TOPPRA with
    lowered limits, for one solve: docs/case_histories.md)."""
    if len(Q) < 2 or np.ptp(Q, axis=0).max() < 1e-9:
        return hold(Q[0], t0, dt)
    # Path parameter: cumulative joint-space arc length, so TOPPRA's grid is even.
    seg = np.linalg.norm(np.diff(Q, axis=0), axis=1)
    Q = Q[np.concatenate([[True], seg > 1e-9])]
    s = np.concatenate([[0.0], np.cumsum(seg[seg > 1e-9])])
    path = PiecewisePolynomial.CubicShapePreserving(s, Q.T, zero_end_point_derivatives=True)
    s_of_t = _toppra(path, plant, np.asarray(limits.velocity, dtype=float),
                     np.asarray(limits.acceleration, dtype=float))
    times, q, qdot = _sample(path, s_of_t, dt)
    ratio_v, ratio_a = hermite_limit_ratios(times, q, qdot, limits)
    if ratio_v > 0.99 or ratio_a > 0.99:
        # Stretching time by f scales velocity by 1/f and acceleration by 1/f^2.
        f = max(1.0, ratio_v / 0.98, math.sqrt(ratio_a / 0.98))
        times, qdot = times * f, qdot / f
    return PiecewisePolynomial.CubicHermite(t0 + times, q.T, qdot.T)


def concatenate(pieces: list[PiecewisePolynomial]) -> PiecewisePolynomial:
    """One trajectory from pieces that follow each other in time."""
    result = copy.deepcopy(pieces[0])
    for piece in pieces[1:]:
        if abs(piece.start_time() - result.end_time()) > 1e-9:
            raise InternalError("trajectory pieces must follow each other")
        result.ConcatenateInTime(piece)
    return result


def hold(q, t0: float, duration: float) -> PiecewisePolynomial:
    q = np.asarray(q, dtype=float)
    return PiecewisePolynomial.CubicHermite([t0, t0 + duration], np.stack([q, q], 1),
                                            np.zeros((6, 2)))


class MoveBuilder:
    """The pieces of one move, appended in time order, with its waypoints and suction."""

    def __init__(self, kin: UR3Kinematics, plant: MultibodyPlant, limits: MotionLimits,
                 q_start, t0: float):
        self.kin, self.plant, self.limits = kin, plant, limits
        self.t = t0
        self.q = np.asarray(q_start, dtype=float)
        self.pieces: list[PiecewisePolynomial] = []
        self.waypoints = [Waypoint("start", t0, self.q, kin.fk(self.q))]
        self.suction: list[tuple[float, bool]] = []

    def piece(self, trajectory: PiecewisePolynomial, label: str, q, X_WT) -> None:
        """Append an already-timed piece that ends at rest at q (pose X_WT)."""
        self.pieces.append(trajectory)
        self.t = trajectory.end_time()
        self.q = np.asarray(q, dtype=float)
        self.waypoints.append(Waypoint(label, self.t, self.q, X_WT))

    def path(self, Q: np.ndarray, label: str, X_WT) -> None:
        """Append joint samples Q, timed by TOPPRA."""
        self.piece(time_parameterize(self.plant, Q, self.limits, self.t), label, Q[-1], X_WT)

    def line(self, X_to: np.ndarray, label: str) -> None:
        """Append a straight top-down segment from the current pose to X_to."""
        self.path(cartesian_segment(self.kin, self.kin.fk(self.q), X_to, self.q), label, X_to)

    def switch_suction(self, on: bool) -> None:
        """Dwell at rest while the vacuum builds (on) or releases (off)."""
        self.pieces.append(hold(self.q, self.t, SUCTION_DWELL))
        self.suction.append((self.t, on))
        self.t += SUCTION_DWELL

    def build(self, name: str, kind: MoveKind, notes=()) -> PlannedMove:
        return PlannedMove(name, kind, concatenate(self.pieces), self.waypoints, self.suction,
                           list(notes))


def carry_clearance(kin: UR3Kinematics, Q: np.ndarray, built) -> tuple[float, int | None]:
    """The smallest height (m) of the held stick's underside above a built stick it passes
    over along the joint samples Q, and which built stick: (inf, None) if it passes over
    none. `built` holds (x, y, z, yaw rad) stick centres; the held stick hangs centred
    under the cup (its top face HOVER below the cup lip), seen as a disc of HELD_RADIUS."""
    if not len(built) or not len(Q):
        return math.inf, None
    B = np.asarray(built, dtype=float)
    p = kin.fk_batch(np.asarray(Q, dtype=float))[:, :3, 3]
    underside = p[:, 2] - HOVER - lab.STICK_HEIGHT
    c, s_ = np.cos(B[:, 3]), np.sin(B[:, 3])
    dx = p[:, None, 0] - B[None, :, 0]
    dy = p[:, None, 1] - B[None, :, 1]
    along = np.abs(c * dx + s_ * dy) - lab.STICK_LENGTH / 2
    across = np.abs(-s_ * dx + c * dy) - lab.STICK_WIDTH / 2
    over = np.hypot(np.maximum(along, 0), np.maximum(across, 0)) < HELD_RADIUS
    gap = np.where(over, underside[:, None] - (B[None, :, 2] + lab.STICK_HEIGHT / 2), np.inf)
    k = np.unravel_index(np.argmin(gap), gap.shape)
    return float(gap[k]), (int(k[1]) if math.isfinite(gap[k]) else None)


def _check_carry(kin, Q, built, label: str) -> None:
    gap, k = carry_clearance(kin, Q, built)
    if gap < CARRY_CLEARANCE:
        x, y, z, _ = built[k]
        raise PlanningError(f"the carry ({label}) passes {1000 * gap:.1f} mm above the built "
                            f"stick at ({x:.3f}, {y:.3f}) m, level {round(z / lab.STICK_HEIGHT + 0.5)}"
                            f" (needs {1000 * CARRY_CLEARANCE:.0f} mm)")


def _climb_points(pick_xy, approach_xy, base_xy):
    """Directions (unit xy vectors) a far pick may climb in, nearest the way first: toward
    the placement, toward the base axis, and those swung by 30-90 deg either side."""
    to_place = np.subtract(approach_xy, pick_xy)
    to_base = np.subtract(base_xy, pick_xy)
    out = [to_place / max(np.linalg.norm(to_place), 1e-9)]
    a0 = math.atan2(to_base[1], to_base[0])
    for da in (0.0, 30.0, -30.0, 60.0, -60.0, 90.0, -90.0):
        a = a0 + math.radians(da)
        out.append(np.array([math.cos(a), math.sin(a)]))
    return out


def pick_and_carry(builder: MoveBuilder, pick_xy, pick_top_z: float, split: RotationSplit,
                   X_approach: np.ndarray, approach_label: str, built=(),
                   over_built: bool = False) -> None:
    """From rest: over the stick, down, suction on, up, across and down to X_approach.

    The carry runs at the height of the higher of the two approach waypoints (5 cm above the
    pick, 5 cm above X_approach), so the held stick passes well above everything built so
    far (towers grow toward the target's level), turning on the way. A far stick cannot be
    raised to that height where it lies (the arm's reach shrinks with height): it rises
    5 cm, then climbs on a diagonal to the nearest point where the carry height is in reach,
    in the first direction whose climb keeps the held stick CARRY_CLEARANCE above every
    built stick (`built`: (x, y, z, yaw rad) centres); the whole carry is checked so."""
    kin = builder.kin
    X_above_pick = tip_pose(pick_xy[0], pick_xy[1], pick_top_z + HOVER + APPROACH_HEIGHT, split.pick_yaw_deg)
    solutions = kin.ik(X_above_pick, builder.q)
    if not solutions:
        raise PlanningError(f"the pick at ({pick_xy[0]:.3f}, {pick_xy[1]:.3f}) m is out of reach")
    carry_z = max(X_above_pick[2, 3], X_approach[2, 3] + APPROACH_HEIGHT)
    approach_xy = X_approach[:2, 3]
    # Transit from wherever the arm rests: in joint space, high above the table (or, asked
    # to, over what is built at the carry height first).
    if over_built:
        _transit_over_built(builder, pick_xy, carry_z, split, X_above_pick, approach_xy)
    else:
        builder.path(np.linspace(builder.q, solutions[0], 20), "above_pick", X_above_pick)
    builder.line(tip_pose(pick_xy[0], pick_xy[1], pick_top_z + HOVER, split.pick_yaw_deg), "pick")
    builder.switch_suction(True)
    X_lifted = tip_pose(pick_xy[0], pick_xy[1], carry_z, split.pick_yaw_deg)
    X_above_place = tip_pose(approach_xy[0], approach_xy[1], carry_z, split.place_yaw_deg)
    try:
        lift = cartesian_segment(kin, builder.kin.fk(builder.q), X_lifted, builder.q)
    except PlanningError:
        builder.line(X_above_pick, "lifted")
        _climb(builder, pick_xy, carry_z, split, X_above_place, built)
    else:
        builder.path(lift, "lifted", X_lifted)
        carry = cartesian_segment(kin, kin.fk(builder.q), X_above_place, builder.q)
        _check_carry(kin, carry, built, "across")
        builder.path(carry, "above_place", X_above_place)
    builder.line(X_approach, approach_label)


def _in_reach_at(kin: UR3Kinematics, pick_xy, u, z: float, yaw_deg: float, q,
                 step: float = 0.01, max_run: float = 0.30):
    """(X, IK solutions) of the tip at height z, nearest pick_xy along the unit xy
    direction u (steps of `step` up to max_run; u zero: over pick_xy only) where it is in
    reach; None if nowhere."""
    runs = np.arange(step, max_run + 1e-9, step) if np.any(u) else (0.0,)
    for run in runs:
        x, y = np.asarray(pick_xy) + run * np.asarray(u)
        X = tip_pose(x, y, z, yaw_deg)
        solutions = kin.ik(X, q)
        if solutions:
            return X, solutions
    return None


def _transit_over_built(builder: MoveBuilder, pick_xy, carry_z: float, split: RotationSplit,
                        X_above_pick, approach_xy) -> None:
    """The transit to X_above_pick for where the joint-space one passes too low over what
    is built (a pick beyond the bridge): in joint space to the carry height,
    over the pick or (a far pick) at the nearest point in reach toward the placement or the
    base, then straight down to X_above_pick."""
    kin = builder.kin
    failures = []
    for u in [np.zeros(2)] + _climb_points(pick_xy, approach_xy, kin.X_WB[:2, 3]):
        top = _in_reach_at(kin, pick_xy, u, carry_z, split.pick_yaw_deg, builder.q)
        if top is None:
            continue
        X_top, solutions = top
        try:
            down = cartesian_segment(kin, X_top, X_above_pick, solutions[0])
        except PlanningError as e:
            failures.append(str(e))
            continue
        builder.path(np.linspace(builder.q, solutions[0], 20), "over_built", X_top)
        builder.path(down, "above_pick", X_above_pick)
        return
    raise PlanningError("no transit over the built sticks reaches the pick" +
                        (f" ({failures[0]})" if failures else ""))


def _climb(builder: MoveBuilder, pick_xy, carry_z: float, split: RotationSplit,
           X_above_place, built, step: float = 0.01, max_run: float = 0.30) -> None:
    """From 5 cm above a far pick, a diagonal climb to the carry height and on across to
    X_above_place, in the first direction that plans and keeps the carry clear."""
    kin = builder.kin
    X_from = kin.fk(builder.q)
    failures = []
    for u in _climb_points(pick_xy, X_above_place[:2, 3], kin.X_WB[:2, 3]):
        top = _in_reach_at(kin, pick_xy, u, carry_z, split.pick_yaw_deg, builder.q, step,
                           max_run)
        if top is None:
            continue
        X_top = top[0]
        try:
            climb = cartesian_segment(kin, X_from, X_top, builder.q)
            _check_carry(kin, climb, built, "climb")
            carry = cartesian_segment(kin, X_top, X_above_place, climb[-1])
            _check_carry(kin, carry, built, "across")
        except PlanningError as e:
            failures.append(str(e))
            continue
        builder.path(climb, "climbed", X_top)
        builder.path(carry, "above_place", X_above_place)
        return
    raise PlanningError("a far pick finds no climb to the carry height that keeps the "
                        "carry clear" + (f" ({failures[0]})" if failures else ""))


def rotate_and_move(kin: UR3Kinematics, plant: MultibodyPlant, q_start, pick_xy,
                    pick_top_z: float, place_xy, place_top_z: float, split: RotationSplit,
                    t0: float = 0.0, limits: MotionLimits = MotionLimits(),
                    name: str = "move", built=(), over_built: bool = False) -> PlannedMove:
    """The report's rotate-and-move, from q_start (the arm at rest) back to rest above the
    placed stick. Suction switches on at the pick and off at the place. `built`: the
    (x, y, z, yaw rad) centres of the sticks already built, which the carry clears;
    `over_built`: the transit to the pick goes over them at the carry height."""
    builder = MoveBuilder(kin, plant, limits, q_start, t0)
    pick_and_carry(builder, pick_xy, pick_top_z, split,
                   tip_pose(place_xy[0], place_xy[1], place_top_z + HOVER, split.place_yaw_deg), "place",
                   built, over_built)
    builder.switch_suction(False)
    builder.line(tip_pose(place_xy[0], place_xy[1], place_top_z + HOVER + APPROACH_HEIGHT,
                          split.place_yaw_deg), "above_placed")
    return builder.build(name, MoveKind.TOP_DOWN)
