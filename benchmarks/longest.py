"""The longest design's profiles against the physics: spawned with placement errors, do they
stand as often as the analysis says?

    python benchmarks/longest.py [--samples N] [--seconds S] [--error-mm E]
                                 [--scenario FILE] [--order built|together] [--out DIR]

For the longest buildable design (`design --design longest`) and each other profile with a
buildable design (top counterweights), N perturbed copies (each stick's y moved by a uniform
+-E mm error, overlaps resolved as a robot would place them: robustness.py's samples) are
spawned in the Drake simulation (the default scenario's 3 ms step, or --scenario's), one
stick at a time in the build order (or all together), and left for S seconds (a stick
moving more than 2 mm has not stood: sessions/physical_check.py).
Printed per profile: the physics' stand rate and the analysis' predictions for the same
samples: as the design is analysed (rigid sticks, frictionless, every stage: what its
P(stand) counts), the finished bridge alone (rigid; and with the simulated sticks' corner
spheres, which put every contact 0.5 mm inside the edge), and the simulated sticks as they
are (every stage, the 0.5 mm inset and their friction 0.5); and the samples where physics
and the design's own analysis disagree. Rows are written to
DIR/physical[_SCENARIO][_together].json as they come (a rerun with the same options
resumes).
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
from drake_bridge.sessions.physical_check import (
    ORDERS,
    SIM_FRICTION,
    SIM_INSET_MM,
    simulate_placed,
)


def _predictions(placed) -> dict:
    """The analysis' verdicts on one perturbed design (see the module)."""
    try:
        margin = analyze(placed, binding=False).margin_mm
        every = [placed[: j + 1] for j in range(len(placed))]
        stages = build_stands(every)
        simulated = build_stands(every, SIM_FRICTION, SIM_INSET_MM)
    except ValueError:   # a stick that cannot go where it is put
        margin, stages, simulated = -float("inf"), False, False
    return dict(margin_mm=margin, analysis_final=margin >= 0.0,
                analysis_inset=margin >= SIM_INSET_MM, analysis_stages=stages,
                analysis_simulated=simulated)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=40)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--error-mm", type=float, default=2.0)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--scenario", default=None, help="scenario YAML (default: built-in)")
    parser.add_argument("--order", choices=ORDERS, default="built",
                        help="spawn the sticks one at a time in the build order, or together")
    parser.add_argument("--out", default="benchmarks/results/longest")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)

    result = longest_design_cached(n_sticks=11, friction=0.0, error_mm=args.error_mm)
    designs = {"longest (" + result.design.notes["profile"] + ")": result.design}
    for row in result.profiles:
        if row.buildable and row.design is not None and row.profile != \
                result.design.notes["profile"]:
            designs[row.profile] = row.design
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / ("physical" + ("" if args.scenario is None else f"_{Path(args.scenario).stem}")
                  + ("" if args.order == "built" else "_together") + ".json")
    old = json.loads(path.read_text()) if path.is_file() else {}
    same = {k: v for k, v in old.get("args", {}).items() if k != "out"} == \
        {k: v for k, v in vars(args).items() if k != "out"}
    rows = old["rows"] if same else []
    done = {(r["design"], r["sample"]): r for r in rows}
    for name, design in designs.items():
        units = unit_errors(design, args.samples, args.seed)
        for k, u in enumerate(units):
            placed = perturbed_placements(design, args.error_mm * u)
            row = done.get((name, k))
            if row is None:
                t0 = time.perf_counter()
                check = simulate_placed(design, placements=placed, seconds=args.seconds,
                                        scenario=scenario, order=args.order)
                row = dict(design=name, sample=k, physics=check.stands,
                           max_motion_mm=check.max_motion_mm,
                           wall_s=time.perf_counter() - t0)
                rows.append(row)
            row.update(_predictions(placed))   # milliseconds: recomputed on a resume
            write_text(path, dumps(dict(args=vars(args), rows=rows)))
    print(f"spawned {args.order}, +-{args.error_mm:g} mm, {args.seconds:g} s, "
          f"step {scenario.physics.time_step * 1000:g} ms")
    print(f"{'design':<34} {'n':>3} {'physics':>8} {'design':>7} {'final':>6} {'inset':>6} "
          f"{'sim':>6}  physics against the design's analysis (samples)")
    for name in designs:
        mine = [r for r in rows if r["design"] == name]
        n = len(mine)
        phys = sum(r["physics"] for r in mine) / n
        final = sum(r["analysis_final"] for r in mine) / n
        inset = sum(r["analysis_inset"] for r in mine) / n
        stages = sum(r["analysis_stages"] for r in mine) / n
        simulated = sum(r["analysis_simulated"] for r in mine) / n
        fell = [r["sample"] for r in mine if r["analysis_stages"] and not r["physics"]]
        stood = [r["sample"] for r in mine if r["physics"] and not r["analysis_stages"]]
        print(f"{name:<34} {n:3d} {phys:8.0%} {stages:7.0%} {final:6.0%} {inset:6.0%} "
              f"{simulated:6.0%}  fell: {', '.join(map(str, fell)) or '-'}; "
              f"stood: {', '.join(map(str, stood)) or '-'}")


if __name__ == "__main__":
    main()
