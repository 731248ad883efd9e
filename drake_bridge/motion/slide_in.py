"""The diagonal slide-in, planned by Drake's KinematicTrajectoryOptimization.

The report: "for the penultimate block, which needs to touch the block from the other
location, inaccuracies in block pick up cause the blocks to touch each other on its way
down ... we therefore modify the motion such that the penultimate block slides in
diagonally." Here the held stick comes in from outside and above, along a straight
diagonal (configurable angle) through a narrow corridor, and a trajectory optimization on
the planning plant (the held stick welded to the cup, the sticks already placed welded to
the world) keeps every body at least `clearance` from everything until the last few
millimetres of the approach, within the joint position, velocity and acceleration limits,
trading duration against path energy. It is solved first without the distance constraints
and then with them, warm-started; the clearance is re-checked densely along the result
(the constraints hold only at their samples) and the solve is refined where it is not met.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import (
    MinimumDistanceLowerBoundConstraint,
    OrientationConstraint,
    PositionConstraint,
)
from pydrake.planning import KinematicTrajectoryOptimization
from pydrake.solvers import SnoptSolver, SolverOptions
from pydrake.trajectories import BsplineTrajectory, PiecewisePolynomial

from drake_bridge import lab
from drake_bridge.kinematics import top_down_pose
from drake_bridge.motion.planning_world import PlanningWorld
from drake_bridge.motion.primitives import (
    APPROACH_HEIGHT,
    HOVER,
    MotionLimits,
    MoveBuilder,
    MoveKind,
    PlanningError,
    cartesian_segment,
    limit_ratios,
    pick_and_carry,
    tip_pose,
)
from drake_bridge.motion.rotation import RotationSplit


@dataclass(frozen=True)
class SlideInConfig:
    angle_deg: float = 45.0          # of the diagonal, above the horizontal
    distance: float = 0.03           # length of the diagonal (m)
    clearance: float = 0.003         # kept until the final contact approach (m)
    # The last part of the diagonal, where the stick comes into contact (m). None: as short
    # as geometry allows, the length over which moving along the diagonal away from the
    # stick below and the neighbour opens the clearance, plus 2.5 mm: the last distance
    # sample then keeps 1.8 mm more than the clearance at 45 deg. With 1.5 mm (1.1 mm more)
    # SNOPT stalled (info 41, ~1 s each) in 6 of 112 solves of benchmarks/planning.py and
    # at the default build's slide-in; with 2.5 mm in none, median solve 0.16 -> 0.10 s.
    contact_approach: float | None = None
    corridor: float = 0.002          # half-width of the corridor around the diagonal (m)
    control_points: int = 10
    samples: int = 15                # distance-constraint samples
    influence: float = 0.01          # pairs farther than clearance + this are not evaluated
    dense_check: int = 100           # re-check samples along the diagonal (0.3 mm apart)


    def contact_length(self) -> float:
        if self.contact_approach is not None:
            return self.contact_approach
        a = math.radians(self.angle_deg)
        return self.clearance / min(math.sin(a), math.cos(a)) + 0.0025

    def contact_fraction(self) -> float:
        """The path fraction (of the diagonal) after which contact is allowed."""
        return max(0.0, 1.0 - self.contact_length() / self.distance)


def _diagonal_poses(place_xy, place_top_z, side, yaw_deg, cfg: SlideInConfig):
    a = math.radians(cfg.angle_deg)
    end = np.array([place_xy[0], place_xy[1], place_top_z + HOVER])
    direction = np.array([0.0, side * math.cos(a), math.sin(a)])
    start = end + cfg.distance * direction
    return start, end


def solve_slide_in(world: PlanningWorld, q_start, q_end, start, end, yaw_deg,
                   limits: MotionLimits, cfg: SlideInConfig, guess_path=None):
    """The optimized slide-in from q_start (at `start`) to q_end (at `end`) in the planning
    world as set (the built sticks, the held stick): a BsplineTrajectory, its dense-check
    clearance and a note of what happened.

    `guess_path` (N x 6, e.g. closed-form IK along the diagonal) seeds the solver; without it
    the seed is a straight line in joint space."""
    plant = world.plant
    plant_context = world.plant_context()
    tip = plant.GetFrameByName("cup_tip")
    R_WT = RotationMatrix(top_down_pose(0, 0, 0, math.radians(yaw_deg))[:3, :3])
    n = plant.num_positions()
    trajopt = KinematicTrajectoryOptimization(n, cfg.control_points, 4)
    prog = trajopt.get_mutable_prog()
    trajopt.AddDurationCost(1.0)
    trajopt.AddPathEnergyCost(1.0)
    trajopt.AddPositionBounds(plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits())
    v = np.asarray(limits.velocity)
    trajopt.AddVelocityBounds(-v, v)
    a = np.asarray(limits.acceleration)
    trajopt.AddAccelerationBounds(-a, a)
    trajopt.AddDurationConstraint(0.2, 5.0)
    trajopt.AddPathPositionConstraint(q_start, q_start, 0)
    trajopt.AddPathPositionConstraint(q_end, q_end, 1)
    trajopt.AddPathVelocityConstraint(np.zeros(n), np.zeros(n), 0)
    trajopt.AddPathVelocityConstraint(np.zeros(n), np.zeros(n), 1)
    # The corridor: the cup tip on the diagonal, pointing down at the place yaw.
    for s in np.linspace(0.1, 0.9, 9):
        p = (1 - s) * start + s * end
        trajopt.AddPathPositionConstraint(
            PositionConstraint(plant, plant.world_frame(), p - cfg.corridor, p + cfg.corridor,
                               tip, np.zeros(3), plant_context), s)
        trajopt.AddPathPositionConstraint(
            OrientationConstraint(plant, plant.world_frame(), R_WT, tip, RotationMatrix(),
                                  math.radians(2.0), plant_context), s)
    # Warm start: the IK path along the diagonal (or a joint-space line), then the solve
    # without distances.
    if guess_path is not None and len(guess_path) >= 2:
        u = np.linspace(0.0, 1.0, len(guess_path))
        guess = np.array([np.interp(np.linspace(0, 1, cfg.control_points), u, guess_path[:, j])
                          for j in range(n)])
    else:
        guess = np.linspace(q_start, q_end, cfg.control_points).T
    trajopt.SetInitialGuess(BsplineTrajectory(trajopt.basis(),
                                              [guess[:, [i]] for i in range(guess.shape[1])]))
    solver = SnoptSolver()
    # The cost (duration and path energy) only shapes the path; SNOPT's default optimality
    # tolerance polishes it for long: measured on the default build at 2 ms, 2.75 s at the
    # default and 1.10 s at 1e-4, the same cost to 4 digits. Feasibility (the corridor, the
    # clearance) keeps its tolerance, and the dense check below re-checks the clearance.
    options = SolverOptions()
    options.SetOption(SnoptSolver.id(), "Major optimality tolerance", 1e-4)
    result = solver.Solve(prog, None, options)
    if not result.is_success():
        raise PlanningError("the slide-in has no solution even without distance constraints")
    free_solution = trajopt.ReconstructTrajectory(result)
    s_contact = cfg.contact_fraction()
    samples = np.linspace(0.0, s_contact, cfg.samples)
    note = "slide-in solved"
    for attempt in range(3):
        for s in samples:
            trajopt.AddPathPositionConstraint(
                MinimumDistanceLowerBoundConstraint(plant, cfg.clearance, plant_context,
                                                    None, cfg.influence), s)
        trajopt.SetInitialGuess(free_solution)
        result = solver.Solve(prog, None, options)
        if not result.is_success():
            raise PlanningError(f"the slide-in with {cfg.clearance * 1000:.0f} mm clearance "
                                f"failed to solve ({result.get_solution_result()})")
        trajectory = trajopt.ReconstructTrajectory(result)
        dense = np.linspace(0.0, s_contact, cfg.dense_check)
        T = trajectory.end_time() - trajectory.start_time()
        clear = [world.min_distance(trajectory.value(trajectory.start_time() + s * T).ravel())
                 for s in dense]
        worst = min(clear)
        if worst >= cfg.clearance - 1e-4:
            return trajectory, worst, note + (f" (refined {attempt}x)" if attempt else "")
        # Refine: constrain where the dense check found the path too close.
        samples = dense[np.array(clear) < cfg.clearance]
    raise PlanningError(f"the slide-in keeps only {worst * 1000:.2f} mm clearance after "
                        "refinement")


def solve_slide_in_with_restarts(world: PlanningWorld, q_start, q_end, start, end,
                                 yaw_deg, limits: MotionLimits, cfg: SlideInConfig,
                                 guess_path=None):
    """solve_slide_in, restarted with a longer final contact approach and then from the
    other seed when the solver fails (trajectory optimization with distance constraints is
    sensitive to its start). The IK seed with a longer approach is tried before the
    joint-space seed (the faster to solve: docs/case_histories.md). Raises the last
    PlanningError when every restart fails."""
    error = None
    for seed in ((guess_path, None) if guess_path is not None else (None,)):
        for extra in (0.0, 0.001, 0.002):
            attempt_cfg = dataclasses.replace(cfg,
                                              contact_approach=cfg.contact_length() + extra)
            try:
                trajectory, clearance, note = solve_slide_in(
                    world, q_start, q_end, start, end, yaw_deg, limits, attempt_cfg, seed)
                if extra or seed is not guess_path:
                    note += (f" (restarted: {'joint-space' if seed is None else 'IK'} seed, "
                             f"contact approach {attempt_cfg.contact_length() * 1000:.1f} mm)")
                return trajectory, clearance, note
            except PlanningError as e:
                error = e
    assert error is not None   # the loops ran at least once
    raise error


def grasp_of(stick, pick_yaw_deg: float) -> RigidTransform:
    """X_TS of a stick picked top-down at its centre with the cup at pick_yaw_deg."""
    X_pick = tip_pose(stick.x, stick.y, lab.STICK_HEIGHT + HOVER, pick_yaw_deg)
    X_WS = RigidTransform(RotationMatrix.MakeZRotation(math.radians(stick.yaw_deg)),
                          [stick.x, stick.y, lab.STICK_HEIGHT / 2]).GetAsMatrix4()
    return RigidTransform(np.linalg.inv(X_pick) @ X_WS)


def top_down_clearance(world: PlanningWorld, kin, stick, split: RotationSplit, design,
                       index: int, cfg: SlideInConfig = SlideInConfig()) -> float:
    """The smallest distance between anything (held stick and arm) and anything else along a
    straight top-down descent onto placement `index`, before its final contact approach
    (the last clearance + 1.5 mm of the descent). Below cfg.clearance, the placement is
    collision-prone: a small pick error makes the stick touch a neighbour on its way down."""
    x, y, z, _ = design.world_targets()[index]
    top_z = z + lab.STICK_HEIGHT / 2
    world.set(design.world_targets()[:index], grasp_of(stick, split.pick_yaw_deg))
    X_above = tip_pose(x, y, top_z + HOVER + APPROACH_HEIGHT, split.place_yaw_deg)
    X_stop = tip_pose(x, y, top_z + HOVER + cfg.clearance + 0.0015, split.place_yaw_deg)
    solutions = kin.ik(X_above)
    if not solutions:
        raise PlanningError("the placement is out of reach")
    return min(world.min_distance(q)
               for q in cartesian_segment(kin, X_above, X_stop, solutions[0], step=0.002))


def slide_in_side(design, index: int) -> float:
    """The side the slide-in onto placement `index` comes from, along the bridge axis: +1
    from +y, -1 from -y. Away from the sticks already placed beside it (on its level or
    above, within a stick's length of its ends: what it is slid against or past); with sticks
    on both sides, from the wider gap; with none, away from the bridge centre (the report's
    penultimate block, whose neighbour is the other tower's top stick)."""
    p = design.placements[index]
    gap = {1.0: math.inf, -1.0: math.inf}
    for q in design.placements[:index]:
        apart = abs(q.y_mm - p.y_mm) - 1000 * lab.STICK_LENGTH   # end to end, mm
        if q.level >= p.level and apart < 1000 * lab.STICK_LENGTH:
            side = 1.0 if q.y_mm > p.y_mm else -1.0
            gap[side] = min(gap[side], apart)
    away_from_centre = 1.0 if p.y_mm >= 0 else -1.0
    if gap[1.0] == gap[-1.0]:
        return away_from_centre
    return 1.0 if gap[1.0] > gap[-1.0] else -1.0


def slide_in_move(world: PlanningWorld, kin, arm_plant, q_start, stick, split: RotationSplit,
                  design, index: int, t0: float, limits: MotionLimits = MotionLimits(),
                  cfg: SlideInConfig = SlideInConfig()):
    """A move whose placement slides in along the diagonal (from the side slide_in_side
    chooses); (None, note) if it cannot be planned (the caller then falls back to the
    top-down primitive and reports the note). `arm_plant` times the pieces (TOPPRA)."""
    targets = design.world_targets()
    x, y, z, yaw = targets[index]
    top_z = z + lab.STICK_HEIGHT / 2
    side = slide_in_side(design, index)
    start, end = _diagonal_poses((x, y), top_z, side, split.place_yaw_deg, cfg)
    builder = MoveBuilder(kin, arm_plant, limits, q_start, t0)
    X_place = top_down_pose(end[0], end[1], end[2], math.radians(split.place_yaw_deg))
    try:
        world.set(targets[:index], grasp_of(stick, split.pick_yaw_deg))
        pick_and_carry(builder, (stick.x, stick.y), lab.STICK_HEIGHT, split,
                       top_down_pose(start[0], start[1], start[2], math.radians(split.place_yaw_deg)),
                       "diagonal_start", targets[:index])
        diagonal = cartesian_segment(kin, builder.kin.fk(builder.q), X_place, builder.q)
        bspline, clearance, note = solve_slide_in_with_restarts(
            world, builder.q, diagonal[-1], start, end, split.place_yaw_deg, limits, cfg,
            guess_path=diagonal)
        builder.piece(_sampled(bspline, builder.t, limits), "place", diagonal[-1], X_place)
        builder.switch_suction(False)
        builder.line(tip_pose(x, y, top_z + HOVER + APPROACH_HEIGHT, split.place_yaw_deg),
                     "above_placed")
    except PlanningError as e:
        return None, f"slide-in not planned ({e}); top-down instead"
    move = builder.build(f"stick->placement_{index}", MoveKind.SLIDE_IN,
                         [f"{note}; dense-check clearance {clearance * 1000:.2f} mm"])
    return move, f"{note}, clearance {clearance * 1000:.2f} mm"


def _sampled(bspline, t0: float, limits: MotionLimits, dt: float = 0.02) -> PiecewisePolynomial:
    """The optimized B-spline as the stored cubic Hermite form, slowed if sampling it
    overshoots a limit."""
    T = bspline.end_time() - bspline.start_time()
    for stretch in (1.0, 1.1, 1.25, 1.5, 2.0):
        times = np.linspace(0.0, T * stretch, max(2, int(math.ceil(T * stretch / dt)) + 1))
        q = np.array([bspline.value(bspline.start_time() + t / stretch).ravel() for t in times])
        qd = np.array([bspline.EvalDerivative(bspline.start_time() + t / stretch, 1).ravel()
                       for t in times]) / stretch
        qd[0] = qd[-1] = 0.0
        piece = PiecewisePolynomial.CubicHermite(times + t0, q.T, qd.T)
        v, a = limit_ratios(piece, limits, 2000)
        if v <= 1.0 and a <= 1.0:
            return piece
    raise PlanningError("the slide-in cannot be sampled within the joint limits")
