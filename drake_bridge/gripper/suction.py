"""The suction cup: captures a stick whose top face is at the cup lip and holds it there.

A real cup holds a part wherever it sealed: an off-centre grasp stays off-centre. So the
hold is a stiff spring-damper (force and torque) between the cup and the stick at the
relative pose captured when suction switches on, applied to both bodies as external
wrenches; nothing is teleported, and a hold that needs more than `max_force` lets go.
At switch-off the vacuum decays: the hold weakens linearly to nothing over `release_time`,
so the stick settles onto what it is set on.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_bridge import lab
from drake_bridge.scenario import Suction

# Discrete state layout.
_HELD, _QUAT, _POS, _DROPS, _OFF, _CAPTURES = 0, slice(1, 5), slice(5, 8), 8, 9, 10
_STATE_SIZE = 11
NOT_HOLDING = -1


class SuctionCup(LeafSystem):
    """Suction gripper on the cup body of `plant`.

    Input ports:
      suction_on: 1-vector, > 0.5 means the vacuum is on.
      body_poses: the plant's body_poses output.
      body_spatial_velocities: the plant's body_spatial_velocities output.
    Output ports:
      spatial_forces: wrenches for the plant's applied_spatial_force input.
      sealed: 1-vector, 1 while the cup holds something (what a real cup's vacuum sensor
        reports), else 0.
      holding: 1-vector, the index k of the held stick (stick_k), or -1. Simulation only:
        a real cup cannot tell which stick it holds.
      lost_grips: 1-vector, how many holds broke because they needed more than max_force.
        Simulation only.
    State (discrete, updated every `period`): held index, the captured X_CS (quaternion,
    position), how many times the hold was lost, when the vacuum was switched off (NaN
    while it is on): the held index stays until the decay is over; and how many grasps
    there were (the k-th grasp's off-centre seal is drawn from the seed and k).

    `grasp_offset_sigma` (m, a scenario disturbance, default 0): the cup seals this far
    off where it touched, along and across the stick (normal, per grasp), and the hold
    pulls the stick there: what a real cup sealing off-centre does.
    """

    def __init__(self, plant: MultibodyPlant, cup_body_name: str, X_CT: RigidTransform,
                 stick_body_indices, config: Suction, period: float,
                 grasp_offset_sigma: float = 0.0, seed: int = 0):
        super().__init__()
        self._grasp_sigma, self._seed = float(grasp_offset_sigma), int(seed)
        self._cup = plant.GetBodyByName(cup_body_name).index()
        self._X_CT = X_CT
        self._sticks = list(stick_body_indices)
        self._config = config
        self._half = np.array([lab.STICK_LENGTH, lab.STICK_WIDTH, lab.STICK_HEIGHT]) / 2
        # Per-stick stiffness, so that translation and every rotation axis share one natural
        # frequency sqrt(k / m): a light stick is held as firmly in tilt as in position.
        self._mass, self._K_rot, self._C_rot = [], [], []
        for index in self._sticks:
            body = plant.get_body(index)
            m = body.default_mass()
            inertia = np.diag(body.default_rotational_inertia().CopyToFullMatrix3())
            omega2 = config.stiffness / m
            self._mass.append(m)
            self._K_rot.append(inertia * omega2)
            self._C_rot.append(2 * config.damping_ratio * np.sqrt(inertia * inertia * omega2))

        initial = np.zeros(_STATE_SIZE)
        initial[_HELD] = NOT_HOLDING
        initial[_QUAT] = [1, 0, 0, 0]
        initial[_OFF] = math.nan
        self._state = self.DeclareDiscreteState(initial)
        self.DeclareVectorInputPort("suction_on", 1)
        self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractInputPort("body_spatial_velocities",
                                      AbstractValue.Make([SpatialVelocity()]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_forces,
            {self.xd_ticket(), self.all_input_ports_ticket(), self.time_ticket()})
        self.DeclareVectorOutputPort("sealed", 1, self._calc_sealed, {self.xd_ticket()})
        self.DeclareVectorOutputPort("holding", 1, self._calc_holding, {self.xd_ticket()})
        self.DeclareVectorOutputPort("lost_grips", 1, self._calc_drops, {self.xd_ticket()})

    # --- geometry ---
    def _tip_pose(self, poses) -> RigidTransform:
        return poses[int(self._cup)].multiply(self._X_CT)

    def _find_stick(self, poses) -> int:
        """The stick whose top face is within capture distance below the cup lip, or -1."""
        X_WT = self._tip_pose(poses)
        p_WT = X_WT.translation()
        down_W = X_WT.rotation().col(2)  # cup axis, out of the lip
        best, best_gap = NOT_HOLDING, math.inf
        for k, index in enumerate(self._sticks):
            X_WS = poses[int(index)]
            R_SW = X_WS.rotation().inverse()
            up_S = R_SW.multiply(np.array([0.0, 0.0, 1.0]))
            axis = int(np.argmax(np.abs(up_S)))
            sign = math.copysign(1.0, up_S[axis])
            normal_W = X_WS.rotation().col(axis) * sign
            if float(normal_W @ down_W) > -math.cos(math.radians(30)):
                continue  # the cup is not facing this stick's top face
            p_ST = X_WS.inverse().multiply(p_WT)
            gap = sign * p_ST[axis] - self._half[axis]
            lateral = [i for i in range(3) if i != axis]
            if not -0.002 <= gap <= self._config.capture_distance:
                continue
            if any(abs(p_ST[i]) > self._half[i] for i in lateral):
                continue
            if gap < best_gap:
                best, best_gap = k, gap
        return best

    def _hold_wrench(self, k: int, X_CS: RigidTransform, poses, velocities,
                     strength: float = 1.0):
        """(force, torque) on stick k, in world, at its origin; `strength` scales the
        stiffness (the vacuum decaying), the damping keeps its ratio."""
        X_WC = poses[int(self._cup)]
        V_WC = velocities[int(self._cup)]
        X_WS = poses[int(self._sticks[k])]
        V_WS = velocities[int(self._sticks[k])]
        X_WS_target = X_WC.multiply(X_CS)
        p_target = X_WS_target.translation()
        w_C, v_C = V_WC.rotational(), V_WC.translational()
        v_target = v_C + np.cross(w_C, p_target - X_WC.translation())
        k_lin = self._config.stiffness * strength
        c_lin = 2 * self._config.damping_ratio * math.sqrt(k_lin * self._mass[k])
        force = k_lin * (p_target - X_WS.translation()) + c_lin * (v_target - V_WS.translational())
        R_err = X_WS_target.rotation().multiply(X_WS.rotation().inverse())
        aa = R_err.ToAngleAxis()
        e_W = aa.axis() * aa.angle()
        R = X_WS.rotation().matrix()
        K_W = R @ np.diag(self._K_rot[k]) @ R.T * strength
        C_W = R @ np.diag(self._C_rot[k]) @ R.T * math.sqrt(strength)
        torque = K_W @ e_W + C_W @ (w_C - V_WS.rotational())
        return force, torque

    # --- events and outputs ---
    def _state_vector(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state).get_value()

    @staticmethod
    def _grasp(x: np.ndarray) -> RigidTransform:
        """The captured X_CS stored in the state vector."""
        return RigidTransform(Quaternion(x[_QUAT] / np.linalg.norm(x[_QUAT])), x[_POS])

    def _update(self, context, discrete_state):
        x = self._state_vector(context)
        k = int(x[_HELD])
        on = self.get_input_port(0).Eval(context)[0] > 0.5
        if k == NOT_HOLDING and not on:
            return  # the common case: nothing to do, the state stays as it is
        x = x.copy()
        poses = self.get_input_port(1).Eval(context)
        if k == NOT_HOLDING:
            k_new = self._find_stick(poses)
            if k_new != NOT_HOLDING:
                X_CS_new = poses[int(self._cup)].inverse().multiply(poses[int(self._sticks[k_new])])
                if self._grasp_sigma > 0:
                    rng = np.random.default_rng([self._seed, int(x[_CAPTURES])])
                    dx, dy = rng.normal(0.0, self._grasp_sigma, 2)
                    X_CS_new = X_CS_new.multiply(RigidTransform([dx, dy, 0.0]))
                x[_CAPTURES] += 1
                x[_HELD] = k_new
                x[_QUAT] = X_CS_new.rotation().ToQuaternion().wxyz()
                x[_POS] = X_CS_new.translation()
        elif not on:
            t = context.get_time()
            if math.isnan(x[_OFF]):
                x[_OFF] = t
            if t - x[_OFF] >= self._config.release_time - 1e-9:
                x[_HELD], x[_OFF] = NOT_HOLDING, math.nan
        elif not math.isnan(x[_OFF]):
            x[_OFF] = math.nan  # switched on again while releasing: the hold is back
        else:
            velocities = self.get_input_port(2).Eval(context)
            force, _ = self._hold_wrench(k, self._grasp(x), poses, velocities)
            if np.linalg.norm(force) > self._config.max_force:
                x[_HELD] = NOT_HOLDING  # the seal breaks: the stick drops
                x[_DROPS] += 1
        discrete_state.set_value(self._state, x)

    def _calc_forces(self, context, output):
        x = self._state_vector(context)
        k = int(x[_HELD])
        if k == NOT_HOLDING:
            output.set_value([])
            return
        poses = self.get_input_port(1).Eval(context)
        velocities = self.get_input_port(2).Eval(context)
        strength = 1.0
        if not math.isnan(x[_OFF]) and self._config.release_time > 0:
            strength = max(0.0, 1.0 - (context.get_time() - x[_OFF]) / self._config.release_time)
        force, torque = self._hold_wrench(k, self._grasp(x), poses, velocities, strength)
        on_stick = ExternallyAppliedSpatialForce()
        on_stick.body_index = self._sticks[k]
        on_stick.p_BoBq_B = np.zeros(3)
        on_stick.F_Bq_W = SpatialForce(tau=torque, f=force)
        # The opposite wrench on the cup, at the same world point.
        X_WC = poses[int(self._cup)]
        on_cup = ExternallyAppliedSpatialForce()
        on_cup.body_index = self._cup
        on_cup.p_BoBq_B = X_WC.inverse().multiply(poses[int(self._sticks[k])].translation())
        on_cup.F_Bq_W = SpatialForce(tau=-torque, f=-force)
        output.set_value([on_stick, on_cup])

    def _calc_sealed(self, context, output: BasicVector):
        output.SetAtIndex(0, float(self._state_vector(context)[_HELD] != NOT_HOLDING))

    def _calc_holding(self, context, output: BasicVector):
        output.SetFromVector([self._state_vector(context)[_HELD]])

    def _calc_drops(self, context, output: BasicVector):
        output.SetFromVector([self._state_vector(context)[_DROPS]])
