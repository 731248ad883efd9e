import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.trajectories import PiecewisePolynomial
from station_helpers import waypoint_trajectory

from drake_bridge.errors import InputError
from drake_bridge.robot import home_q
from drake_bridge.station import build_station
from drake_bridge.station.arm_controller import TrajectorySampler, hold_trajectory


def test_sampler_holds_the_end_points_and_clips_velocity():
    limits = np.full(6, 1.0)
    sampler = TrajectorySampler(limits)
    context = sampler.CreateDefaultContext()
    q0, q1 = np.zeros(6), np.full(6, 4.0)
    fast = PiecewisePolynomial.FirstOrderHold([1.0, 2.0], np.stack([q0, q1], axis=1))
    sampler.get_input_port(0).FixValue(context, fast)
    for t, q_expected, v_expected in ((0.5, 0.0, 0.0), (1.5, 2.0, 1.0), (3.0, 4.0, 0.0)):
        context.SetTime(t)
        x = sampler.get_output_port(0).Eval(context)
        assert np.allclose(x[:6], q_expected) and np.allclose(x[6:], v_expected)


def test_sampler_rejects_a_trajectory_of_the_wrong_size():
    sampler = TrajectorySampler(np.ones(6))
    context = sampler.CreateDefaultContext()
    sampler.get_input_port(0).FixValue(context, hold_trajectory(np.zeros(3)))
    with pytest.raises(InputError, match="3 rows; the arm has 6 joints"):
        sampler.get_output_port(0).Eval(context)


def test_arm_tracks_a_trajectory_within_the_effort_limits(default_scenario):
    diagram, station = build_station(default_scenario)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    q0 = home_q(default_scenario)
    q1 = q0 + np.radians([-60, 20, -30, 25, 30, -60])
    trajectory = waypoint_trajectory([0.0, 2.0, 3.0], [q0, q1, q1])
    diagram.GetInputPort("trajectory").FixValue(context, trajectory)
    diagram.GetInputPort("suction_on").FixValue(context, [0.0])
    plant = station.plant
    pc = plant.GetMyContextFromRoot(context)
    effort = np.array([56, 56, 28, 12, 12, 12.0])
    worst_error, worst_torque = 0.0, np.zeros(6)
    for t in np.arange(0.05, 3.0, 0.05):
        simulator.AdvanceTo(t)
        q = plant.GetPositions(pc, station.models.arm)
        worst_error = max(worst_error, np.abs(q - trajectory.value(t).ravel()).max())
        tau = plant.get_net_actuation_output_port(station.models.arm).Eval(pc)
        worst_torque = np.maximum(worst_torque, np.abs(tau))
    assert worst_error < math.radians(1.0)          # tracks while moving
    assert np.abs(q - q1).max() < math.radians(0.05)  # and settles on the goal
    assert np.all(worst_torque <= effort + 1e-9)


def test_a_step_command_saturates_at_the_effort_limits(default_scenario):
    """A step asks the servos for far more torque than the UR3 has: the plant clamps it."""
    diagram, station = build_station(default_scenario)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    q0 = home_q(default_scenario)
    step = PiecewisePolynomial.ZeroOrderHold([0.0, 1.0], np.stack([q0 + 0.5, q0 + 0.5], axis=1))
    diagram.GetInputPort("trajectory").FixValue(context, step)
    diagram.GetInputPort("suction_on").FixValue(context, [0.0])
    plant = station.plant
    pc = plant.GetMyContextFromRoot(context)
    effort = np.array([56, 56, 28, 12, 12, 12.0])
    simulator.AdvanceTo(0.01)
    tau = np.abs(plant.get_net_actuation_output_port(station.models.arm).Eval(pc))
    assert np.all(tau <= effort + 1e-9)
    assert np.allclose(tau, effort)  # every joint is saturated by the step
