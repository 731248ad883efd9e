"""The event lists of a fixed set of builds, to show a refactor changed no decision.

    python benchmarks/event_lists.py --out FILE.json [--only NAME ...] [--workers N]

Runs each build below and writes, per build, its outcome line (without the wall time) and
its report's events as (time, kind, placement, detail). Run it on two commits and compare
the files: equal files mean the planner decided the same things at the same times.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

# (name, design, seed, perception, calibration, disturbance preset)
BUILDS = (
    ("default", "lab", None, "robust", "full", "none"),
    ("lab robust+full seed 3", "lab", 3, "robust", "full", "none"),
    ("optimal robust+full seed 3", "optimal", 3, "robust", "full", "none"),
    ("lab lab+lab seed 3", "lab", 3, "lab", "lab", "none"),
    ("optimal lab+lab seed 3", "optimal", 3, "lab", "lab", "none"),
    ("optimal robust+full seed 9191 lab preset", "optimal", 9191, "robust", "full", "lab"),
)


def run(spec) -> tuple[str, dict]:
    name, design, seed, method, calibration, preset = spec
    from drake_bridge.scenario import Disturbances, load_scenario
    from drake_bridge.task.build import BuildOptions, build

    scenario = load_scenario()
    if preset != "none":
        scenario = dataclasses.replace(scenario, disturbances=Disturbances(preset=preset))
    report = build(scenario, design, seed,
                   options=BuildOptions(method=method, calibration=calibration))
    events = [[round(e["time"], 6), e["kind"], e.get("placement"), e["detail"]]
              for e in report.events]
    return name, {"outcome": report.outcome_line().split(" simulated in")[0],
                  "events": events}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--only", action="append", default=None)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    specs = [b for b in BUILDS if args.only is None or b[0] in args.only]
    results = {}
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for name, result in pool.map(run, specs):
            results[name] = result
            print(f"{name}: {result['outcome']}, {len(result['events'])} events", flush=True)
    Path(args.out).write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
