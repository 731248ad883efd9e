"""The arm's self- and world-clearance check on the planner's plant."""

import numpy as np
import pytest

from drake_bridge import lab
from drake_bridge.motion.arm_clearance import ArmClearance
from drake_bridge.motion.primitives import MotionLimits, rotate_and_move
from drake_bridge.motion.rotation import REPORT_BIAS_DEG, plan_rotation
from drake_bridge.robot import home_q, robot_kinematics
from drake_bridge.station import make_planning_plant

# Measured in a seeded build: the elbow folded this far near the base runs the wrist into
# the shoulder and upper arm (the simulated arm stopped 0.04 rad short of it).
FOLDED = np.array([2.92, -1.046, 2.883, -3.402, -1.57, 0.89])


@pytest.fixture(scope="module")
def planning(default_scenario):
    diagram, plant, _, models = make_planning_plant(default_scenario)
    return ArmClearance(diagram, plant, models), plant


def test_the_home_pose_is_clear(planning, default_scenario):
    clearance, _ = planning
    assert clearance.violation(home_q(default_scenario)) is None


def test_a_folded_arm_running_into_itself_is_named(planning):
    clearance, _ = planning
    hit = clearance.violation(FOLDED, 1.5)
    assert hit is not None and hit.distance < -0.005
    assert {hit.body_a, hit.body_b} & {"wrist_1_link"}
    assert "wrist_1_link" in hit.describe() and "mm into" in hit.describe()
    assert "t = 1.50 s" in hit.describe()


def _move(scenario, plant, target_yaw, symmetric):
    kin = robot_kinematics(scenario)
    stick, place = (0.0710, 0.2494, lab.STICK_HEIGHT), (0.27, 0.343, lab.STICK_HEIGHT)
    split = plan_rotation(kin, stick, place, 53.0, target_yaw, REPORT_BIAS_DEG, symmetric)
    return rotate_and_move(kin, plant, home_q(scenario), stick[:2], lab.STICK_HEIGHT,
                           place[:2], place[2], split, 0.0, MotionLimits())


def test_of_two_splits_for_a_stick_near_the_base_only_the_folding_one_is_refused(
        planning, default_scenario):
    # The rule's split (+37 deg) reaches the pick with the elbow folded into the wrist;
    # turning the stick end for end (-143 deg) keeps the arm open.
    clearance, plant = planning
    folding = _move(default_scenario, plant, 90.0, True)
    hit = clearance.check(folding.trajectory)
    assert hit is not None and hit.distance < clearance.self_clearance
    assert folding.trajectory.start_time() <= hit.time <= folding.trajectory.end_time()
    assert clearance.check(_move(default_scenario, plant, 270.0, False).trajectory) is None
