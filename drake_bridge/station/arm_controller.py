"""The arm's trajectory-tracking controller (the role of the UR controller's servo loop)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.trajectories import PiecewisePolynomial, Trajectory


def hold_trajectory(q, t_start: float = 0.0, t_end: float = 1.0) -> PiecewisePolynomial:
    """A trajectory that stays at q."""
    q = np.asarray(q, dtype=float).reshape(-1, 1)
    return PiecewisePolynomial.ZeroOrderHold([t_start, t_end], np.hstack([q, q]))


class JointTrajectoryController(LeafSystem):
    """Tracks a desired joint trajectory through the plant's joint servos.

    The trajectory is sampled at the current time (held at its end points outside its span);
    its velocity is clipped to the UR3's joint velocity limits. The plant's PD servos turn the
    desired state into torque, plus the gravity feed-forward computed here, and the plant
    clamps the total to the actuators' effort limits.

    Input ports:
      trajectory: a pydrake Trajectory of the six joint angles over absolute simulation time
        (abstract value; any Trajectory: PiecewisePolynomial, BsplineTrajectory, ...).
      arm_state: [q, v] of the arm (12).
    Output ports:
      desired_state: [q_d, v_d] for the plant's desired-state input (12).
      feedforward_torque: gravity compensation for the plant's actuation input (6).
    """

    def __init__(self, control_plant: MultibodyPlant, velocity_limits):
        super().__init__()
        self._plant = control_plant
        # A scratch context for the gravity computation (a cache, not state).
        self._plant_context = control_plant.CreateDefaultContext()
        self._v_max = np.asarray(velocity_limits, dtype=float)
        n = control_plant.num_positions()
        self._n = n
        self.DeclareAbstractInputPort("trajectory", AbstractValue.Make(hold_trajectory(np.zeros(n))))
        state_port = self.DeclareVectorInputPort("arm_state", 2 * n)
        self.DeclareVectorOutputPort("desired_state", 2 * n, self._calc_desired_state)
        self.DeclareVectorOutputPort("feedforward_torque", n, self._calc_feedforward,
                                     {state_port.ticket()})

    def _sample(self, trajectory: Trajectory, t: float):
        t_clamped = min(max(t, trajectory.start_time()), trajectory.end_time())
        q = trajectory.value(t_clamped).reshape(-1)
        if trajectory.start_time() < t < trajectory.end_time():
            v = trajectory.EvalDerivative(t, 1).reshape(-1)
        else:
            v = np.zeros_like(q)
        if q.shape[0] != self._n:
            raise ValueError(f"arm trajectory has {q.shape[0]} rows; the arm has {self._n} joints")
        return q, np.clip(v, -self._v_max, self._v_max)

    def _calc_desired_state(self, context, output: BasicVector):
        trajectory = self.get_input_port(0).Eval(context)
        q, v = self._sample(trajectory, context.get_time())
        output.SetFromVector(np.concatenate([q, v]))

    def _calc_feedforward(self, context, output: BasicVector):
        x = self.get_input_port(1).Eval(context)
        self._plant.SetPositions(self._plant_context, x[: self._n])
        output.SetFromVector(-self._plant.CalcGravityGeneralizedForces(self._plant_context))
