"""BridgePlanner: the lab's task as a state machine inside the diagram.

  observe  the arm is at home, out of the camera's view; on the first camera frame taken
           after it got there: measure where the last stick landed, re-solve the next
           placement on the measured build (receding.py), choose the nearest detected
           stick the arm can reach and turn as the rotation rule allows, and plan its
           pick-rotate-place (top-down, or the diagonal slide-in where a straight descent
           would pass too close to what is built) followed by the way back home; every
           motion is checked against the arm running into itself (arm_clearance.py).
           When no stick places as it lies, one is first turned where it lies. Towers
           seen to have lost sticks since the last frame are rebuilt once: the fallen
           ones are placed again around the sticks still standing; a second fall stops.
  execute  follow that trajectory; switch the suction on its schedule; check the grip
           after the pick (nothing held: an empty pick, retried once, then the stick is
           skipped; sealed off centre: let go, the same) and during the carry (lost: a
           dropped stick, looked for where it fell, even on the bridge's site, where it
           must not stay). A placed stick is measured near where it was released; gone
           from there, it fell off and the placement is tried again once.
  settle   after the last release (or when the build stops): hold home for the settling
           window the outcome is measured over.
  done     nothing more to do.

Every fault is an event in the state (time, kind, detail); none raises.

The BridgePlanner is the LeafSystem: its ports, its declared state (state.py's TaskState)
and the dispatch on its Phase. What it decides is in pure policies that take the shared
PlanningContext (context.py), the state and what the sensors report, and return the new
state: measure.py (where the last stick landed), choose.py (the next stick and its plan),
grip.py (the grip through a cycle).
"""

from __future__ import annotations

import dataclasses

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_bridge.design.bridge import BridgeDesign
from drake_bridge.motion.placement import PlacementPlanner
from drake_bridge.perception.system import Detections
from drake_bridge.scenario import Scenario
from drake_bridge.station.arm_controller import hold_trajectory
from drake_bridge.task.choose import observe_and_plan
from drake_bridge.task.context import PlanningContext
from drake_bridge.task.grip import watch_grip
from drake_bridge.task.state import Phase, PlannerConfig, TaskState


class BridgePlanner(LeafSystem):
    """The task planner (see the module docstring).

    Input ports:
      detections: Detections from the PerceptionSystem.
      arm_state: [q, v] of the arm (12).
      sealed: 1 while the suction cup holds something (its vacuum sensor) (1).
    Output ports:
      trajectory: the joint trajectory command (abstract PiecewisePolynomial).
      suction_on: 1 while the vacuum is commanded on (1).
      perceive: 1 while the planner is looking (observe phase), for the perception's
        `enabled` input: frames are rendered only then (1).
      settle_start: when the settling window opened (s; NaN before) (1).
      status: the TaskState (abstract): phase, events, placements, settling window.
    State (abstract): the TaskState, advanced by periodic unrestricted updates.
    """

    def __init__(self, scenario: Scenario, design: BridgeDesign, camera_centre=None,
                 config: PlannerConfig | None = None, progress=None,
                 placements: PlacementPlanner | None = None):
        super().__init__()
        self.context = PlanningContext(scenario, design, camera_centre, config, progress,
                                       placements)
        cfg = self.context.cfg
        self.DeclareAbstractInputPort("detections", AbstractValue.Make(Detections()))
        self.DeclareVectorInputPort("arm_state", 12)
        self.DeclareVectorInputPort("sealed", 1)
        initial = TaskState(Phase.OBSERVE, hold_trajectory(self.context.q_home),
                            ready_time=cfg.settle_before_observe)
        self._state = self.DeclareAbstractState(AbstractValue.Make(initial))
        self.DeclarePeriodicUnrestrictedUpdateEvent(cfg.update_period, 0.0, self._update)
        self.DeclareAbstractOutputPort(
            "trajectory", lambda: AbstractValue.Make(hold_trajectory(self.context.q_home)),
            self._calc_trajectory, {self.abstract_state_ticket(self._state)})
        self.DeclareVectorOutputPort(
            "suction_on", 1, self._calc_suction,
            {self.abstract_state_ticket(self._state), self.time_ticket()})
        self.DeclareVectorOutputPort(
            "perceive", 1, lambda context, out: out.SetAtIndex(
                0, 1.0 if self._task(context).phase is Phase.OBSERVE else 0.0),
            {self.abstract_state_ticket(self._state)})
        self.DeclareVectorOutputPort(
            "settle_start", 1, lambda context, out: out.SetAtIndex(
                0, self._task(context).settle_start),
            {self.abstract_state_ticket(self._state)})
        self.DeclareStateOutputPort("status", self._state)

    # ---- outputs ----

    def _task(self, context) -> TaskState:
        return context.get_abstract_state(self._state).get_value()

    def _calc_trajectory(self, context, output) -> None:
        output.set_value(self._task(context).trajectory)

    def _calc_suction(self, context, output: BasicVector) -> None:
        t, on = context.get_time(), False
        for when, value in self._task(context).suction:
            if when <= t + 1e-9:
                on = value
        output.SetAtIndex(0, 1.0 if on else 0.0)

    # ---- the dispatch ----

    def _update(self, context, state) -> None:
        s = self._task(context)
        t = context.get_time()
        if s.phase is Phase.OBSERVE:
            detections: Detections = self.GetInputPort("detections").Eval(context)
            if t + 1e-9 < s.ready_time or not detections.time >= s.ready_time - 1e-9:
                return
            q = self.GetInputPort("arm_state").Eval(context)[:6]
            s = observe_and_plan(self.context, s, detections, q, t)
        elif s.phase is Phase.EXECUTE:
            sealed = self.GetInputPort("sealed").Eval(context)[0] > 0.5
            q = self.GetInputPort("arm_state").Eval(context)[:6]
            s = watch_grip(self.context, s, sealed, q, t)
        elif s.phase is Phase.SETTLE and t >= s.done_time - 1e-9:
            s = dataclasses.replace(s, phase=Phase.DONE)
            self.context.say(f"done at t = {t:.1f} s: {s.stop_reason}")
        else:
            return
        state.get_mutable_abstract_state(self._state).set_value(s)
