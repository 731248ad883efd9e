"""The physics' time step against the optimal bridge: does the judge's step decide?

    python benchmarks/time_step.py [--seeds N] [--seconds S] [--steps 0.003,0.002,0.001]
                                   [--approximations lagged,sap,similar]
                                   [--order together|built]

The optimal design (2.2 mm margin) is spawned in the Drake simulation without the arm, each
stick's y and yaw off by uniform errors of +-0.5 mm and +-0.5 deg (what a build achieves),
and left for S seconds; a bridge stands when no stick moves more than 2 mm. The same N
perturbations at each time step. --order: every stick spawned at once (`together`, the
default here, as this table was first measured) or one at a time in the build order
(`built`, sessions/physical_check.py). (What each step costs: benchmarks/simulation.py.)
"""

from __future__ import annotations

import argparse
import copy
import itertools

import numpy as np

from drake_bridge.design import get_design
from drake_bridge.design.bridge import Placement
from drake_bridge.scenario import load_scenario
from drake_bridge.sessions.physical_check import ORDERS, simulate_placed

Y_ERROR_MM = 0.5
YAW_ERROR_DEG = 0.5


def perturbed(design, rng) -> list[Placement]:
    return [Placement(p.level, p.y_mm + rng.uniform(-Y_ERROR_MM, Y_ERROR_MM),
                      p.yaw_deg + rng.uniform(-YAW_ERROR_DEG, YAW_ERROR_DEG))
            for p in design.placements]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=18)
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--steps", default="0.003,0.002,0.001")
    parser.add_argument("--approximations", default="lagged",
                        help="discrete contact approximations, comma-separated")
    parser.add_argument("--order", choices=ORDERS, default="together")
    args = parser.parse_args()
    design = get_design("optimal")
    steps = [float(s) for s in args.steps.split(",")]
    print(f"optimal design, spawned {args.order}, {args.seeds} perturbations "
          f"(y +-{Y_ERROR_MM} mm, yaw +-{YAW_ERROR_DEG} deg), {args.seconds:g} s each")
    print("| approximation | time step | stand | largest move of those standing |")
    print("| --- | --- | --- | --- |")
    for approximation, step in itertools.product(args.approximations.split(","), steps):
        scenario = copy.deepcopy(load_scenario())
        scenario.physics.plant.time_step = step
        scenario.physics.plant.discrete_contact_approximation = approximation
        rng = np.random.default_rng(0)
        checks = [simulate_placed(design, placements=perturbed(design, rng),
                                  seconds=args.seconds, scenario=scenario, order=args.order)
                  for _ in range(args.seeds)]
        standing = [c.max_motion_mm for c in checks if c.stands]
        fallen = [k for k, c in enumerate(checks) if not c.stands]
        print(f"| {approximation} | {1000 * step:g} ms | {len(standing)} / {len(checks)}"
              + (f" (falls: {fallen})" if fallen else "")
              + f" | {max(standing, default=float('nan')):.2f} mm |",
              flush=True)


if __name__ == "__main__":
    main()
