"""Real-time factor of the default scene for each supported contact setting, and the
station against its own MultibodyPlant alone.

    python benchmarks/simulation.py [--seconds S] [--profile]

The default scene (arm + 11 sticks, camera in the diagram) is run twice per setting: with
the sticks lying on the table, and with them stacked into the report's six-level bridge
(compromise offsets), whose stillness is checked from the plant (largest stick motion over
the run < 0.5 mm). The arm alone is the baseline run in the same process; the real-time
factor is simulated seconds per wall second. Target: >= 2x real time with a stack that
stands, for the default setting.

Then, at the default contact setting and 3 ms and 2 ms: the stacked bridge in the full
station (arm controller, suction cup, camera) against the same MultibodyPlant alone in a
diagram with nothing evaluated in Python per step (the arm's PD servos hold a fixed
desired state, the gravity feed-forward at home is a fixed actuation input), run in this
process; the ratio is what the station's own systems cost. Target (issue 14): >= 0.8 at
both steps. `--profile` prints where the station's wall time goes (cProfile of one run).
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


def plant_alone(scenario, seconds: float) -> tuple[float, float]:
    """(real-time factor, largest stick motion in m) of the stacked bridge in the station's
    own plant with nothing but the plant and its scene graph in the diagram."""
    from pydrake.multibody.plant import AddMultibodyPlant
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    from drake_bridge.robot import home_q
    from drake_bridge.station import plant_config
    from drake_bridge.station.world import add_lab

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(plant_config(scenario), builder)
    models = add_lab(plant, scenario)
    plant.Finalize()
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    pc = plant.GetMyMutableContextFromRoot(context)
    place_sticks(plant, pc, models, lab_design().world_targets())
    q = home_q(scenario)
    plant.get_desired_state_input_port(models.arm).FixValue(pc, np.concatenate([q, 0 * q]))
    # The gravity feed-forward the controller computes, frozen at home.
    tau = -plant.CalcGravityGeneralizedForces(pc)
    arm_v = [plant.get_joint(j).velocity_start() for j in plant.GetJointIndices(models.arm)
             if plant.get_joint(j).num_velocities() == 1]
    plant.get_actuation_input_port(models.arm).FixValue(pc, tau[arm_v])
    simulator.AdvanceTo(0.3)
    p0 = stick_positions(plant, pc, models)
    start = time.perf_counter()
    simulator.AdvanceTo(0.3 + seconds)
    wall = time.perf_counter() - start
    motion = float(np.linalg.norm(stick_positions(plant, pc, models) - p0, axis=1).max())
    return seconds / wall, motion


def station_against_plant(base, seconds: float) -> None:
    print(f"{'step':>6s} | {'station RTF':>11s} | {'plant alone RTF':>15s} | {'ratio':>5s} | "
          f"motion station / alone")
    for step in (0.003, 0.002):
        scenario = copy.deepcopy(base)
        scenario.physics.plant.time_step = step
        rtf_station, m_station = run(scenario, seconds, stacked=True)
        rtf_alone, m_alone = plant_alone(scenario, seconds)
        print(f"{step * 1000:4.0f}ms | {rtf_station:10.2f}x | {rtf_alone:14.2f}x | "
              f"{rtf_station / rtf_alone:5.2f} | {m_station * 1000:.3f} / {m_alone * 1000:.3f} mm")
    print("target: the station >= 0.8 of the plant alone at both steps")


def profile_station(base, seconds: float) -> None:
    import cProfile
    import pstats

    profiler = cProfile.Profile()
    _, station, simulator = resting_station(base)
    context = simulator.get_mutable_context()
    plant, models = station.plant, station.models
    place_sticks(plant, plant.GetMyContextFromRoot(context), models,
                 lab_design().world_targets())
    simulator.AdvanceTo(0.3)
    profiler.enable()
    simulator.AdvanceTo(0.3 + seconds)
    profiler.disable()
    stats = pstats.Stats(profiler)
    total = sum(row[2] for row in stats.stats.values())   # tottime of every function
    print(f"profile of {seconds:g} s of the stacked bridge in the station (tottime, s):")
    rows = sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[:12]
    for (path, line, name), (_, calls, tottime, _, _) in rows:
        where = path.split("drake_bridge/")[-1] if "drake_bridge" in path else path
        print(f"  {tottime:6.2f} s {100 * tottime / total:5.1f} %  {calls:7d} calls  "
              f"{name} ({where}:{line})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args()
    base = load_scenario()
    if args.profile:
        profile_station(base, args.seconds)
        return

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
    station_against_plant(base, args.seconds)


if __name__ == "__main__":
    main()
