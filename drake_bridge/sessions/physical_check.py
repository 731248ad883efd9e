"""Physics as the judge of a design: spawn its sticks at their targets in the Drake
simulation (no robot motion) and see whether they stay there.

Two spawn orders. `built` (default): one stick at a time in the build order, each set
down on the sticks under it where they have settled and left SETTLE_S before the next, as
the arm sets them down (the suction's release lowers a stick onto its supports, it does not
drop it); every stage of the build is judged, as the design requires. `together`: every
stick at once at its nominal height, the finished structure alone: the whole bridge drops
into its contact compliance at once, an impulse no build has, and the towers creep apart
where, set down one at a time, they do not (docs/case_histories.md).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from drake_bridge.design.bridge import STICK_MM, BridgeDesign, Placement
from drake_bridge.errors import UsageError
from drake_bridge.lab import STICK_HEIGHT
from drake_bridge.scenario import Explicit, Scenario, StickPose, load_scenario
from drake_bridge.station import resting_station
from drake_bridge.station.placement import place_stick, place_sticks, stick_positions

STANDS_MM = 2.0  # a stick that moves more than this has not stood
# The simulated sticks as the analysis sees them: their friction (models/stick.sdf and
# models/lab_table.sdf) and how far inside a stick's edges its corner spheres put every
# contact point (their radius in models/stick.sdf).
SIM_FRICTION = 0.5
SIM_INSET_MM = 0.5
SETTLE_S = 0.3   # s each stick rests before the next (the build's settling after a release)
ORDERS = ("built", "together")


@dataclass
class PhysicalCheck:
    stands: bool
    max_motion_mm: float   # largest stick displacement from where it was spawned
    sim_time_s: float


def targets_of(design: BridgeDesign, placements: list[Placement] | None = None):
    """World targets of the design's sticks, or of perturbed placements of it."""
    if placements is None:
        return design.world_targets()
    return BridgeDesign(design.name, placements, design.centre_xy).world_targets()


def _supports(targets, levels: list[int], k: int) -> list[int]:
    """The sticks placed before stick k on the level under it that it overlaps along the
    bridge (world y)."""
    return [i for i in range(k) if levels[i] == levels[k] - 1
            and 1000 * abs(targets[i][1] - targets[k][1]) < STICK_MM]


def simulate_placed(design: BridgeDesign, *, placements: list[Placement] | None = None,
                    seconds: float = 5.0, scenario: Scenario | None = None,
                    order: str = "built") -> PhysicalCheck:
    """Spawn the sticks at the design's targets (or at `placements`) in `order` (see the
    module), simulate `seconds` more, measure how far each moved from its target."""
    if order not in ORDERS:
        raise UsageError(f"spawn order {order!r}; allowed: {', '.join(ORDERS)}")
    placements = list(design.placements if placements is None else placements)
    targets = targets_of(design, placements)
    spawned = np.array([t[:3] for t in targets])
    station, simulator = spawn_sticks(scenario or load_scenario(), targets,
                                      [p.level for p in placements], order=order)
    plant, models = station.plant, station.models
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    simulator.AdvanceTo(context.get_time() + seconds)
    motion = np.linalg.norm(stick_positions(plant, plant_context, models) - spawned, axis=1)
    return PhysicalCheck(bool(motion.max() * 1000 < STANDS_MM), float(motion.max() * 1000),
                         seconds)


def spawn_sticks(scenario: Scenario, targets, levels: list[int], *, order: str = "built"):
    """A resting station (arm home, suction off) of the scenario with one stick at each
    world target (x, y, z, yaw rad) of the given levels, spawned in `order` (see the
    module): (station, simulator), the simulator's clock after the spawn."""
    scenario = copy.deepcopy(scenario)
    # The station needs one stick per target; their table poses are overwritten at once.
    scenario.sticks = Explicit(poses=[StickPose(0.03 + 0.03 * (i % 6), -0.22 + 0.08 * (i // 6),
                                                0.0) for i in range(len(targets))])
    _, station, simulator = resting_station(scenario)
    context = simulator.get_mutable_context()
    plant, models = station.plant, station.models
    plant_context = plant.GetMyContextFromRoot(context)
    if order == "together":
        place_sticks(plant, plant_context, models, targets)
        return station, simulator
    for k, (x, y, z, yaw) in enumerate(targets):
        under = _supports(targets, levels, k)
        if under:   # onto where its supports have settled, not dropped from nominal
            now = stick_positions(plant, plant_context, models)
            z = max(now[i][2] for i in under) + STICK_HEIGHT
        place_stick(plant, plant_context, models, k, (x, y, z, yaw))
        simulator.AdvanceTo(context.get_time() + SETTLE_S)
    return station, simulator
