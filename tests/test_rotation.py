import math

import pytest

from drake_bridge.kinematics import top_down_pose
from drake_bridge.layout import stick_poses
from drake_bridge.motion.rotation import (
    RotationError,
    minimum_angle,
    plan_rotation,
    rotation_split,
)
from drake_bridge.robot import robot_kinematics


@pytest.mark.parametrize("target, start, turn", [
    (90, 10, 80),       # a plain turn
    (90, -100, -170),   # the long way round is refused: -170, not +190
    (-170, 170, 20),    # wrap-around near +-180
    (170, -170, -20),
    (0, 180, -180),     # exactly half a turn: the formula's range is [-180, 180)
    (10, 10, 0),
])
def test_minimum_angle_is_the_reports_formula(target, start, turn):
    assert minimum_angle(target, start) == pytest.approx(turn)
    assert -180 <= minimum_angle(target, start) < 180


def test_split_is_half_at_pick_half_at_place_with_the_bias():
    split = rotation_split(10, 90, symmetric=False)
    assert split.turn_deg == 80
    assert split.pick_yaw_deg == pytest.approx(-80 / 2 + 45)
    assert split.place_yaw_deg == pytest.approx(80 / 2 + 45)
    assert split.place_yaw_deg - split.pick_yaw_deg == pytest.approx(split.turn_deg)
    assert rotation_split(10, 90, bias_deg=0, symmetric=False).pick_yaw_deg == -40


def test_any_end_first_takes_the_smaller_turn():
    colour_ordered = rotation_split(-100, 90, symmetric=False)
    any_end = rotation_split(-100, 90, symmetric=True)
    assert colour_ordered.turn_deg == -170 and colour_ordered.target_yaw_deg == 90
    assert any_end.turn_deg == 10 and any_end.target_yaw_deg == -90


def window_ok(kin, xyz, yaw_deg):
    solutions = kin.ik(top_down_pose(*xyz, math.radians(yaw_deg)))
    return solutions and all(-170 <= math.degrees(q[5]) <= 170 for q in solutions)


def test_planned_split_fits_the_joint6_window(default_scenario):
    kin = robot_kinematics(default_scenario)
    for pose in stick_poses(default_scenario):
        pick, place = (pose.x, pose.y, 0.025), (0.27, 0.343, 0.05)
        split = plan_rotation(kin, pick, place, pose.yaw_deg, 90)
        assert window_ok(kin, pick, split.pick_yaw_deg)
        assert window_ok(kin, place, split.place_yaw_deg)


def test_a_target_that_needs_the_45_degree_bias(default_scenario):
    """Without the report's bias this turn does not fit the joint limits; with it, it does."""
    kin = robot_kinematics(default_scenario)
    pick, place, start = (0.309, -0.238, 0.025), (0.324, 0.096, 0.05), 96.0
    with pytest.raises(RotationError):
        plan_rotation(kin, pick, place, start, 90, bias_deg=0.0, biases=[])
    split = plan_rotation(kin, pick, place, start, 90, bias_deg=45.0, biases=[])
    assert split.pick_yaw_deg == pytest.approx(-split.turn_deg / 2 + 45)


def test_no_split_fits_an_unreachable_place(default_scenario):
    kin = robot_kinematics(default_scenario)
    with pytest.raises(RotationError, match=r"joint 6 in \[-170, 170\] deg.*out of reach"):
        plan_rotation(kin, (0.06, -0.18, 0.025), (0.6, 0.343, 0.05), 10, 90)
