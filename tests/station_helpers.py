"""Helpers for tests that drive the station: a scripted pick-carry-place in one diagram."""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_bridge import lab
from drake_bridge.kinematics import top_down_pose
from drake_bridge.layout import stick_poses
from drake_bridge.robot import home_q, robot_kinematics
from drake_bridge.station import add_station


def waypoint_trajectory(times, knots) -> PiecewisePolynomial:
    """Joint-space path through knots, stopping at each (no overshoot between knots)."""
    knots = np.array(knots).T
    return PiecewisePolynomial.CubicHermite(times, knots, np.zeros_like(knots))


@dataclass
class ScriptedRun:
    diagram: object
    station: object
    simulator: Simulator
    context: object

    def stick_pose(self, k):
        plant = self.station.plant
        pc = plant.GetMyContextFromRoot(self.context)
        return plant.EvalBodyPoseInWorld(pc, plant.GetBodyByName("stick", self.station.models.sticks[k]))

    def tip_pose(self):
        plant = self.station.plant
        pc = plant.GetMyContextFromRoot(self.context)
        return plant.CalcRelativeTransform(pc, plant.world_frame(), plant.GetFrameByName("cup_tip"))

    def holding(self) -> int:
        return int(self.station.suction.GetOutputPort("holding").Eval(
            self.station.suction.GetMyContextFromRoot(self.context))[0])


def scripted_run(scenario, arm_trajectory, suction_times, suction_values) -> ScriptedRun:
    """The station with a fixed arm trajectory and a suction on/off schedule, in one diagram."""
    builder = DiagramBuilder()
    station = add_station(builder, scenario)
    arm = builder.AddSystem(ConstantValueSource(AbstractValue.Make(arm_trajectory)))
    builder.Connect(arm.get_output_port(), station.controller.GetInputPort("trajectory"))
    schedule = PiecewisePolynomial.ZeroOrderHold(
        list(suction_times), np.array([list(suction_values)], dtype=float))
    suction = builder.AddSystem(TrajectorySource(schedule))
    builder.Connect(suction.get_output_port(), station.suction.GetInputPort("suction_on"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    return ScriptedRun(diagram, station, simulator, simulator.get_mutable_context())


def pick_carry_place(scenario, k: int, dx: float, dy: float, grasp_offset=(0.0, 0.0),
                     hover: float = 0.001, carry_height: float = 0.08):
    """Pick stick k top-down, carry it by (dx, dy), place and release.

    `hover` is the gap between the cup lip and the stick's top face at the pick; the grasp
    point is the stick centre plus `grasp_offset` (m, world). Returns (run, phases) where
    phases gives the times of grasp, carry start/end, release and the end.
    """
    kin = robot_kinematics(scenario)
    pose = stick_poses(scenario)[k]
    yaw = math.radians(pose.yaw_deg) + math.pi / 2
    gx, gy = pose.x + grasp_offset[0], pose.y + grasp_offset[1]
    z_pick = lab.STICK_HEIGHT + hover

    def ik(x, y, z, ref):
        solutions = kin.ik(top_down_pose(x, y, z, yaw), ref)
        assert solutions, f"test pose ({x}, {y}, {z}) unreachable"
        return solutions[0]

    q0 = home_q(scenario)
    above = ik(gx, gy, carry_height, q0)
    at = ik(gx, gy, z_pick, above)
    above_target = ik(gx + dx, gy + dy, carry_height, above)
    at_target = ik(gx + dx, gy + dy, z_pick, above_target)
    times = [0.0, 2.0, 3.0, 3.6, 4.6, 6.6, 7.6, 8.2, 9.2]
    knots = [q0, above, at, at, above, above_target, at_target, at_target, above_target]
    phases = dict(grasp=3.3, carry_start=4.6, carry_end=6.6, release=7.9, end=9.2)
    run = scripted_run(scenario, waypoint_trajectory(times, knots),
                       [0.0, phases["grasp"], phases["release"], 100.0], [0.0, 1.0, 0.0, 0.0])
    return run, phases
