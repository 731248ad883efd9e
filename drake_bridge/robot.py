"""The scenario's UR3 as the planner models it: closed-form kinematics at the scenario's
base pose and joint limits, its home, and where a top-down pick folds it onto its base."""

from __future__ import annotations

import math

import numpy as np

from drake_bridge.geometry import pose_to_transform
from drake_bridge.kinematics import JointLimits, UR3Kinematics
from drake_bridge.scenario import Scenario

# Closer than this (horizontally) to the base axis, a top-down pick folds the arm onto its
# own base: measured, a stick at 0.216 m gave an empty pick and then a diverging
# simulation; 0.245 m and beyond pick cleanly.
MIN_PICK_RADIUS = 0.235


def joint_limits(scenario: Scenario) -> JointLimits:
    """Position limits (rad): +-360 deg, the elbow and the joint-6 window from the scenario."""
    r = scenario.robot
    lower = [-360.0, -360.0, -r.elbow_limit_deg, -360.0, -360.0, r.joint6_window_deg[0]]
    upper = [360.0, 360.0, r.elbow_limit_deg, 360.0, 360.0, r.joint6_window_deg[1]]
    return JointLimits(lower=tuple(math.radians(v) for v in lower),
                       upper=tuple(math.radians(v) for v in upper))


def robot_kinematics(scenario: Scenario) -> UR3Kinematics:
    """Closed-form kinematics for the scenario's robot placement and limits."""
    return UR3Kinematics(X_WB=pose_to_transform(scenario.robot.base).GetAsMatrix4(),
                         limits=joint_limits(scenario))


def home_q(scenario: Scenario) -> np.ndarray:
    """The arm's home joint angles (rad): out of the camera's view."""
    return np.radians(scenario.robot.home_q_deg)


def base_radius(kin: UR3Kinematics, x: float, y: float) -> float:
    """Horizontal distance (m) of (x, y) from the arm's base axis."""
    return float(math.hypot(x - kin.X_WB[0, 3], y - kin.X_WB[1, 3]))
