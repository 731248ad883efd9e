"""Campaign throughput: builds per hour with 1 and 2 workers, on the process pool and on a
local Ray cluster, in one run (this machine's speed drifts hour to hour: compare within a
run), and what one trial costs (its worker's peak memory, its CPU time per build).

    python benchmarks/campaign.py [--trials 4] [--design FILE|lab]

The default design is a 3-stick bridge (a build of ~40 s of simulated time), so the whole
run takes a few minutes; `--design lab` measures full builds (~1 min each per worker).
Ray's overhead is its builds per hour against the pool's at the same worker count.
"""

from __future__ import annotations

import argparse
import io
import statistics
import sys
import tempfile
import time
from pathlib import Path

THREE_STICKS = ("name: three\nplacements:\n  - {level: 1, y_mm: 40}\n  - {level: 1, y_mm: -40}\n"
                "  - {level: 2, y_mm: 0}\n")


def run(backend: str, workers: int, trials: int, design: str, out: Path) -> dict:
    from drake_bridge.task.campaign import run_campaign

    t0 = time.perf_counter()
    data = run_campaign(trials, [design], workers, out / f"{backend}{workers}",
                        stream=io.StringIO(), backend=backend, force=True)
    wall = time.perf_counter() - t0
    trials_ = data["trials"]
    assert len(trials_) == trials and not any(t["failure"].startswith("crash")
                                              for t in trials_), trials_
    return {"backend": backend, "workers": workers, "wall_s": wall,
            "builds_per_hour": 3600 * trials / wall,
            "build_s": statistics.median(t["wall_time_s"] for t in trials_),
            "rss_mb": max(t.get("worker_max_rss_mb", float("nan")) for t in trials_),
            "outcomes": {t["seed"]: (t["stands"], round(t["span_mm"], 6)) for t in trials_}}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=4)
    parser.add_argument("--design", default=None, help="a design name or file (default: 3 sticks)")
    args = parser.parse_args()
    from drake_bridge.task.backends import ray_available

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        design = args.design
        if design is None:
            design = str(out / "three.yaml")
            Path(design).write_text(THREE_STICKS)
        # The calibration and design caches are warmed by a first, unmeasured trial.
        run("pool", 1, 1, design, out / "warm")
        backends = ["pool"] + (["ray"] if ray_available() else [])
        if "ray" not in backends:
            print("campaign: Ray is not installed (pip install 'drake_bridge[ray]'): pool only")
        rows = []
        for workers in (1, 2):
            for backend in backends:
                rows.append(run(backend, workers, args.trials, design, out))
                r = rows[-1]
                print(f"campaign: {backend:4s} {workers} worker(s): {r['builds_per_hour']:6.0f} "
                      f"builds/h ({args.trials} builds in {r['wall_s']:.0f} s; median "
                      f"{r['build_s']:.1f} s per build in its worker; worker peak "
                      f"{r['rss_mb']:.0f} MB)", flush=True)
    by = {(r["backend"], r["workers"]): r for r in rows}
    for workers in (1, 2):
        pool = by[("pool", workers)]
        print(f"campaign: pool scaling {workers} worker(s): "
              f"{pool['builds_per_hour'] / by[('pool', 1)]['builds_per_hour']:.2f}x")
        if ("ray", workers) in by:
            ray = by[("ray", workers)]
            overhead = 1 - ray["builds_per_hour"] / pool["builds_per_hour"]
            same = ray["outcomes"] == pool["outcomes"]
            print(f"campaign: Ray at {workers} worker(s): {100 * overhead:+.1f} % overhead "
                  f"against the pool (target <= 5 % at 2); outcomes per seed "
                  f"{'identical' if same else 'DIFFERENT'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
