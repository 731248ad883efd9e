"""What exists in the lab, added to a MultibodyPlant: table, UR3 with its cup, sticks.

The same functions build the simulation plant and the planner's plant, so both always
agree on geometry (the manipulation course's station pattern).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex, PdControllerGains

from drake_bridge import lab
from drake_bridge.geometry import pose_to_transform
from drake_bridge.kinematics import JOINT_NAMES
from drake_bridge.layout import stick_poses
from drake_bridge.paths import model_file
from drake_bridge.robot import home_q, joint_limits
from drake_bridge.scenario import Scenario, stick_lengths
from drake_bridge.station.stick_model import stick_model_text


@dataclass
class LabModels:
    """Model instances added to one plant."""

    table: ModelInstanceIndex
    markers: list[ModelInstanceIndex]
    arm: ModelInstanceIndex
    cup: ModelInstanceIndex
    sticks: list[ModelInstanceIndex]


def stick_name(k: int) -> str:
    return f"stick_{k}"


def add_lab(plant: MultibodyPlant, scenario: Scenario, with_sticks: bool = True,
            with_servo: bool = True) -> LabModels:
    """Add table, base plate, UR3, suction cup and (optionally) the scenario's sticks.

    Call before Finalize(). The sticks start at their scenario poses (default free-body
    poses); `with_servo` gives the arm joint PD servos (the simulation plant's actuators).
    """
    parser = Parser(plant)
    (table,) = parser.AddModels(model_file("lab_table.sdf"))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("table", table))
    markers = add_markers(plant, scenario.markers)
    (arm,) = parser.AddModels(model_file("ur3.urdf"))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", arm),
                     pose_to_transform(scenario.robot.base))
    (cup,) = parser.AddModels(model_file("suction_cup.sdf"))
    plant.WeldFrames(plant.GetFrameByName("tool0", arm), plant.GetFrameByName("suction_cup", cup))
    limits = joint_limits(scenario)
    for i, name in enumerate(JOINT_NAMES):
        joint = plant.GetJointByName(name, arm)
        joint.set_position_limits([limits.lower[i]], [limits.upper[i]])
        joint.set_default_angle(float(home_q(scenario)[i]))
    if with_servo:
        r = scenario.robot
        # The un-scoped actuator list: the per-instance one is empty before Finalize().
        for actuator_index in plant.GetJointActuatorIndices():
            actuator = plant.get_joint_actuator(actuator_index)
            if actuator.model_instance() != arm:
                continue
            i = JOINT_NAMES.index(actuator.joint().name())
            actuator.set_controller_gains(PdControllerGains(p=r.kp[i], d=r.kd[i]))
    sticks = []
    if with_sticks:
        stick_file = model_file("stick_hydroelastic.sdf" if scenario.physics.contact ==
                                "hydroelastic" else "stick.sdf")
        poses = stick_poses(scenario)
        lengths = stick_lengths(scenario, len(poses))
        nominal = Path(stick_file).read_text()
        for k, (pose, length) in enumerate(zip(poses, lengths)):
            (inst,) = Parser(plant, stick_name(k)).AddModelsFromString(
                stick_model_text(nominal, float(length)), "sdf")
            body = plant.GetBodyByName("stick", inst)
            plant.SetDefaultFloatingBaseBodyPose(body, stick_pose_on_table(pose.x, pose.y, pose.yaw_deg))
            sticks.append(inst)
    return LabModels(table=table, markers=markers, arm=arm, cup=cup, sticks=sticks)


def add_markers(plant: MultibodyPlant, markers_xy) -> list[ModelInstanceIndex]:
    """The calibration markers, welded to the table (their tops at the block-top height)."""
    instances = []
    for k, (x, y) in enumerate(markers_xy):
        (inst,) = Parser(plant, f"marker_{k}").AddModels(model_file("marker.sdf"))
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("marker", inst),
                         RigidTransform([x, y, lab.BLOCK / 2]))
        instances.append(inst)
    return instances


def stick_pose_on_table(x: float, y: float, yaw_deg: float, level: int = 1) -> RigidTransform:
    """X_WS of a flat stick whose bottom lies (level - 1) sticks above the table."""
    z = (level - 0.5) * lab.STICK_HEIGHT
    return RigidTransform(RotationMatrix.MakeZRotation(math.radians(yaw_deg)), [x, y, z])
