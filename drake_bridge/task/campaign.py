"""Campaigns: many seeded builds across processes, and what they add up to.

`drake-bridge campaign --trials N [--workers W] [--design D ...] [--out DIR]` runs N
seeds per design (seed k: the random layout and lens noise of `with_seed(k)`), writes
DIR/campaign.json (per design: success rate, span distribution, failure kinds with
their counts and seeds, and every trial's outcome line) and DIR/campaign.png.

A matrix campaign (`--matrix FILE.yaml`, or several `--pipeline` / `--loop`) runs every
cell of designs x pipelines x loops for the same seeds; its results are per cell, named
"design perception+calibration loop" (e.g. "lab lab+lab open").
"""

from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import json
import math
import os
import resource
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import NamedTuple

import numpy as np

from drake_bridge.data_files import load_yaml, read_text
from drake_bridge.design import get_design
from drake_bridge.design.files import is_design_file
from drake_bridge.errors import UsageError, excerpt
from drake_bridge.jsonio import dumps
from drake_bridge.options import (
    Backend,
    CalibrationKind,
    Loop,
    PerceptionMethod,
    Replan,
    one_of,
    split_pipeline,
)
from drake_bridge.outputs import save_figure, write_text
from drake_bridge.paths import default_scenario_file
from drake_bridge.scenario import PRESETS, Disturbances, load_scenario
from drake_bridge.sessions.calibration import calibration_for
from drake_bridge.task.backends import (
    RAY_MISSING,
    ray_available,
    run_pool,
    run_ray,
)
from drake_bridge.task.events import FAULTS


@dataclass(frozen=True)
class Cell:
    """One cell of a campaign: a design built by one pipeline in one loop."""

    design: str
    perception: str = "robust"
    calibration: str = "full"
    loop: str = "closed"
    disturbances: str = "none"   # a preset of the scenario's disturbances section
    replan: str = "on"           # the closed loop's re-plan (options.Replan)

    def label(self, matrix: bool) -> str:
        if not matrix:
            return self.design
        label = f"{self.design} {self.perception}+{self.calibration} {self.loop}"
        if self.replan != "on":
            label += f" replan {self.replan}"
        return label if self.disturbances == "none" else f"{label} {self.disturbances}"


@dataclass
class Matrix:
    """A campaign over designs x pipelines x loops (a YAML file's fields)."""

    trials: int = 20
    first_seed: int = 0
    designs: list = field(default_factory=lambda: ["lab"])
    pipelines: list = field(default_factory=lambda: ["robust+full"])   # perception+calibration
    loops: list = field(default_factory=lambda: ["closed"])
    disturbances: list = field(default_factory=lambda: ["none"])   # preset names
    # The closed loop's re-plan on and/or off (options.Replan); the open loop never re-plans.
    replans: list = field(default_factory=lambda: ["on"])
    # Cells beyond the product, each a mapping of design, pipeline, loop, disturbances
    # (e.g. only the closed loop under a disturbance preset).
    extra: list = field(default_factory=list)

    def cells(self) -> list[Cell]:
        out = []
        for design in self.designs:
            for pipeline in self.pipelines:
                perception, calibration = split_pipeline(pipeline)
                out += [Cell(design, perception, calibration, loop, d, replan)
                        for loop in self.loops for d in self.disturbances
                        for replan in (self.replans if loop == "closed" else ["on"])]
        for e in self.extra:
            perception, calibration = split_pipeline(e.get("pipeline", "robust+full"))
            out.append(Cell(e["design"], perception, calibration, e.get("loop", "closed"),
                            e.get("disturbances", "none"), e.get("replan", "on")))
        return list(dict.fromkeys(out))


class Job(NamedTuple):
    """One trial to run: a cell's design built by its pipeline and loop for one seed, on a
    scenario file (None: the default). Plain names and numbers only: it crosses process
    and machine boundaries (the pool, Ray), and each worker builds its own diagram."""

    cell: str
    design: str
    seed: int
    scenario_path: str | None
    perception: str
    calibration: str
    loop: str
    disturbances: str
    replan: str = "on"


MAX_MATRIX_BYTES = 20_000


def load_matrix(path) -> Matrix:
    """A matrix campaign file (YAML): its fields checked, each error a line naming it."""
    path = Path(path)
    text = read_text(path, f"--matrix {path}", UsageError, max_bytes=MAX_MATRIX_BYTES,
                     size=f"{MAX_MATRIX_BYTES} bytes", typical="a matrix file is a few hundred")
    data = load_yaml(text, f"--matrix {path}", UsageError)
    if not isinstance(data, dict):
        raise UsageError(f"--matrix {path}: must be a mapping of "
                         f"{', '.join(f.name for f in fields(Matrix))}")
    known = {f.name for f in fields(Matrix)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise UsageError(f"--matrix {path}: unknown field {unknown[0]!r}; the fields are "
                         f"{', '.join(sorted(known))}")
    # YAML 1.1 reads on / off as true / false: a replan written so means what it says.
    extra = data.get("extra")
    for holder in [data] + [e for e in (extra if isinstance(extra, list) else [])
                            if isinstance(e, dict)]:
        key = "replans" if holder is data else "replan"
        value = holder.get(key)
        if isinstance(value, list):
            holder[key] = [{True: "on", False: "off"}.get(v, v) if isinstance(v, bool) else v
                           for v in value]
        elif isinstance(value, bool):
            holder[key] = "on" if value else "off"
    m = Matrix(**data)
    for name in ("trials", "first_seed"):
        value = getattr(m, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < (name == "trials"):
            raise UsageError(f"--matrix {path}: {name} must be an integer >= "
                             f"{int(name == 'trials')}, got {value!r}")
    for name in ("designs", "pipelines", "loops", "disturbances", "replans"):
        value = getattr(m, name)
        if not isinstance(value, list) or not value or \
                not all(isinstance(v, str) for v in value):
            raise UsageError(f"--matrix {path}: {name} must be a non-empty list of names, "
                             f"got {value!r}")
    for p in m.pipelines:
        split_pipeline(p, f"--matrix {path}: pipelines")
    if not isinstance(m.extra, list) or not all(isinstance(e, dict) for e in m.extra):
        raise UsageError(f"--matrix {path}: extra must be a list of mappings of design, "
                         f"pipeline, loop, disturbances")
    extra_keys = {"design", "pipeline", "loop", "disturbances", "replan"}
    for i, e in enumerate(m.extra):
        bad = sorted(set(e) - extra_keys)
        if bad or not isinstance(e.get("design"), str):
            raise UsageError(f"--matrix {path}: extra[{i}] needs a design and takes only "
                             f"{', '.join(sorted(extra_keys))}"
                             + (f"; got {bad[0]!r}" if bad else ""))
        split_pipeline(e.get("pipeline", "robust+full"), f"--matrix {path}: extra[{i}].pipeline")
    for loop in m.loops + [e.get("loop", "closed") for e in m.extra]:
        one_of(Loop, loop, f"--matrix {path}: loops")
    for replan in m.replans + [e.get("replan", "on") for e in m.extra]:
        one_of(Replan, replan, f"--matrix {path}: replans")
    for d in m.disturbances + [e.get("disturbances", "none") for e in m.extra]:
        if d not in PRESETS:
            raise UsageError(f"--matrix {path}: disturbances must be among "
                             f"{', '.join(PRESETS)} (the scenario's presets); got {d!r}")
    return m


def _where() -> dict:
    """Which machine ran a trial: its host name and, in a Ray worker, its Ray node id (on
    a cluster, where a crash or a slow trial happened)."""
    ray = sys.modules.get("ray")    # never imported here: loaded in a Ray worker only
    node = ray.get_runtime_context().get_node_id() if ray and ray.is_initialized() else None
    return {"host": socket.gethostname(), "ray_node": node}


def _trial(args: Job) -> dict:
    args = Job(*args)   # a plain tuple too (its replan then the default)
    label, design, seed, scenario_path, method, calibration, loop, disturbances, replan = args

    from drake_bridge.task.build import BuildOptions, build

    t0 = time.perf_counter()
    try:
        scenario = load_scenario(scenario_path)
        if disturbances != "none":
            scenario = dataclasses.replace(scenario,
                                           disturbances=Disturbances(preset=disturbances))
        r = build(scenario, design, seed,
                  options=BuildOptions(method=PerceptionMethod(method),
                                       calibration=CalibrationKind(calibration), loop=Loop(loop),
                                       replan=Replan(replan)))
    except Exception as e:  # a crash is a result too; the campaign goes on
        return dict(_crashed(args, f"{type(e).__name__}: {e}"),
                    wall_time_s=time.perf_counter() - t0, **_where())
    failure = "" if r.stands and r.sticks_placed == r.sticks_total else _failure_kind(r)
    errors = [p["error_mm"] for p in r.placements if math.isfinite(p.get("error_mm", math.nan))]
    yaw_errors = [abs(p["yaw_error_deg"]) for p in r.placements
                  if math.isfinite(p.get("yaw_error_deg", math.nan))]
    return {"cell": label, "design": design, "seed": seed, "perception": method,
            "calibration": calibration, "loop": loop, "disturbances": disturbances,
            "replan": replan,
            # the worker's peak memory so far (this trial or one before it in the worker)
            "worker_max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            **_where(), "yaw_error_deg": yaw_errors, "stands": r.stands, "levels": r.levels,
            "span_mm": r.span_mm, "sticks_placed": r.sticks_placed, "failure": failure,
            "sim_time_s": r.sim_time_s, "wall_time_s": r.wall_time_s,
            "placement_error_mm": errors,
            "events": sorted({e["kind"] for e in r.events})}


def _failure_kind(report) -> str:
    """What a failed build's failure was: "fell" when the planner placed every stick (it
    stopped as built) or the outcome found every one, else the last fault it reported
    (events.EventKind: what the planner did about a fault is not one)."""
    if not report.stands and (report.sticks_placed == report.sticks_total or
                              report.stop_reason == "built"):
        return "fell"
    faults = [e["kind"] for e in report.events if e["kind"] in FAULTS]
    return faults[-1] if faults else ("fell" if not report.stands else "incomplete")


def _cell(t: dict) -> str:
    return t.get("cell", t["design"])   # campaigns before matrices: one cell per design


def _median(values) -> float | None:
    """The median of the finite numbers among `values` (a crashed trial has no wall time:
    null in the file), None if there are none."""
    finite = [float(v) for v in values if isinstance(v, (int, float)) and math.isfinite(v)]
    return float(np.median(finite)) if finite else None


def summarize(trials: list[dict]) -> dict:
    out = {}
    for design in sorted({_cell(t) for t in trials}):
        ts = [t for t in trials if _cell(t) == design]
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
            "wall_time_s_median": _median([t.get("wall_time_s") for t in ts]),
        }
        for key in ("placement_error_mm", "yaw_error_deg"):
            errors = [e for t in ts for e in t.get(key, [])]
            if errors:
                out[design][key] = {"p50": float(np.percentile(errors, 50)),
                                    "p95": float(np.percentile(errors, 95)),
                                    "placements": len(errors)}
    return out


def plot_campaign(path: Path, summary: dict) -> Path:
    # A Figure of its own, not pyplot: no backend switched, nothing left open (a notebook
    # calling this keeps its inline plots).
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4))
    hist, bars = fig.subplots(1, 2)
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
    rates = [100 * summary[n]["success_rate"] for n in names]
    counts = [f"{summary[n]['stood']}/{summary[n]['trials']}" for n in names]
    if len(names) <= 3:
        bars.bar(names, rates, color="tab:green")
        for i, (rate, count) in enumerate(zip(rates, counts)):
            bars.text(i, rate + 1, count, ha="center")
        bars.set_ylim(0, 110)
        bars.set_ylabel("built and standing (%)")
    else:   # a matrix's cell names side by side would overlap: one row per cell
        fig.set_size_inches(12, max(4.0, 0.4 * len(names) + 1.0))
        bars.barh(names, rates, color="tab:green")
        for i, (rate, count) in enumerate(zip(rates, counts)):
            bars.text(rate + 1, i, count, va="center")
        bars.set_xlim(0, 115)
        bars.invert_yaxis()
        bars.set_xlabel("built and standing (%)")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return path


CAMPAIGN_FORMAT = "drake_bridge campaign 2"


def _write(out_dir: Path, results: list[dict], trials: int, first_seed: int, designs,
           total_jobs: int, identity: dict, runs: list[dict]) -> dict:
    """campaign.json as it stands: rewritten whole after every trial, so an interrupted
    campaign keeps what it has (`complete` says whether every trial is in); `runs` keeps
    each run's workers and wall time (a resumed run adds one)."""
    results = sorted(results, key=lambda r: (_cell(r), r["seed"]))
    last = runs[-1] if runs else {}
    data = {"format": CAMPAIGN_FORMAT, "trials_per_design": trials, "first_seed": first_seed,
            "design_names": list(designs), **identity,
            "workers": last.get("workers"),
            "wall_time_s": sum(r.get("wall_time_s") or 0.0 for r in runs),
            "runs": runs, "complete": len(results) >= total_jobs,
            "trials_done": len(results), "designs": summarize(results) if results else {},
            "trials": results}
    write_text(out_dir / "campaign.json", dumps(data))
    return data


def _sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def design_hashes(designs) -> dict:
    """{design: sha256 of its file} for the designs that are files (a built-in design is
    named by the code that makes it, which the run's commit pins)."""
    return {d: _sha(d) for d in designs if is_design_file(d) and Path(d).is_file()}


def _scenario_identity(scenario_path, method: str = "robust", calibration: str = "full",
                       loop: str = "closed", designs=(), replan: str = "on") -> dict:
    """What a campaign's trials depend on besides design and seed: the scenario (its
    file's bytes; the default scenario by name), the design files' bytes, the perception
    pipeline and the loop."""
    path = Path(scenario_path) if scenario_path else Path(default_scenario_file())
    return {"scenario": str(scenario_path) if scenario_path else "default",
            "scenario_sha256": _sha(path), "design_sha256": design_hashes(designs),
            "perception": method, "calibration": calibration, "loop": loop, "replan": replan}


# The fields of a stored trial that a resumed campaign reads, with their types.
TRIAL_FIELDS = {"design": str, "seed": int, "stands": bool, "failure": str}


def _checked_trials(path: Path, trials) -> list[dict]:
    """The stored trials, each checked for the fields a resume reads (UsageError naming the
    trial and field of a hand-edited file); a trial stored twice is kept once."""
    if not isinstance(trials, list):
        raise UsageError(f"{path}: trials must be a list; move the file away, or add --force "
                         "to replace it")
    kept: dict = {}
    for i, t in enumerate(trials):
        if not isinstance(t, dict):
            raise UsageError(f"{path}: trials[{i}] must be a mapping; move the file away or "
                             "add --force")
        for name, kind in TRIAL_FIELDS.items():
            value = t.get(name)
            if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
                raise UsageError(f"{path}: trials[{i}].{name} must be "
                                 f"{'an integer' if kind is int else kind.__name__}, got "
                                 f"{excerpt(value)}; move the file away or add --force")
        if "cell" in t and not isinstance(t["cell"], str):
            raise UsageError(f"{path}: trials[{i}].cell must be a str, got {excerpt(t['cell'])}")
        kept.setdefault((_cell(t), t["seed"]), t)
    return list(kept.values())


def crashed(trial: dict) -> bool:
    """A trial that never finished (it raised, or its worker kept dying): a resume runs it
    again."""
    return str(trial.get("failure", "")).startswith("crash:")


def _previous(out_dir: Path, resume: bool, force: bool, wanted, identity) -> tuple[list, list]:
    """(trials, runs) of the campaign already in out_dir that this run keeps. Without
    --resume an existing campaign is never replaced unless --force; with it, a file that
    cannot be read, was run on another scenario, or holds trials this run would drop is
    refused (UsageError), never silently overwritten."""
    path = out_dir / "campaign.json"
    if not path.exists() or force:
        return [], []
    try:
        data = json.loads(path.read_text())
        old = _checked_trials(path, data["trials"])
        keys = {(_cell(t), int(t["seed"])) for t in old}
        runs = list(data.get("runs") or [{"workers": data.get("workers"),
                                           "wall_time_s": float(data.get("wall_time_s", 0.0)),
                                           "trials_run": len(old)}])
    except UsageError:
        raise
    except (OSError, ValueError, KeyError, TypeError, AttributeError, RecursionError) as e:
        raise UsageError(f"{path} exists but cannot be read as a campaign ({type(e).__name__}); "
                         "move it away, or add --force to replace it") from None
    if not resume:
        raise UsageError(f"{path} already holds a campaign ({len(old)} trials); add --resume "
                         "to continue it, --force to replace it, or give another --out")
    sha = data.get("scenario_sha256")
    if sha is not None and sha != identity["scenario_sha256"]:
        raise UsageError(f"--resume: {path} was run on scenario {data.get('scenario')!r} "
                         f"(sha {sha}), not on {identity['scenario']!r} "
                         f"(sha {identity['scenario_sha256']}); give another --out")
    for name, sha in (data.get("design_sha256") or {}).items():
        now = identity["design_sha256"].get(name)
        if now is not None and now != sha:
            raise UsageError(f"--resume: {path} was run on design file {name} as it was then "
                             f"(sha {sha}); it has changed since (sha {now}): give another "
                             "--out, or the file as it was")
    # Campaigns written before the pipeline options ran the only pipeline there was.
    # (and before --replan, with the re-plan on).
    pipeline = (data.get("perception", "robust"), data.get("calibration", "full"),
                data.get("loop", "closed"), data.get("replan", "on"))
    if pipeline != (identity["perception"], identity["calibration"], identity["loop"],
                    identity["replan"]):
        raise UsageError(f"--resume: {path} was run with --perception {pipeline[0]} "
                         f"--calibration {pipeline[1]} --loop {pipeline[2]} --replan "
                         f"{pipeline[3]}, not --perception {identity['perception']} "
                         f"--calibration {identity['calibration']} --loop {identity['loop']} "
                         f"--replan {identity['replan']}; give the same options or another "
                         "--out")
    extra = sorted(keys - wanted)
    if extra:
        raise UsageError(f"--resume: {path} holds {len(extra)} trials this campaign would not "
                         f"keep (e.g. {extra[0][0]} seed {extra[0][1]}); give the same or more "
                         "--design and --trials, or another --out")
    # A trial that crashed is run again (its result was no build's).
    return [t for t in old if not crashed(t)], runs


def source_commit() -> str | None:
    """The commit of the drake_bridge checkout this run imports ("+modified" if its
    working tree differs from it), None outside a git checkout: a campaign resumed after a
    change says which trials ran on which code."""
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no", "--", "drake_bridge", "models"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("+modified" if dirty else "")


def _crashed(job: Job, why: str) -> dict:
    """The result of a trial that never finished: it raised, or its worker kept dying."""
    label, design, seed, _, method, calibration, loop, disturbances, replan = Job(*job)
    return {"cell": label, "design": design, "seed": seed, "perception": method,
            "calibration": calibration, "loop": loop, "disturbances": disturbances,
            "replan": replan, "stands": False, "levels": 0, "span_mm": 0.0, "sticks_placed": 0,
            "failure": f"crash: {why}", "sim_time_s": math.nan, "wall_time_s": math.nan}


def progress_line(done: int, total: int, failures: int, elapsed_s: float, run_here: int,
                  last: dict) -> str:
    """done / total, failures so far, and the time left at this run's pace."""
    left = total - done
    eta = elapsed_s / run_here * left if run_here else math.nan
    eta_text = "-" if not math.isfinite(eta) else (
        f"{eta / 60:.0f} min" if eta >= 90 else f"{eta:.0f} s")
    what = "stands" if not last["failure"] else last["failure"][:32]
    return (f"campaign: {done}/{total} done, {failures} failed, ETA {eta_text}  "
            f"(last: {last.get('cell', last['design'])} seed {last['seed']}: {what})").ljust(100)


def worker_count(requested: int | None, jobs: int) -> tuple[int, str]:
    """(workers, note): at most one per core and one per trial."""
    cores = os.cpu_count() or 1
    n = max(1, min(requested or cores, cores, jobs))
    note = "" if requested is None or requested == n else \
        f"--workers {requested} capped at {n} (one per core and per trial; {cores} cores)"
    return n, note


def run_campaign(trials: int, designs: list[str], *, workers: int | None = None,
                 out_dir: str | Path = "out/campaign", scenario_path: str | None = None,
                 first_seed: int = 0, stream=sys.stdout, resume: bool = False,
                 force: bool = False, method: str = "robust",
                 calibration: str = "full", loop: str = "closed",
                 cells: list[Cell] | None = None, backend: str = "pool",
                 address: str | None = None, replan: str = "on") -> dict:
    """Run the trials; with `resume`, the trials already in out_dir/campaign.json (an
    interrupted run with the same designs and seeds) are kept and not run again. Ctrl-C or
    SIGTERM stops every worker within seconds and keeps the finished trials. `cells` (a
    matrix: `Matrix.cells()`) replaces designs x (method, calibration, loop, replan). `backend`:
    "pool" (local processes) or "ray" (a Ray cluster at `address`, or a local one)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with campaign_lock(out_dir):
        return _run_campaign(trials, designs, workers, out_dir, scenario_path, first_seed,
                             stream, resume, force, method, calibration, loop, cells,
                             backend, address, replan)


class campaign_lock:
    """An exclusive lock on a campaign's folder for as long as a run writes it: a second
    campaign on the same --out is refused at once (UsageError), never interleaved. The lock
    is the kernel's (a POSIX record lock: held by this process alone, not by the workers it
    forks), so a run that dies, even by kill -9, leaves none behind."""

    NAME = ".campaign.lock"

    def __init__(self, out_dir: Path):
        self.path = Path(out_dir) / self.NAME
        self.fd: int | None = None

    def __enter__(self):
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.lockf(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.read(self.fd, 32).decode(errors="replace").strip() or "?"
            os.close(self.fd)
            self.fd = None
            raise UsageError(f"--out {self.path.parent}: another campaign is running there "
                             f"(pid {holder}); wait for it, stop it, or give another --out"
                             ) from None
        os.ftruncate(self.fd, 0)
        os.write(self.fd, str(os.getpid()).encode())
        return self

    def __exit__(self, *exc):
        if self.fd is not None:
            os.ftruncate(self.fd, 0)
            fcntl.lockf(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = None
        return False


def _run_campaign(trials, designs, workers, out_dir, scenario_path, first_seed, stream,
                  resume, force, method, calibration, loop, cells, backend, address,
                  replan="on") -> dict:
    """run_campaign's work, with the folder's lock held."""
    from drake_bridge.task.build import BuildOptions
    one_of(Backend, backend, "--backend")
    if backend == "ray" and not ray_available():
        raise UsageError(RAY_MISSING)
    matrix = cells is not None
    cells = list(dict.fromkeys(cells)) if matrix else \
        [Cell(d, method, calibration, loop, replan=replan) for d in designs]
    for c in cells:   # a bad option: now, not in every worker
        BuildOptions(method=c.perception, calibration=c.calibration, loop=c.loop,
                     replan=c.replan)
    designs = list(dict.fromkeys(c.design for c in cells))
    # Seed by seed across the cells: a matrix stopped part way has every cell's first seeds.
    jobs = [Job(c.label(matrix), c.design, first_seed + k, scenario_path, c.perception,
                c.calibration, c.loop, c.disturbances, c.replan)
            for k in range(trials) for c in cells]
    wanted = {(job.cell, job.seed) for job in jobs}
    identity = _scenario_identity(scenario_path, method, calibration, loop, designs, replan)
    if matrix:   # the pipeline is per cell: the cell names carry it
        identity.update(perception="matrix", calibration="matrix", loop="matrix",
                        replan="matrix", cells=[c.label(True) for c in cells])
    results, runs = _previous(out_dir, resume, force, wanted, identity)
    have = {(_cell(r), r["seed"]) for r in results}
    todo = [job for job in jobs if (job.cell, job.seed) not in have]
    workers, note = worker_count(workers, max(1, len(todo)))
    if note:
        stream.write(f"campaign: {note}\n")
    # The calibration and the optimal design are cached per user: do them once, here.
    for kind in dict.fromkeys(c.calibration for c in cells):
        calibration_for(load_scenario(scenario_path), kind=kind)
    for d in designs:
        get_design(d)
    t0 = time.perf_counter()
    runs = runs + [{"workers": workers, "wall_time_s": 0.0, "trials_run": 0,
                    "commit": source_commit()}]

    def write() -> dict:
        runs[-1].update(wall_time_s=time.perf_counter() - t0,
                        trials_run=len(results) - len(have))
        return _write(out_dir, results, trials, first_seed, designs, len(jobs), identity, runs)

    data = write()
    previous_term = signal.getsignal(signal.SIGTERM)

    def on_term(signum, frame):
        raise KeyboardInterrupt

    if todo:
        signal.signal(signal.SIGTERM, on_term)
        fn = _trial   # looked up now: a test may put another in its place
        if backend == "ray":
            finished = run_ray(fn, todo, workers, _crashed, address)
        else:
            finished = run_pool(fn, todo, workers, _crashed)
        try:
            failures = sum(1 for r in results if r["failure"])
            for _, r in finished:
                results.append(r)
                failures += bool(r["failure"])
                data = write()
                stream.write("\r" + progress_line(len(results), len(jobs), failures,
                                                   time.perf_counter() - t0,
                                                   len(results) - len(have), r))
                stream.flush()
        except KeyboardInterrupt:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C: nothing to add
            finished.close()
            data = write()
            stream.write(f"\ncampaign: {len(results)} of {len(jobs)} trials kept in "
                         f"{out_dir / 'campaign.json'} (run again with --resume)")
            stream.write("\n")
            signal.signal(signal.SIGINT, signal.default_int_handler)
            signal.signal(signal.SIGTERM, previous_term)
            raise
        finally:
            finished.close()
            signal.signal(signal.SIGTERM, previous_term)
        stream.write("\n")
    if data["designs"]:
        plot_campaign(out_dir / "campaign.png", data["designs"])
    return data
