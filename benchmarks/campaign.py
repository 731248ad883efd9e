"""Campaign throughput: builds per hour with 1 and 2 workers, on the process pool and on
Ray, in one run (this machine's speed drifts hour to hour: compare within a run), and what
one trial costs (its worker's peak memory, its CPU time per build).

    python benchmarks/campaign.py [--trials 8] [--design FILE|lab]

Ray is measured twice: `ray` starts a local cluster of `workers` CPUs inside the campaign
(as `--backend ray` without `--address` does; its start is in the wall time), `ray-up`
joins a cluster that is already running (as `--address` does: the cluster, one node of
`workers` CPUs started by ray.cluster_utils as `ray start --head` would, is started before
the clock and its start printed apart). Ray's overhead is its builds per hour against the
pool's at the same worker count. The default design is a 3-stick bridge (a build of ~40 s
of simulated time, ~15 s in its worker), so the run takes about ten minutes; `--design lab`
measures full builds (~1 min each per worker).
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

THREE_STICKS = ("name: three\nplacements:\n  - {level: 1, y_mm: 40}\n  - {level: 1, y_mm: -40}\n"
                "  - {level: 2, y_mm: 0}\n")


def run(backend: str, workers: int, trials: int, design: str, out: Path) -> dict:
    from drake_bridge.task.campaign import run_campaign

    cluster, start_s = None, 0.0
    if backend == "ray-up":
        os.environ["RAY_worker_niceness"] = "0"   # as the README's `ray start` line says
        from ray.cluster_utils import Cluster
        t0 = time.perf_counter()
        cluster = Cluster(initialize_head=True,
                          head_node_args={"num_cpus": workers, "include_dashboard": False})
        start_s = time.perf_counter() - t0
    try:
        t0 = time.perf_counter()
        data = run_campaign(trials, [design], workers=workers, out_dir=out / f"{backend}{workers}",
                            stream=io.StringIO(), backend="pool" if backend == "pool" else "ray",
                            address=cluster.address if cluster else None, force=True)
        wall = time.perf_counter() - t0
    finally:
        if cluster is not None:
            cluster.shutdown()
    trials_ = data["trials"]
    assert len(trials_) == trials and not any(t["failure"].startswith("crash")
                                              for t in trials_), trials_
    return {"backend": backend, "workers": workers, "wall_s": wall, "start_s": start_s,
            "builds_per_hour": 3600 * trials / wall,
            "build_s": statistics.median(t["wall_time_s"] for t in trials_),
            "rss_mb": max(t.get("worker_max_rss_mb", float("nan")) for t in trials_),
            "outcomes": {t["seed"]: (t["stands"], round(t["span_mm"], 6)) for t in trials_}}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=8)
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
        backends = ["pool"] + (["ray", "ray-up"] if ray_available() else [])
        if "ray" not in backends:
            print("campaign: Ray is not installed (pip install 'drake_bridge[ray]'): pool only")
        rows = []
        for workers in (1, 2):
            for backend in backends:
                rows.append(run(backend, workers, args.trials, design, out))
                r = rows[-1]
                started = f"; its cluster started in {r['start_s']:.1f} s before the clock" \
                    if backend == "ray-up" else ""
                print(f"campaign: {backend:6s} {workers} worker(s): {r['builds_per_hour']:6.0f} "
                      f"builds/h ({args.trials} builds in {r['wall_s']:.0f} s; median "
                      f"{r['build_s']:.1f} s per build in its worker; worker peak "
                      f"{r['rss_mb']:.0f} MB{started})", flush=True)
    by = {(r["backend"], r["workers"]): r for r in rows}
    for workers in (1, 2):
        pool = by[("pool", workers)]
        print(f"campaign: pool scaling {workers} worker(s): "
              f"{pool['builds_per_hour'] / by[('pool', 1)]['builds_per_hour']:.2f}x")
        for backend in ("ray", "ray-up"):
            if (backend, workers) not in by:
                continue
            ray = by[(backend, workers)]
            overhead = 1 - ray["builds_per_hour"] / pool["builds_per_hour"]
            same = ray["outcomes"] == pool["outcomes"]
            print(f"campaign: {backend} at {workers} worker(s): {100 * overhead:+.1f} % "
                  f"overhead against the pool (target <= 5 % at 2); outcomes per seed "
                  f"{'identical' if same else 'DIFFERENT'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
