import math

import numpy as np
import pytest

from drake_bridge.motion.primitives import (
    MotionLimits,
    PlanningError,
    cartesian_segment,
    hermite_limit_ratios,
    limit_ratios,
    tip_pose,
)
from drake_bridge.robot import robot_kinematics


def yaw_of(X):
    return math.degrees(math.atan2(X[1, 0], X[0, 0]))


def test_waypoints_are_the_reports(planned):
    kin, stick, split, move = planned
    labels = [w.label for w in move.waypoints]
    assert labels == ["start", "above_pick", "pick", "lifted", "above_place", "place",
                      "above_placed"]
    at = {w.label: w for w in move.waypoints}
    for w in move.waypoints[1:]:
        X = kin.fk(w.q)
        assert np.allclose(X[:3, 3], w.X_WT[:3, 3], atol=1e-9)
        assert np.allclose(move.trajectory.value(w.time).ravel(), w.q, atol=1e-9)
    assert at["pick"].X_WT[:3, 3] == pytest.approx([stick.x, stick.y, 0.026])
    assert at["above_pick"].X_WT[2, 3] == pytest.approx(0.076)
    assert at["place"].X_WT[:3, 3] == pytest.approx([0.27, 0.343, 0.051])
    assert yaw_of(at["pick"].X_WT) == pytest.approx(split.pick_yaw_deg)
    assert yaw_of(at["place"].X_WT) == pytest.approx(split.place_yaw_deg)


def test_suction_switches_at_rest_at_pick_and_place(planned):
    _, _, _, move = planned
    (t_on, on), (t_off, off) = move.suction
    assert on and not off
    for t in (t_on, t_on + 0.2, t_off, t_off + 0.2):
        assert np.abs(move.trajectory.EvalDerivative(t, 1)).max() < 1e-9
    assert move.start_time == 2.0
    assert np.abs(move.trajectory.EvalDerivative(move.end_time, 1)).max() < 1e-9


def test_trajectory_is_within_the_velocity_and_acceleration_limits(planned):
    _, _, _, move = planned
    v, a = limit_ratios(move.trajectory, MotionLimits(), samples_per_s=2000)
    assert v <= 1.0 and a <= 1.0


def test_descents_are_straight_down_and_the_wrist_never_flips(planned):
    kin, _, _, move = planned
    at = {w.label: w.time for w in move.waypoints}
    for start, end in (("above_pick", "pick"), ("above_place", "place")):
        ts = np.linspace(at[start], at[end], 60)
        P = np.array([kin.fk(move.trajectory.value(t).ravel())[:3, 3] for t in ts])
        assert np.abs(P[:, :2] - P[0, :2]).max() < 0.0005
    ts = np.linspace(move.start_time, move.end_time, 4000)
    Q = np.array([move.trajectory.value(t).ravel() for t in ts])
    assert np.abs(np.diff(Q, axis=0)).max() < 0.02  # no jump between 2 ms samples


def test_unreachable_segment_is_a_planning_error(default_scenario):
    kin = robot_kinematics(default_scenario)
    with pytest.raises(PlanningError, match="no IK solution"):
        cartesian_segment(kin, tip_pose(0.3, 0.1, 0.1, 0), tip_pose(0.8, 0.1, 0.1, 0),
                          kin.top_down_ik(0.3, 0.1, 0.1, 0.0)[0])


def test_the_exact_limit_check_finds_what_a_dense_check_finds():
    # A cubic Hermite spline through random knots: the exact peaks (segment ends, and the
    # velocity where the acceleration crosses zero) are at least the densest sampled ones
    # and within what 100k samples miss between them.
    from pydrake.trajectories import PiecewisePolynomial
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.01, 0.03, 40))
    q = rng.normal(size=(40, 6)) * 0.02
    qdot = rng.normal(size=(40, 6))
    limits = MotionLimits()
    exact = hermite_limit_ratios(times, q, qdot, limits)
    spline = PiecewisePolynomial.CubicHermite(times, q.T, qdot.T)
    dense = limit_ratios(spline, limits, samples_per_s=100_000)
    assert exact[0] >= dense[0] - 1e-9 and exact[0] == pytest.approx(dense[0], rel=1e-3)
    assert exact[1] >= dense[1] - 1e-9 and exact[1] == pytest.approx(dense[1], rel=1e-3)


def test_a_timing_that_never_ends_is_a_planning_error(default_scenario, monkeypatch):
    # Seen in a seeded build (lab, seed 44): TOPPRA returned a timing of infinite duration
    # for a path that stalls at a knot, and sampling it crashed the whole build.
    import drake_bridge.motion.primitives as primitives
    from drake_bridge.motion.primitives import PlanningError, time_parameterize
    from drake_bridge.station import make_planning_plant

    class Endless:
        duration = math.inf

        def end_time(self):
            return self.duration

    class StallingToppra:
        CalcGridPoints = staticmethod(lambda path, options: np.linspace(0, 1, 5))

        def __init__(self, path, plant, grid):
            pass

        def AddJointVelocityLimit(self, lo, hi):
            pass

        def AddJointAccelerationLimit(self, lo, hi):
            pass

        def SolvePathParameterization(self):
            return Endless()

    _, plant, _, _ = make_planning_plant(default_scenario)
    monkeypatch.setattr(primitives, "Toppra", StallingToppra)
    Q = np.linspace(np.zeros(6), np.full(6, 0.3), 10)
    with pytest.raises(PlanningError, match="the path stalls"):
        time_parameterize(plant, Q, MotionLimits(), 0.0)
    # Finite but enormous (optimal seed 9, the lab's pipeline: 17 GB to sample): the same.
    Endless.duration = 1e7
    with pytest.raises(PlanningError, match="the path stalls"):
        time_parameterize(plant, Q, MotionLimits(), 0.0)


def _carry_samples(move, n=400):
    """Joint samples of the carry: from the grip (after the suction's dwell) to above the
    placement (the descent onto the stick below is not a carry)."""
    on = next(t for t, o in move.suction if o)
    end = next(w.time for w in move.waypoints if w.label == "above_place")
    ts = np.linspace(on + 0.3, end, n)
    return move.trajectory.vector_values(ts).T


def test_a_carry_over_a_built_stick_too_high_is_refused(default_scenario, planned):
    from drake_bridge.motion.primitives import (
        CARRY_CLEARANCE,
        carry_clearance,
        rotate_and_move,
    )
    from drake_bridge.robot import home_q
    from drake_bridge.station import make_planning_plant

    kin, stick, split, move = planned
    Q = _carry_samples(move)
    # A built stick right under the middle of the carry, its top 5 mm below the held
    # stick's underside there (a tower taller than the target's level): refused, named.
    X_mid = kin.fk(Q[len(Q) // 2])
    underside = X_mid[2, 3] - 0.001 - 0.025
    tall = [(X_mid[0, 3], X_mid[1, 3], underside - 0.005 - 0.0125, 0.0)]
    assert carry_clearance(kin, Q, tall)[0] == pytest.approx(0.005, abs=1e-6)
    _, plant, _, _ = make_planning_plant(default_scenario)
    with pytest.raises(PlanningError, match=r"passes 5\.0 mm above the built stick"):
        rotate_and_move(kin, plant, home_q(default_scenario), (stick.x, stick.y), 0.025,
                        (0.27, 0.343), 0.05, split, t0=2.0, built=tall)
    # The same stick 20 mm lower is cleared, and the move is the one planned without it.
    low = [(tall[0][0], tall[0][1], tall[0][2] - 0.020, 0.0)]
    cleared = rotate_and_move(kin, plant, home_q(default_scenario), (stick.x, stick.y), 0.025,
                              (0.27, 0.343), 0.05, split, t0=2.0, built=low)
    assert carry_clearance(kin, _carry_samples(cleared), low)[0] >= CARRY_CLEARANCE
    assert cleared.end_time == pytest.approx(move.end_time)
    # Beside the path, it is not under the carry at all.
    aside = [(tall[0][0] + 0.2, tall[0][1], tall[0][2], 0.0)]
    assert carry_clearance(kin, Q, aside) == (math.inf, None)


def test_a_far_pick_climbs_clear_of_the_built_towers(default_scenario):
    """Optimal seed 22 (the README's fall at 2 ms): the stick of placement 8 lies 0.51 m from
    the base axis, too far to rise to the carry height where it lies; its diagonal climb
    used to pass over the -y tower with the held stick overlapping it (-1.4 mm in this
    open-loop plan). Every carry of the plan now clears every built stick."""
    from drake_bridge.design import get_design
    from drake_bridge.motion.build_plan import plan_build
    from drake_bridge.motion.primitives import CARRY_CLEARANCE, carry_clearance
    from drake_bridge.sessions.perceive import with_seed

    scenario = with_seed(default_scenario, 22)
    design = get_design("optimal")
    plan = plan_build(scenario, design)
    assert len(plan.moves) == 11
    kin = robot_kinematics(scenario)
    targets = design.world_targets()
    climbs = [m for m in plan.moves if "climbed" in [w.label for w in m.waypoints]]
    assert climbs
    for a, m in zip(plan.assignments, plan.moves):
        assert carry_clearance(kin, _carry_samples(m), targets[:a.placement])[0] >= CARRY_CLEARANCE


def test_toppras_line_for_a_path_it_cannot_time_is_counted_not_printed(caplog):
    # The planner turns such a path into a PlanningError and goes on; other Drake errors
    # still reach the terminal.
    import logging

    from drake_bridge.motion import primitives

    drake_logger = logging.getLogger("drake")
    before = primitives._UntimedPathFilter.untimed
    with caplog.at_level(logging.INFO):
        drake_logger.error("Toppra failed to find the maximum path acceleration at knot 3/9.")
        drake_logger.error("Something else went wrong.")
    assert [r.getMessage() for r in caplog.records] == ["Something else went wrong."]
    assert primitives._UntimedPathFilter.untimed == before + 1

