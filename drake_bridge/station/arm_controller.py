"""The arm's trajectory-tracking controller (the role of the UR controller's servo loop)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem
from pydrake.trajectories import PiecewisePolynomial, Trajectory

from drake_bridge.errors import InputError


def hold_trajectory(q, t_start: float = 0.0, t_end: float = 1.0) -> PiecewisePolynomial:
    """A trajectory that stays at q."""
    q = np.asarray(q, dtype=float).reshape(-1, 1)
    return PiecewisePolynomial.ZeroOrderHold([t_start, t_end], np.hstack([q, q]))


class TrajectorySampler(LeafSystem):
    """Samples a joint trajectory received on an input port into a desired state.

    Held at its end points outside its time span; the velocity is clipped to the joint
    velocity limits.

    Input ports:
      trajectory: a pydrake Trajectory (rows = joints) over absolute simulation time
        (abstract value; any Trajectory: PiecewisePolynomial, BsplineTrajectory, ...).
    Output ports:
      desired_state: [q_d, v_d] (2n).
    """

    def __init__(self, velocity_limits):
        super().__init__()
        self._v_max = np.asarray(velocity_limits, dtype=float)
        n = len(self._v_max)
        self.DeclareAbstractInputPort("trajectory", AbstractValue.Make(hold_trajectory(np.zeros(n))))
        self.DeclareVectorOutputPort("desired_state", 2 * n, self._calc_desired_state)

    def _calc_desired_state(self, context, output: BasicVector):
        trajectory: Trajectory = self.get_input_port(0).Eval(context)
        t = context.get_time()
        t_clamped = min(max(t, trajectory.start_time()), trajectory.end_time())
        q = trajectory.value(t_clamped).reshape(-1)
        if q.shape[0] != self._v_max.shape[0]:
            raise InputError(f"arm trajectory has {q.shape[0]} rows; the arm has "
                             f"{self._v_max.shape[0]} joints")
        if trajectory.start_time() < t < trajectory.end_time():
            v = np.clip(trajectory.EvalDerivative(t, 1).reshape(-1), -self._v_max, self._v_max)
        else:
            v = np.zeros_like(q)
        output.SetFromVector(np.concatenate([q, v]))


class ArmController(Diagram):
    """Tracks a desired joint trajectory through the plant's joint PD servos.

    The sampler turns the trajectory into the servos' desired state; Drake's gravity
    compensation (on a plant of the arm and its cup) adds the feed-forward torque; the plant
    clamps the total to the actuators' effort limits (56, 56, 28, 12, 12, 12 N m).

    Input ports:
      trajectory: a pydrake Trajectory of the six joint angles (abstract).
      arm_state: [q, v] of the arm (12).
    Output ports:
      desired_state: for the plant's desired-state input of the arm (12).
      feedforward_torque: for the plant's actuation input of the arm (6).
    """

    def __init__(self, control_plant: MultibodyPlant, velocity_limits):
        super().__init__()
        builder = DiagramBuilder()
        sampler = builder.AddNamedSystem("trajectory_sampler", TrajectorySampler(velocity_limits))
        gravity = builder.AddNamedSystem("gravity_compensation", InverseDynamics(
            control_plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation))
        builder.ExportInput(sampler.get_input_port(0), "trajectory")
        builder.ExportInput(gravity.get_input_port_estimated_state(), "arm_state")
        builder.ExportOutput(sampler.get_output_port(0), "desired_state")
        builder.ExportOutput(gravity.get_output_port_generalized_force(), "feedforward_torque")
        builder.BuildInto(self)
        self._control_plant = control_plant  # the gravity system keeps a reference to it
