"""The 3-D stability analysis judged by physics: seeded structures analysed, then spawned
stage by stage in the station's physics; the verdicts compared, per margin bin.

    python benchmarks/stability_vs_physics.py --out out/svp.json [--structures N]
                                              [--seconds S] [--scale K]

Each structure is a built-in design (harmonic, lab, optimal) with every stick moved by
seeded uniform errors along the axis, across it and in yaw, of a size drawn per structure up
to K times the lab preset's (K = 3: +-15 mm along and across, +-10.5 deg; the preset's own
placements land within ~5 mm and 3.5 deg), so that the margins spread both sides of zero;
or a random leaning tower (3-6 sticks, each offset along and
across from the one below). The analysis (design/stability3d.py, the simulation's friction
0.5 and the corner spheres' 0.5 mm inset, as benchmarks/design.py judges the 2-D one)
predicts whether every stage stands; the physics (sessions/physical_check.simulate_placed,
sticks set down one at a time, `--seconds` after the last) says whether any stick moved more
than 2 mm. Results are written to --out as they come (a stopped run resumes where it
stopped: structures are numbered and seeded), with the confusion matrix per margin bin
printed at the end. The issue's target: >= 99 % agreement outside a stated margin band.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from drake_bridge.design import get_design
from drake_bridge.design.bridge import BridgeDesign, Placement
from drake_bridge.design.stability3d import blocks_of, stage_margin
from drake_bridge.errors import OverlapError
from drake_bridge.outputs import write_text
from drake_bridge.sessions.physical_check import SIM_FRICTION, SIM_INSET_MM, simulate_placed

LAB_ALONG_MM, LAB_ACROSS_MM, LAB_YAW_DEG = 5.0, 5.0, 3.5   # the lab preset's landing errors
BINS_MM = (-math.inf, -2.0, -0.5, 0.0, 0.5, 2.0, math.inf)


def structure(k: int, scale: float) -> BridgeDesign:
    """Structure k: seeded, so a resumed run makes the same ones."""
    rng = np.random.default_rng([k, 20261222])
    if k % 4 == 3:   # a random leaning tower
        n = int(rng.integers(3, 7))
        x = y = 0.0
        placements = []
        for level in range(1, n + 1):
            placements.append(Placement(level, y, 90.0 + rng.uniform(-10, 10), x))
            x += rng.uniform(-8, 8)
            y += rng.uniform(-25, 25)
        return BridgeDesign(f"tower {k}", placements)
    base = get_design(("harmonic", "lab", "optimal")[k % 4])
    size = rng.uniform(0.0, scale)
    a, c, w = (size * v for v in (LAB_ALONG_MM, LAB_ACROSS_MM, LAB_YAW_DEG))
    return BridgeDesign(f"{base.name} {k}", [
        Placement(p.level, p.y_mm + rng.uniform(-a, a), p.yaw_deg + rng.uniform(-w, w),
                  rng.uniform(-c, c)) for p in base.placements])


def judge(design: BridgeDesign, seconds: float) -> dict | None:
    """The analysis' smallest stage margin and the physics' verdict (None: sticks of one
    level overlap, no structure a robot would build)."""
    blocks = blocks_of(design.placements)
    try:
        margin = min(stage_margin(blocks[:i + 1], SIM_FRICTION, tol=1e-3) for i in
                     range(len(blocks))) - SIM_INSET_MM
    except OverlapError:
        return None
    check = simulate_placed(design, seconds=seconds)
    return {"design": design.name, "margin_mm": margin, "predicted": margin >= 0.0,
            "stands": check.stands, "max_motion_mm": check.max_motion_mm}


def confusion(rows: list[dict]) -> list[str]:
    lines = [f"{'margin bin (mm)':>18} {'n':>5} {'agree':>7} {'stands/pred falls':>18} "
             f"{'falls/pred stands':>18}"]
    for lo, hi in zip(BINS_MM, BINS_MM[1:]):
        rs = [r for r in rows if lo <= r["margin_mm"] < hi]
        if not rs:
            continue
        agree = sum(r["predicted"] == r["stands"] for r in rs)
        lines.append(f"{f'[{lo:g}, {hi:g})':>18} {len(rs):5d} {agree / len(rs):7.1%} "
                     f"{sum(r['stands'] and not r['predicted'] for r in rs):18d} "
                     f"{sum(r['predicted'] and not r['stands'] for r in rs):18d}")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="results file (JSON; resumed if there)")
    parser.add_argument("--structures", type=int, default=1000)
    parser.add_argument("--seconds", type=float, default=3.0,
                        help="simulated after the last stick is set down")
    parser.add_argument("--scale", type=float, default=3.0,
                        help="errors up to this many times the lab preset's")
    args = parser.parse_args()
    out = Path(args.out)
    data = json.loads(out.read_text()) if out.is_file() else {"args": vars(args), "rows": {}}
    rows = data["rows"]
    t0, ran = time.perf_counter(), 0
    for k in range(args.structures):
        if str(k) in rows:
            continue
        rows[str(k)] = judge(structure(k, args.scale), args.seconds)
        ran += 1
        write_text(out, json.dumps(data, indent=1))   # written whole: Ctrl-C keeps a valid file
        left = args.structures - len(rows)
        eta = (time.perf_counter() - t0) / ran * left
        print(f"{len(rows)}/{args.structures} structures, ETA {eta / 60:.0f} min", flush=True)
    judged = [r for r in rows.values() if r is not None]
    print(f"{len(judged)} judged ({len(rows) - len(judged)} overlapping, not built)")
    print("\n".join(confusion(judged)))


if __name__ == "__main__":
    main()
