"""Real-time factor of the default scene for each supported contact setting.

    python benchmarks/simulation.py [--seconds S]

The default scene (arm + 11 sticks, camera in the diagram) is run twice per setting: with
the sticks lying on the table, and with them stacked into the report's six-level bridge
(compromise offsets), whose stillness is checked from the plant (largest stick motion over
the run < 0.5 mm). The arm alone is the baseline run in the same process; the real-time
factor is simulated seconds per wall second. Target: >= 2x real time with a stack that
stands, for the default setting.
"""

from __future__ import annotations

import argparse
import copy
import time

import numpy as np

from drake_bridge.design.bridge import lab_design
from drake_bridge.scenario import Explicit, load_scenario
from drake_bridge.station import resting_station
from drake_bridge.station.placement import place_sticks, stick_positions

SETTINGS = [  # (contact, discrete approximation, time step)
    ("corner_spheres", "lagged", 0.003),
    ("corner_spheres", "lagged", 0.002),
    ("corner_spheres", "lagged", 0.001),
    ("corner_spheres", "sap", 0.003),
    ("hydroelastic", "lagged", 0.003),
    ("hydroelastic", "lagged", 0.002),
]


def run(scenario, seconds: float, stacked: bool) -> tuple[float, float]:
    """(real-time factor, largest stick motion in m) over `seconds` after a 0.3 s settle."""
    _, station, simulator = resting_station(scenario)
    context = simulator.get_mutable_context()
    plant, models = station.plant, station.models
    pc = plant.GetMyContextFromRoot(context)
    if stacked:
        place_sticks(plant, pc, models, lab_design().world_targets())
    simulator.AdvanceTo(0.3)
    p0 = stick_positions(plant, pc, models) if models.sticks else np.zeros((0, 3))
    start = time.perf_counter()
    simulator.AdvanceTo(0.3 + seconds)
    wall = time.perf_counter() - start
    p1 = stick_positions(plant, pc, models) if models.sticks else np.zeros((0, 3))
    motion = float(np.linalg.norm(p1 - p0, axis=1).max()) if len(p0) else 0.0
    return seconds / wall, motion


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    base = load_scenario()

    arm_alone = copy.deepcopy(base)
    arm_alone.sticks = Explicit(poses=[])
    rtf_arm, _ = run(arm_alone, args.seconds, stacked=False)
    print(f"baseline: arm alone (no sticks), default setting: {rtf_arm:5.1f}x real time")
    print(f"{'contact':15s} {'approx':7s} {'step':>6s} | {'flat RTF':>8s} | "
          f"{'bridge RTF':>10s} {'vs arm':>7s} {'motion':>9s} {'stands':>6s}")
    for contact, approx, step in SETTINGS:
        scenario = copy.deepcopy(base)
        scenario.physics.contact = contact
        scenario.physics.plant.discrete_contact_approximation = approx
        scenario.physics.plant.time_step = step
        rtf_flat, _ = run(scenario, args.seconds, stacked=False)
        rtf_bridge, motion = run(scenario, args.seconds, stacked=True)
        stands = motion < 0.0005
        default = (contact, approx, step) == (base.physics.contact,
                                              base.physics.plant.discrete_contact_approximation,
                                              base.physics.time_step)
        print(f"{contact:15s} {approx:7s} {step * 1000:4.0f}ms | {rtf_flat:7.2f}x | "
              f"{rtf_bridge:9.2f}x {rtf_bridge / rtf_arm:6.2f} {motion * 1000:7.3f}mm "
              f"{'yes' if stands else 'NO':>6s}" + ("   <- default" if default else ""))
    print("target: default setting >= 2x real time with the bridge standing")


if __name__ == "__main__":
    main()
