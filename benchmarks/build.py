"""The whole default build: wall time, real-time factor, and where the time goes.

    python benchmarks/build.py [--design lab|harmonic|optimal] [--scenario F]

Runs `drake_bridge.build` on the default scenario (or F) and prints the simulated time,
the wall time, their ratio (the real-time factor, > 1 is faster than real time), and the
wall time spent planning (the BridgePlanner's updates), perceiving (rendering + detection)
and simulating (the rest), and the simulation's speed as a ratio to a baseline run first
in this process (the default scene at rest, whatever F is: it measures the machine).
Targets (lab design, 11 sticks): faster than real time overall and under 2 minutes of
wall time on this 2-core machine; at most 2 s of planning per build.
"""

from __future__ import annotations

import argparse
import time

from drake_bridge.perception.system import PerceptionSystem
from drake_bridge.task.build import build
from drake_bridge.task.planner import BridgePlanner

SPENT = {"planning": 0.0, "perception": 0.0}


def timed(cls, name: str, key: str) -> None:
    original = getattr(cls, name)

    def wrapper(self, *args):
        t = time.perf_counter()
        try:
            return original(self, *args)
        finally:
            SPENT[key] += time.perf_counter() - t
    setattr(cls, name, wrapper)


def scene_at_rest_rtf(scenario, seconds: float = 3.0) -> float:
    """The baseline, run in this process: the default scene (arm + sticks lying on the
    table, nothing commanded), simulated seconds per wall second. The machines here vary
    by 2x from hour to hour; the build's speed relative to this is what carries over."""
    from drake_bridge.station import resting_station
    _, _, simulator = resting_station(scenario)
    simulator.AdvanceTo(0.3)
    t = time.perf_counter()
    simulator.AdvanceTo(0.3 + seconds)
    return seconds / (time.perf_counter() - t)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--design", default="lab")
    parser.add_argument("--scenario", default=None,
                        help="scenario YAML (default: the built-in default scenario)")
    args = parser.parse_args()
    # The calibration and the design are cached per user: warm them outside the timing.
    from drake_bridge.design import get_design
    from drake_bridge.scenario import load_scenario
    from drake_bridge.sessions.calibration import calibration_for
    scenario = load_scenario(args.scenario)
    calibration_for(scenario, kind="full")
    design = get_design(args.design)

    baseline = scene_at_rest_rtf(load_scenario())
    print(f"baseline: the default scene at rest runs at {baseline:.2f}x real time")
    timed(BridgePlanner, "_update", "planning")
    timed(PerceptionSystem, "_perceive", "perception")
    t0 = time.perf_counter()
    report = build(scenario, design)
    wall = time.perf_counter() - t0
    rest = wall - SPENT["planning"] - SPENT["perception"]
    print(f"physics time step {1000 * scenario.physics.time_step:g} ms")
    print(report.outcome_line())
    print(f"simulated {report.sim_time_s:.1f} s in {wall:.1f} s wall: real-time factor "
          f"{report.sim_time_s / wall:.2f}")
    print(f"wall time: planning {SPENT['planning']:.1f} s, perception "
          f"{SPENT['perception']:.1f} s, simulation and the rest {rest:.1f} s "
          f"(simulation alone at {report.sim_time_s / rest:.2f}x real time, "
          f"{report.sim_time_s / rest / baseline:.2f} of the scene at rest)")
    ok = report.sim_time_s / wall > 1.0 and wall < 120.0
    print(f"targets (faster than real time, under 120 s wall): {'met' if ok else 'NOT met'}")
    planned = sum(1 for m in report.moves if m.name.startswith("place_"))
    print(f"planning per build: {SPENT['planning']:.1f} s for {planned} placements "
          f"({SPENT['planning'] / max(planned, 1):.2f} s each); target <= 2 s per build: "
          f"{'met' if SPENT['planning'] <= 2.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
