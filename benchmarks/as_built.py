"""A build's sticks where they ended, spawned without the arm: does the physics' step decide?

    python benchmarks/as_built.py REPORT.json [--steps 0.003,0.002,0.001] [--seconds S]

Every placed stick of a build's report.json is spawned at its `achieved` pose (x, y, z and
yaw, as the simulation left it: across-axis offsets and yaw errors included, which the 2-D
design analysis and sessions/physical_check.py do not model) one at a time in the build
order, each set down on the sticks under it and left 0.3 s, then the structure is left for
S seconds. Printed per time step: the largest move of any stick (from where it had settled)
after each second, and whether it stands as a build's outcome judges it (no stick moving
more than 2 mm in the 3 s settling window, task/outcome.py).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import time
from pathlib import Path

import numpy as np

from drake_bridge.scenario import load_scenario
from drake_bridge.sessions.physical_check import STANDS_MM, spawn_sticks
from drake_bridge.station.placement import stick_positions
from drake_bridge.task.state import PlannerConfig


def as_built(report: dict) -> tuple[list, list[int]]:
    """(world (x, y, z, yaw rad) of each placed stick, its level), in the build order."""
    placed = [p for p in report["placements"] if p.get("achieved")]
    return ([(p["achieved"]["x"], p["achieved"]["y"], p["achieved"]["z"],
              math.radians(p["achieved"]["yaw_deg"])) for p in placed],
            [p["level"] for p in placed])


def spawn_and_watch(targets, levels, time_step: float, seconds: float) -> list[float]:
    """The largest move (mm) of any stick after each whole second."""
    scenario = copy.deepcopy(load_scenario())
    scenario.physics.plant.time_step = time_step
    station, simulator = spawn_sticks(scenario, targets, levels)
    plant, models = station.plant, station.models
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    start = stick_positions(plant, plant_context, models)[:len(targets)].copy()
    t0, moves = context.get_time(), []
    for second in range(1, int(seconds) + 1):
        simulator.AdvanceTo(t0 + second)
        now = stick_positions(plant, plant_context, models)[:len(targets)]
        moves.append(float(1000 * np.linalg.norm(now - start, axis=1).max()))
    return moves


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("report", help="a build's report.json")
    parser.add_argument("--steps", default="0.003,0.002,0.001")
    parser.add_argument("--seconds", type=float, default=5.0)
    args = parser.parse_args()
    report = json.loads(Path(args.report).read_text(encoding="utf-8"))
    targets, levels = as_built(report)
    print(f"{args.report}: {len(targets)} sticks of the {report['design']} design "
          f"(seed {report['seed']}, {report['perception']} perception), as built")
    print("| time step | largest move after " + ", ".join(
        f"{s} s" for s in range(1, int(args.seconds) + 1)) + " (mm) | stands | wall |")
    print("| --- | --- | --- | --- |")
    for step in (float(s) for s in args.steps.split(",")):
        wall = time.perf_counter()
        moves = spawn_and_watch(targets, levels, step, args.seconds)
        window = moves[:int(PlannerConfig().settle_window)]   # the build's outcome window
        stands = "yes" if max(window) <= STANDS_MM else "no"
        print(f"| {1000 * step:g} ms | " + " / ".join(f"{m:.2f}" for m in moves)
              + f" | {stands} | {time.perf_counter() - wall:.0f} s |")


if __name__ == "__main__":
    main()
