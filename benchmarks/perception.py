"""Perception accuracy and speed: (lab | robust) assembly x (lab | full) calibration.

    python benchmarks/perception.py [--layouts N] [--sticks K]

Renders N random layouts of K sticks (the reachable region, sticks as close as 5 mm
apart, any yaw) through the default camera (tilt + barrel distortion + noise), and scores
each combination against the simulator's truth: p50 / p95 / max position error (mm) and
yaw error (deg; the lab's arcsin gives no direction, so its yaw is scored on the axis,
modulo 180 deg - its best case), missed and false sticks per true stick, and detection
time per frame (rendering excluded). The lab baseline is printed beside the robust path
as ratios.
Targets (robust + full calibration): p95 position <= 1.0 mm, p95 yaw <= 1.0 deg, no missed
or false stick; >= 200 frames/s on a 640 x 480 image.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from drake_bridge.layout import stick_poses
from drake_bridge.perception.detection import detect_sticks
from drake_bridge.perception.evaluation import percentiles, score
from drake_bridge.scenario import Random, load_scenario
from drake_bridge.sessions.calibration import calibration_for
from drake_bridge.station import resting_station
from drake_bridge.station.placement import place_sticks
from drake_bridge.visualization import rgb_array

COMBOS = [("lab", "lab"), ("lab", "full"), ("robust", "lab"), ("robust", "full")]


def layouts(scenario, n: int, sticks: int):
    base = Random(count=sticks, min_gap=0.005, keep_out=[])
    for seed in range(n):
        s = dataclasses.replace(scenario, sticks=dataclasses.replace(base, seed=1000 + seed))
        yield [(p.x, p.y, p.yaw_deg) for p in stick_poses(s)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--layouts", type=int, default=100)
    parser.add_argument("--sticks", type=int, default=12)
    args = parser.parse_args()

    scenario = load_scenario()
    scenario = dataclasses.replace(scenario, sticks=Random(count=args.sticks, keep_out=[]))
    calibrations = {k: calibration_for(scenario, kind=k).camera for k in ("lab", "full")}
    # One station; each layout is set in the plant (sticks at rest on the table) and
    # rendered, a new noise draw per frame.
    diagram, station, simulator = resting_station(scenario)
    context = simulator.get_mutable_context()
    plant_context = station.plant.GetMyMutableContextFromRoot(context)
    frames = []
    t0 = time.perf_counter()
    for k, truth in enumerate(layouts(scenario, args.layouts, args.sticks)):
        place_sticks(station.plant, plant_context, station.models,
                     [(x, y, 0.0125, math.radians(yaw)) for x, y, yaw in truth])
        context.SetTime(0.1 * (k + 1))
        frames.append((rgb_array(diagram.GetOutputPort("rgb_image").Eval(context)), truth))
    render_s = time.perf_counter() - t0
    print(f"{len(frames)} layouts of {args.sticks} sticks rendered in {render_s:.1f} s "
          f"({1000 * render_s / len(frames):.0f} ms/frame incl. layout sampling)")

    rows = {}
    for method, calib in COMBOS:
        pos, yaw, missed, false, times = [], [], 0, 0, []
        for rgb, truth in frames:
            t = time.perf_counter()
            detected = detect_sticks(rgb, calibrations[calib], method)
            times.append(time.perf_counter() - t)
            s = score(detected, truth, full_turn=(method == "robust"))
            pos += s.position_mm
            yaw += s.yaw_deg
            missed += len(s.missed)
            false += len(s.false)
        n_true = len(frames) * args.sticks
        rows[(method, calib)] = dict(pos=percentiles(pos), yaw=percentiles(yaw),
                                     missed=missed / n_true, false=false / n_true,
                                     ms=1000 * float(np.median(times)))

    print(f"\n{'method':8s} {'calib':6s} | {'position mm p50/p95/max':>24s} | "
          f"{'yaw deg p50/p95/max':>22s} | {'missed':>7s} {'false':>7s} | {'ms/frame':>8s} "
          f"{'frames/s':>8s}")
    for (method, calib), r in rows.items():
        print(f"{method:8s} {calib:6s} | {r['pos'][0]:6.2f} {r['pos'][1]:7.2f} {r['pos'][2]:8.2f} |"
              f" {r['yaw'][0]:6.2f} {r['yaw'][1]:6.2f} {r['yaw'][2]:7.2f} | "
              f"{100 * r['missed']:6.1f}% {100 * r['false']:6.1f}% | {r['ms']:8.2f} "
              f"{1000 / r['ms']:8.0f}")
    best, base = rows[("robust", "full")], rows[("lab", "lab")]
    print(f"\nrobust + full vs the lab (lab + lab): p95 position {base['pos'][1] / best['pos'][1]:.1f}x "
          f"smaller, p95 yaw {base['yaw'][1] / best['yaw'][1]:.1f}x smaller, missed "
          f"{100 * base['missed']:.1f}% -> {100 * best['missed']:.1f}%")
    ok = (best["pos"][1] <= 1.0 and best["yaw"][1] <= 1.0 and best["missed"] == 0
          and best["false"] == 0 and 1000 / best["ms"] >= 200)
    print(f"targets (p95 <= 1.0 mm, <= 1.0 deg, none missed or false, >= 200 frames/s): "
          f"{'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()
