"""Physics as the judge of a design: spawn its sticks at their targets in the Drake
simulation (no robot motion) and see whether they stay there."""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from drake_bridge.design.bridge import BridgeDesign, Placement
from drake_bridge.scenario import Explicit, Scenario, StickPose, load_scenario
from drake_bridge.station import resting_station
from drake_bridge.station.placement import place_sticks, stick_positions

STANDS_MM = 2.0  # a stick that moves more than this has not stood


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


def simulate_placed(design: BridgeDesign, placements: list[Placement] | None = None,
                    seconds: float = 5.0, scenario: Scenario | None = None) -> PhysicalCheck:
    """Spawn the sticks at the design's targets (or at `placements`), simulate, measure."""
    targets = targets_of(design, placements)
    scenario = copy.deepcopy(scenario or load_scenario())
    # The station needs one stick per target; their table poses are overwritten at once.
    scenario.sticks = Explicit(poses=[StickPose(0.03 + 0.03 * (i % 6), -0.22 + 0.08 * (i // 6),
                                                0.0) for i in range(len(targets))])
    _, station, simulator = resting_station(scenario)
    context = simulator.get_mutable_context()
    plant, models = station.plant, station.models
    plant_context = plant.GetMyContextFromRoot(context)
    place_sticks(plant, plant_context, models, targets)
    spawned = np.array([t[:3] for t in targets])
    simulator.AdvanceTo(seconds)
    motion = np.linalg.norm(stick_positions(plant, plant_context, models) - spawned, axis=1)
    return PhysicalCheck(bool(motion.max() * 1000 < STANDS_MM), float(motion.max() * 1000),
                         seconds)
