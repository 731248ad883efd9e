"""The longest design's profiles against the physics: spawned with placement errors, do they
stand as often as the analysis says?

    python benchmarks/longest.py [--samples N] [--seconds S] [--error-mm E]
                                 [--scenario FILE] [--out DIR]

For the longest buildable design (`design --design longest`) and each other profile with a
buildable design (top counterweights), N perturbed copies (each stick's y moved by a uniform
+-E mm error, overlaps resolved as a robot would place them: robustness.py's samples) are
spawned in the Drake simulation (the default scenario's 3 ms step, or --scenario's) and left
for S seconds (a stick moving more than 2 mm has not stood: sessions/physical_check.py).
Printed per profile: the physics' stand rate, the analysis' prediction for the same
samples (the finished bridge, frictionless, as the design is analysed: rigid sticks, and
the simulated sticks whose corner spheres put every contact 0.5 mm inside the edge; and
with every stage), and the samples where physics and the rigid analysis disagree. Rows are
written to DIR/physical[_SCENARIO].json as they come (a rerun resumes).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from drake_bridge.design.longest import longest_design_cached
from drake_bridge.design.robustness import perturbed_placements, unit_errors
from drake_bridge.design.stability import analyze, build_stands
from drake_bridge.jsonio import dumps
from drake_bridge.outputs import write_text
from drake_bridge.scenario import load_scenario
from drake_bridge.sessions.physical_check import simulate_placed

SIM_INSET_MM = 0.5  # the corner spheres' radius in models/stick.sdf (benchmarks/design.py)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=40)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--error-mm", type=float, default=2.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--scenario", default=None, help="scenario YAML (default: built-in)")
    parser.add_argument("--out", default="benchmarks/results/longest")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)

    result = longest_design_cached(11, 0.0, args.error_mm)
    designs = {"longest (" + result.design.notes["profile"] + ")": result.design}
    for row in result.profiles:
        if row.buildable and row.design is not None and row.profile != \
                result.design.notes["profile"]:
            designs[row.profile] = row.design
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / ("physical.json" if args.scenario is None else
                  f"physical_{Path(args.scenario).stem}.json")
    rows = json.loads(path.read_text())["rows"] if path.is_file() else []
    done = {(r["design"], r["sample"]) for r in rows}
    for name, design in designs.items():
        units = unit_errors(design, args.samples, args.seed)
        for k, u in enumerate(units):
            if (name, k) in done:
                continue
            placed = perturbed_placements(design, args.error_mm * u)
            try:
                margin = analyze(placed, binding=False).margin_mm
                stages = build_stands([placed[: j + 1] for j in range(len(placed))])
            except ValueError:   # a stick that cannot go where it is put
                margin, stages = -float("inf"), False
            t0 = time.perf_counter()
            check = simulate_placed(design, placed, seconds=args.seconds, scenario=scenario)
            rows.append(dict(design=name, sample=k, margin_mm=margin,
                             analysis_final=margin >= 0.0,
                             analysis_inset=margin >= SIM_INSET_MM,
                             analysis_stages=stages, physics=check.stands,
                             max_motion_mm=check.max_motion_mm,
                             wall_s=time.perf_counter() - t0))
            write_text(path, dumps(dict(args=vars(args), rows=rows)))
    print(f"{'design':<34} {'n':>3} {'physics':>8} {'rigid':>6} {'inset':>6} {'stages':>7}  "
          "disagree with rigid (samples)")
    for name in designs:
        mine = [r for r in rows if r["design"] == name]
        n = len(mine)
        phys = sum(r["physics"] for r in mine) / n
        final = sum(r["analysis_final"] for r in mine) / n
        inset = sum(r["analysis_inset"] for r in mine) / n
        stages = sum(r["analysis_stages"] for r in mine) / n
        disagree = [r["sample"] for r in mine if r["physics"] != r["analysis_final"]]
        print(f"{name:<34} {n:3d} {phys:8.0%} {final:6.0%} {inset:6.0%} {stages:7.0%}  "
              f"{', '.join(map(str, disagree)) or '-'}")


if __name__ == "__main__":
    main()
