"""Whether a planned arm motion keeps clear of the arm itself and of the fixed world.

The kinematics' joint limits admit configurations where the folded arm runs into itself:
near the base the wrist meets the upper arm (docs/case_histories.md). The IK cannot see
that; the planning plant's collision geometry can. A trajectory is checked at a fixed
time step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SELF_CLEARANCE = 0.004    # m between two links of the arm (and its cup)
WORLD_CLEARANCE = 0.0005  # m between the arm and the table, base plate or markers
CHECK_STEP = 0.05         # s between checked samples of a trajectory


def sample_times(trajectory, step: float = CHECK_STEP) -> np.ndarray:
    """The times a trajectory is checked at: its ends and at most `step` apart."""
    t0, t1 = trajectory.start_time(), trajectory.end_time()
    return np.linspace(t0, t1, max(2, int(np.ceil((t1 - t0) / step)) + 1))


@dataclass(frozen=True)
class ArmContact:
    """The closest pair found below its clearance."""

    time: float
    distance: float
    body_a: str
    body_b: str

    def describe(self) -> str:
        how = (f"runs {1000 * -self.distance:.1f} mm into" if self.distance < 0 else
               f"comes within {1000 * self.distance:.1f} mm of")
        return f"the arm's {self.body_a} {how} {self.body_b} at t = {self.time:.2f} s"


class ArmClearance:
    """Distance checks of arm configurations on the planner's own plant (the arm, its cup
    and the static world; no sticks): make_planning_plant's, built from the scenario like
    the simulation."""

    def __init__(self, planning_diagram, plant, models, self_clearance: float = SELF_CLEARANCE,
                 world_clearance: float = WORLD_CLEARANCE):
        """From make_planning_plant's (diagram, plant, _, models)."""
        self._diagram, self._plant = planning_diagram, plant
        self._context = self._diagram.CreateDefaultContext()
        self._plant_context = self._plant.GetMyContextFromRoot(self._context)
        self._arm = models.arm
        arm_bodies = set(self._plant.GetBodyIndices(models.arm)) | \
            set(self._plant.GetBodyIndices(models.cup))
        self._is_arm = lambda body: body.index() in arm_bodies
        self.self_clearance, self.world_clearance = self_clearance, world_clearance

    def violation(self, q, time: float = 0.0) -> ArmContact | None:
        """The closest pair closer than its clearance at configuration q, or None."""
        plant, pc = self._plant, self._plant_context
        plant.SetPositions(pc, self._arm, np.asarray(q, dtype=float))
        query = plant.get_geometry_query_input_port().Eval(pc)
        inspector = query.inspector()
        worst = None
        bound = max(self.self_clearance, self.world_clearance)
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(bound):
            a = plant.GetBodyFromFrameId(inspector.GetFrameId(pair.id_A))
            b = plant.GetBodyFromFrameId(inspector.GetFrameId(pair.id_B))
            own = self._is_arm(a) and self._is_arm(b)
            if pair.distance >= (self.self_clearance if own else self.world_clearance):
                continue
            if not self._is_arm(a):
                a, b = b, a
            if worst is None or pair.distance < worst.distance:
                worst = ArmContact(time, float(pair.distance), a.name(), b.name())
        return worst

    def check(self, trajectory, step: float = CHECK_STEP) -> ArmContact | None:
        """The first sample of a joint trajectory that comes too close, or None."""
        for t in sample_times(trajectory, step):
            found = self.violation(trajectory.value(t).ravel(), float(t))
            if found is not None:
                return found
        return None
