import math

import numpy as np
import pytest

from drake_bridge.motion.primitives import (
    MotionLimits,
    PlanningError,
    cartesian_segment,
    limit_ratios,
    tip_pose,
)
from drake_bridge.station.world import robot_kinematics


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


def test_a_timing_that_never_ends_is_a_planning_error(default_scenario, monkeypatch):
    # Seen in a seeded build (lab, seed 44): TOPPRA returned a timing of infinite duration
    # for a path that stalls at a knot, and sampling it crashed the whole build.
    import drake_bridge.motion.primitives as primitives
    from drake_bridge.motion.primitives import PlanningError, time_parameterize
    from drake_bridge.station import make_planning_plant

    class Endless:
        def end_time(self):
            return math.inf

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
    with pytest.raises(PlanningError, match="no finite timing"):
        time_parameterize(plant, Q, MotionLimits(), 0.0)
