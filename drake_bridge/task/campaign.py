"""Campaigns: many seeded builds across processes, and what they add up to.

`drake-bridge campaign --trials N [--workers W] [--design D ...] [--out DIR]` runs N
seeds per design (seed k: the random layout and lens noise of `with_seed(k)`), writes
DIR/campaign.json (per design: success rate, span distribution, failure kinds with
their counts and seeds, and every trial's outcome line) and DIR/campaign.png.
"""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from drake_bridge.jsonio import dumps


def _trial(args):
    design, seed, scenario_path = args
    from drake_bridge.scenario import load_scenario
    from drake_bridge.task.build import build

    t0 = time.perf_counter()
    try:
        r = build(load_scenario(scenario_path), design, seed)
    except Exception as e:  # a crash is a result too; the campaign goes on
        return {"design": design, "seed": seed, "stands": False, "levels": 0,
                "span_mm": 0.0, "sticks_placed": 0, "failure": f"crash: {type(e).__name__}: {e}",
                "sim_time_s": math.nan, "wall_time_s": time.perf_counter() - t0}
    failure = "" if r.stands and r.sticks_placed == r.sticks_total else _failure_kind(r)
    return {"design": design, "seed": seed, "stands": r.stands, "levels": r.levels,
            "span_mm": r.span_mm, "sticks_placed": r.sticks_placed, "failure": failure,
            "sim_time_s": r.sim_time_s, "wall_time_s": r.wall_time_s,
            "events": sorted({e["kind"] for e in r.events})}


def _failure_kind(report) -> str:
    if not report.stands and report.sticks_placed == report.sticks_total:
        return "fell"
    faults = [e["kind"] for e in report.events if e["kind"] not in ("slide_in", "replanned")]
    return faults[-1] if faults else ("fell" if not report.stands else "incomplete")


def summarize(trials: list[dict]) -> dict:
    out = {}
    for design in sorted({t["design"] for t in trials}):
        ts = [t for t in trials if t["design"] == design]
        ok = [t for t in ts if not t["failure"]]
        spans = [t["span_mm"] for t in ok]
        failures: dict[str, list[int]] = {}
        for t in ts:
            if t["failure"]:
                failures.setdefault(t["failure"].split(":")[0], []).append(t["seed"])
        out[design] = {
            "trials": len(ts), "stood": len(ok), "success_rate": len(ok) / len(ts),
            "span_mm": {"median": float(np.median(spans)) if spans else None,
                        "min": min(spans, default=None), "max": max(spans, default=None),
                        "values": spans},
            "failures": {k: {"count": len(v), "seeds": v} for k, v in failures.items()},
            "wall_time_s_median": float(np.median([t["wall_time_s"] for t in ts])),
        }
    return out


def plot_campaign(path: Path, summary: dict) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (hist, bars) = plt.subplots(1, 2, figsize=(11, 4))
    spans = [v for s in summary.values() for v in s["span_mm"]["values"]]
    bins = np.arange(min(spans, default=230) - 2, max(spans, default=330) + 3, 2.0)
    for design, s in summary.items():
        if s["span_mm"]["values"]:
            hist.hist(s["span_mm"]["values"], bins=bins, alpha=0.6, label=design)
    hist.axvline(232, color="k", ls="--", lw=1, label="the real lab (232 mm)")
    hist.set_xlabel("span of bridges that stand (mm)")
    hist.set_ylabel("builds")
    hist.legend()
    names = list(summary)
    bars.bar(names, [100 * summary[n]["success_rate"] for n in names], color="tab:green")
    for i, n in enumerate(names):
        bars.text(i, 100 * summary[n]["success_rate"] + 1,
                  f"{summary[n]['stood']}/{summary[n]['trials']}", ha="center")
    bars.set_ylim(0, 110)
    bars.set_ylabel("built and standing (%)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _write(out_dir: Path, results: list[dict], trials: int, workers: int, first_seed: int,
           wall_time_s: float, total_jobs: int) -> dict:
    """campaign.json as it stands: rewritten after every trial, so an interrupted campaign
    keeps what it has (`complete` says whether every trial is in)."""
    results = sorted(results, key=lambda r: (r["design"], r["seed"]))
    data = {"trials_per_design": trials, "workers": workers, "first_seed": first_seed,
            "wall_time_s": wall_time_s, "complete": len(results) >= total_jobs,
            "trials_done": len(results), "designs": summarize(results) if results else {},
            "trials": results}
    tmp = out_dir / "campaign.json.tmp"
    tmp.write_text(dumps(data))
    tmp.replace(out_dir / "campaign.json")
    return data


def _done_before(out_dir: Path) -> list[dict]:
    """The trials of an earlier, interrupted run in out_dir (none if there is none)."""
    import json
    path = out_dir / "campaign.json"
    if not path.is_file():
        return []
    try:
        return list(json.loads(path.read_text())["trials"])
    except (ValueError, KeyError, TypeError):
        return []


def run_campaign(trials: int, designs: list[str], workers: int | None = None,
                 out_dir: str | Path = "out/campaign", scenario_path: str | None = None,
                 first_seed: int = 0, stream=sys.stdout, resume: bool = False) -> dict:
    """Run the trials; with `resume`, the trials already in out_dir/campaign.json (an
    interrupted run with the same designs and seeds) are kept and not run again."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    workers = workers or os.cpu_count() or 1
    jobs = [(d, first_seed + k, scenario_path) for d in designs for k in range(trials)]
    wanted = {(d, seed) for d, seed, _ in jobs}
    results = [r for r in _done_before(out_dir) if (r["design"], r["seed"]) in wanted] \
        if resume else []
    have = {(r["design"], r["seed"]) for r in results}
    todo = [job for job in jobs if (job[0], job[1]) not in have]
    # The calibration and the optimal design are cached per user: do them once, here.
    from drake_bridge.design import get_design
    from drake_bridge.perception.calibration import calibration_for
    from drake_bridge.scenario import load_scenario
    calibration_for(load_scenario(scenario_path), "full")
    for d in designs:
        get_design(d)
    t0 = time.perf_counter()
    data = _write(out_dir, results, trials, workers, first_seed, 0.0, len(jobs))
    pool = ProcessPoolExecutor(max_workers=workers)
    try:
        futures = [pool.submit(_trial, job) for job in todo]
        for future in as_completed(futures):
            results.append(future.result())
            r = results[-1]
            done = len(results)
            data = _write(out_dir, results, trials, workers, first_seed,
                          time.perf_counter() - t0, len(jobs))
            bar = "#" * int(30 * done / len(jobs))
            stream.write(f"\r[{bar:30s}] {done}/{len(jobs)}  {r['design']} seed {r['seed']}: "
                         f"{'stands' if not r['failure'] else r['failure'][:40]:40s}")
            stream.flush()
    except KeyboardInterrupt:
        stream.write(f"\ninterrupted: {len(results)} of {len(jobs)} trials kept in "
                     f"{out_dir / 'campaign.json'} (run again with --resume)")
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
    stream.write("\n")
    if data["designs"]:
        plot_campaign(out_dir / "campaign.png", data["designs"])
    return data
