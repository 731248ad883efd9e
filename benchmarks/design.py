"""The design analysis against the physics, and how fast it is.

    python benchmarks/design.py [--designs N] [--seconds S]

1. Agreement: N randomly perturbed designs (the harmonic, lab and both optimal designs, each
   stick's y moved by a uniform error of a random size up to 12 mm, overlaps resolved as a
   robot would place them) are spawned in the Drake simulation all at once (the finished
   structure: many of them have a stage that falls) and left for S seconds; the
   analysis predicts stand or fall: with the simulation's friction (0.5), for rigid sticks
   (margin >= 0) and for the simulated sticks, whose corner spheres put every contact point
   0.5 mm inside the true edge (margin >= 0.5 mm); and frictionless with that inset, as the
   designs are analysed (the simulator's regularized friction creeps, so friction cannot be
   relied on to hold a stack for ever). Target: >= 95 % agreement.
2. Speed: the analysis of one 11-stick bridge (balance and margin), and of a whole build
   (every stage), against the time of one balance solve of the same bridge in this process.
   Target: one 11-stick bridge in under 50 ms.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from drake_bridge.design.bridge import harmonic_design, lab_design
from drake_bridge.design.optimizer import optimal_design_cached
from drake_bridge.design.robustness import perturbed_placements
from drake_bridge.design.stability import analyze, analyze_build, build_stands
from drake_bridge.sessions.physical_check import (
    SIM_FRICTION,
    SIM_INSET_MM,
    simulate_placed,
)


def timed(fn, repeat=5) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=100)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    optimal = optimal_design_cached(n_sticks=11, friction=0.0, error_mm=2.0)
    bases = [harmonic_design(), lab_design(), optimal.design]
    print("designs: harmonic, lab, optimal "
          f"({optimal.design.notes['topology']}, {optimal.span_mm:.1f} mm)")

    lab = lab_design()
    t_solve = timed(lambda: build_stands([lab.placements]), 20)
    t_bridge = timed(lambda: analyze(lab.placements, binding=False))
    t_build = timed(lambda: analyze_build(lab, binding=False), 3)
    print(f"one balance solve (baseline)   : {t_solve * 1e3:7.2f} ms")
    print(f"one 11-stick bridge, margin    : {t_bridge * 1e3:7.2f} ms "
          f"({t_bridge / t_solve:.0f}x a solve; target < 50 ms)")
    print(f"every stage of the build       : {t_build * 1e3:7.2f} ms "
          f"({t_build / t_solve:.0f}x a solve)")

    rng = np.random.default_rng(args.seed)
    agree = {"rigid": 0, "inset": 0, "frictionless": 0}
    rows = {"stands/stands": 0, "falls/falls": 0, "stands/falls": 0, "falls/stands": 0}
    start = time.perf_counter()
    for i in range(args.designs):
        design = bases[i % len(bases)]
        scale = rng.uniform(0.0, 12.0)
        placed = perturbed_placements(design, rng.uniform(-scale, scale, len(design.placements)))
        margin = analyze(placed, friction=SIM_FRICTION, binding=False).margin_mm
        predicted = margin >= 0.0
        physics = simulate_placed(design, placements=placed, seconds=args.seconds,
                                  order="together").stands
        agree["rigid"] += predicted == physics
        agree["inset"] += (margin >= SIM_INSET_MM) == physics
        # The simulation's friction is regularized (a loaded contact creeps slowly), so a
        # stack that needs friction to stand may not stand for ever: frictionless analysis.
        margin_0 = analyze(placed, friction=0.0, binding=False).margin_mm
        agree["frictionless"] += (margin_0 >= SIM_INSET_MM) == physics
        rows[f"{'stands' if predicted else 'falls'}/{'stands' if physics else 'falls'}"] += 1
        if (i + 1) % 10 == 0:
            print(f"  {i + 1:3d}/{args.designs} designs simulated, agreement so far "
                  f"{agree['rigid'] / (i + 1):.0%} ({time.perf_counter() - start:.0f} s)",
                  flush=True)
    print("rigid analysis/physics: " + ", ".join(f"{k} {v}" for k, v in rows.items()))
    n = args.designs
    print(f"agreement, rigid sticks          : {agree['rigid']}/{n} = {agree['rigid'] / n:.1%}")
    print(f"agreement, simulated sticks' inset: {agree['inset']}/{n} = {agree['inset'] / n:.1%}")
    print(f"agreement, inset, no friction     : {agree['frictionless']}/{n} = "
          f"{agree['frictionless'] / n:.1%}  (the designs' own analysis; target >= 95 %)")


if __name__ == "__main__":
    main()
