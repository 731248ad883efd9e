"""The `drake-bridge` command line.

Exit codes: 0 done; 1 the run ended but its result is a failure (`build`: the bridge does
not stand or is not complete; `golden`: differences); 2 bad input (a scenario, option,
design or file: one line naming it and what is allowed); 3 an internal failure (one line;
the traceback with --debug); 130 interrupted (Ctrl-C or SIGTERM; whatever was finished is
kept). Nothing prints a traceback unless --debug is given. Outputs are checked before any
work starts.
"""

from __future__ import annotations

import argparse
import errno
import os
import sys
import time
import traceback

from drake_bridge.errors import InputError, UsageError
from drake_bridge.layout import load_scenario_with_layout, stick_poses
from drake_bridge.options import (
    Backend,
    CalibrationKind,
    ExportFormat,
    Loop,
    PerceptionMethod,
    Regrasp,
    Replan,
    values,
)
from drake_bridge.outputs import (
    check_out_file,
    prepare_out_dir,
    remove_empty_created,
    write_text,
)

EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 3
EXIT_INTERRUPTED = 130
# The errors of a disk that cannot take what is written: full, over quota, read-only.
DISK_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS)
# Bounds on the options that set how much work a command does (a typo must not ask for
# gigabytes): each is far above what any study here needs.
# Measured on this 2-core machine: the optimal design of 13 sticks in 4 s, of 15 in 157 s;
# the harmonic of 15 in 27 s, of 25 in 157 s. 15 stays within a few minutes for any design.
MAX_DESIGN_STICKS = 15
# Monte Carlo samples (200 by default): 1000 take ~50-100 s, growing linearly.
MAX_SAMPLES = 2000
MAX_FRICTION = 10.0         # no real contact pair exceeds ~2
MAX_ERROR_MM = 50.0
MAX_TRIALS = 10_000         # seeds per design (a 50-seed campaign is ~1 h on 2 cores)
MAX_SEED = 2**32 - 1


def _bounded(value, lo, hi, option: str, unit: str = "") -> None:
    import math
    if not (lo <= value <= hi) or (isinstance(value, float) and not math.isfinite(value)):
        f = "d" if isinstance(value, int) else "g"
        raise UsageError(f"{option} must be in [{lo:{f}}, {hi:{f}}]{unit}, got {value:{f}}")


def _snapshot(args) -> int:
    from drake_bridge.sessions.snapshot import run_snapshot

    scenario = load_scenario_with_layout(args.scenario)
    prepare_out_dir(args.out)
    result = run_snapshot(scenario, args.out, html=args.html)
    print(f"snapshot: wrote {result.camera_png}"
          + (f" and {result.replay_html}" if result.replay_html else "")
          + f" (simulated {result.sim_time_s:.2f} s)")
    return 0


def _design(args) -> int:
    from drake_bridge.design.report import design_report, format_report

    if args.analyze:
        return _analyze(args)
    _design_name(args.design)
    _bounded(args.sticks, 3, MAX_DESIGN_STICKS, "--sticks")
    if args.sticks % 2 == 0:
        raise UsageError(f"--sticks must be an odd number (two mirrored towers and a top "
                         f"stick), got {args.sticks}")
    _bounded(args.samples, 10, MAX_SAMPLES, "--samples")
    _bounded(args.friction, 0.0, MAX_FRICTION, "--friction")
    _bounded(args.error_mm, 0.0, MAX_ERROR_MM, "--error-mm", " mm")
    plot = None
    if args.plot:
        from pathlib import Path

        from drake_bridge.design.plot import is_design_plot
        plot = Path(args.plot)
        if plot.suffix.lower() != ".png":
            if plot.suffix:
                raise UsageError(f"--plot {plot} must be a .png file")
            plot = plot.with_name(plot.name + ".png")
        check_out_file(plot, "--plot", args.force, ours=is_design_plot)
    if args.sticks > 11 and args.design in ("optimal", "longest", "harmonic"):
        print(f"design: the {args.design} design of {args.sticks} sticks takes minutes here "
              "(15 sticks: ~3 min on 2 cores) unless it is cached", file=sys.stderr,
              flush=True)
    report = design_report(args.design, n_sticks=args.sticks, friction=args.friction, error_mm=args.error_mm,
                           samples=args.samples)
    analysis = report.pop("_analysis")
    if plot:
        from drake_bridge.design.plot import plot_side_view
        plot_side_view(analysis.final, plot,
                       f"{report['design']}: span {report['span_mm']:.1f} mm, margin "
                       f"{report['margin_mm']:.2f} mm (binding contacts in red)")
    from drake_bridge.jsonio import dumps
    from drake_bridge.motion.reachability import placeability
    from drake_bridge.robot import robot_kinematics
    robot = placeability(robot_kinematics(load_scenario_with_layout(None)), analysis.design)
    report["robot"] = robot.to_json()
    print(dumps(report) if args.json else
          format_report(report) + "\n" + f"robot   {robot.describe()}")
    if plot and not args.json:
        print(f"plot    {plot}")
    return 0


def _analyze(args) -> int:
    """design --analyze: a design file's every stage by the 3-D analysis."""
    from drake_bridge.design.report import analysis_report, format_analysis
    from drake_bridge.jsonio import dumps

    _bounded(args.friction, 0.0, MAX_FRICTION, "--friction")
    if args.plot:
        raise UsageError("--plot draws the 2-D analysis; it does not go with --analyze")
    report = analysis_report(args.design, friction=args.friction)
    print(dumps(report) if args.json else format_analysis(report))
    return 0


def _golden(args) -> int:
    from pathlib import Path

    from drake_bridge.motion.trajectory_io import load_moves
    from drake_bridge.task.golden import (
        CLOSED_LOOP_FILE,
        GOLDEN_DIR,
        GOLDEN_FILE,
        compare_with_golden,
        write_golden,
    )

    directory = Path(args.dir) if args.dir else GOLDEN_DIR
    # Checked before the minute of planning and building: a folder to read the goldens
    # from, or (--update) one that can be written.
    if args.update:
        prepare_out_dir(directory, "--dir")
        for name in (GOLDEN_FILE, CLOSED_LOOP_FILE):
            if (directory / name).is_dir():
                raise UsageError(f"--dir {directory}: {name} there is a folder")
    else:
        if not directory.is_dir():
            raise UsageError(f"--dir {directory} is not a folder of goldens (it does not "
                             "exist; drake-bridge golden --update --dir DIR writes them)")
        for name in (GOLDEN_FILE, CLOSED_LOOP_FILE):
            try:
                load_moves(directory / name)
            except OSError as e:
                raise UsageError(f"--dir {directory}: cannot read {name} "
                                 f"({e.strerror}); drake-bridge golden --update writes it"
                                 ) from None
            except (ValueError, KeyError, TypeError, RecursionError):
                raise UsageError(f"--dir {directory}: {name} is not a golden moves file"
                                 ) from None
    print("golden: planning the open loop, then running the default closed-loop build "
          "(about a minute)", flush=True)
    if args.update:
        written = write_golden(directory)
        print(f"golden: wrote {', '.join(map(str, written))} (review the diff before "
              "committing)")
        return 0
    problems = compare_with_golden(directory)
    for p in problems:
        print(f"golden: {p}")
    print("golden: the open-loop plan and the closed-loop build's moves match the goldens"
          if not problems else
          f"golden: {len(problems)} differences (drake-bridge golden --update to accept)")
    return 0 if not problems else EXIT_FAILED


def _perceive(args) -> int:
    from drake_bridge.sessions.perceive import run_perceive

    scenario = _scenario_of(args)
    prepare_out_dir(args.out)
    r = run_perceive(scenario, args.out, method=args.method, calibration=args.calibration,
                     calibration_file=args.calibration_file)
    print(f"perceive: {r.resolved} of {r.found} sticks resolved ({r.truth} on the table; "
          f"missed {r.missed}, false {r.false}); position error p50 {r.position_mm_p50_max[0]:.2f}"
          f" / max {r.position_mm_p50_max[1]:.2f} mm, yaw p50 {r.yaw_deg_p50_max[0]:.2f} / max "
          f"{r.yaw_deg_p50_max[1]:.2f} deg")
    print(f"perceive: wrote {r.detections_json} and {r.overlay_png}")
    return 0


def _calibrate(args) -> int:
    from drake_bridge.perception.calibration import (
        is_calibration_file,
        save_calibration,
    )
    from drake_bridge.sessions.calibration import calibrate

    kind = args.calibration
    scenario = load_scenario_with_layout(args.scenario)
    out = check_out_file(args.out, "--out", args.force, ours=is_calibration_file,
                         protect=[args.scenario])
    result = calibrate(scenario, kind=kind)
    path = save_calibration(result, out)
    r = result.report
    if r.kind == "full":
        print(f"calibrate: checkerboard in {r.views_used} of {r.views_total} views, "
              f"reprojection {r.intrinsics_rms_px:.3f} px; {r.markers_used} markers, "
              f"{r.markers_rms_px:.3f} px")
    else:
        print(f"calibrate: lab model from {r.markers_used} markers, residual "
              f"{r.markers_rms_px:.2f} px")
    print(f"calibrate: wrote {path}")
    return 0


def _export(args) -> int:
    import json
    from pathlib import Path

    import numpy as np

    from drake_bridge.motion.trajectory_io import FORMAT, MovesFileError, move_from_dict
    from drake_bridge.motion.urscript import (
        MAX_MOVES_BYTES,
        ExportError,
        check_rate,
        check_samples,
        csv_text,
        timeline,
        urscript,
    )

    fmt = args.format
    path = Path(args.moves)
    try:
        if path.stat().st_size > MAX_MOVES_BYTES:
            raise UsageError(f"--moves {path}: {path.stat().st_size} bytes; at most "
                             f"{MAX_MOVES_BYTES} are read (a build's moves.json is ~1 MB)")
        data = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(data, dict) or (data.get("format") != FORMAT and "outcome" not in data):
            raise ValueError("not a moves file")
        moves = [move_from_dict(m, f"--moves {path}: move {i + 1}")
                 for i, m in enumerate(data["moves"])]
    except (MovesFileError, UsageError):
        raise
    except RecursionError:
        raise UsageError(f"--moves {path}: nested too deeply to be a moves file") from None
    except OSError as e:
        raise UsageError(f"--moves {path}: cannot read it ({e.strerror})") from None
    except (ValueError, KeyError, TypeError, IndexError, RuntimeError):
        raise UsageError(f"--moves {path}: not a drake_bridge moves file (a build's "
                         "moves.json or a golden file)") from None
    if not moves:
        raise UsageError(f"--moves {path}: holds no moves")
    marker = "def drake_bridge_build():" if fmt == "urscript" else "t,q1,q2,q3,q4,q5,q6,suction"

    def ours(p):
        try:
            return p.read_text(errors="replace").startswith(marker)
        except OSError:
            return False

    out = check_out_file(args.out, "--out", args.force, ours=ours, protect=[args.moves])
    check_rate(args.rate_hz, args.speed_scale)   # the options' own errors, unprefixed
    try:
        times, q, suction = timeline(moves, rate_hz=args.rate_hz, speed_scale=args.speed_scale)
        check_samples(moves, times, q, args.rate_hz)
    except ExportError as e:
        raise ExportError(f"--moves {path}: {e}") from None
    text = urscript(times, q, suction, rate_hz=args.rate_hz, output=args.suction_output, source=str(path),
                    speed_scale=args.speed_scale) if fmt == "urscript" else \
        csv_text(times, q, suction, speed_scale=args.speed_scale)
    write_text(out, text)
    switches = int(np.count_nonzero(np.diff(suction.astype(int))))
    print(f"export: {len(moves)} moves, {len(times)} samples at {args.rate_hz:g} Hz "
          f"({len(times) / args.rate_hz:.1f} s at speed scale {args.speed_scale:g}), "
          f"{switches} suction switches; wrote {out}")
    return 0


def _design_name(name: str) -> str:
    """A built-in design's name, or a design file, loaded and checked now (exit 2 if bad)."""
    from drake_bridge.design import DESIGNS, get_design
    from drake_bridge.design.files import is_design_file

    if is_design_file(name):
        get_design(name)
        return name
    if name not in DESIGNS:
        raise UsageError(f"--design must be one of {', '.join(DESIGNS)} or a design file "
                         f"(.yaml, .yml, .json); got {name!r}")
    return name


def _build(args) -> int:
    from drake_bridge.task.build import BuildOptions, run_build

    design = _design_name(args.design)
    options = BuildOptions(method=args.method, calibration=args.calibration, loop=args.loop,
                           design_error_mm=args.design_error_mm, regrasp=args.regrasp,
                           replan=args.replan)
    if args.html and not args.out:
        raise UsageError("--html needs --out (the folder replay.html is written to)")
    scenario = _scenario_of(args)
    if args.out:
        prepare_out_dir(args.out)
    t0 = time.perf_counter()

    def progress(line: str) -> None:
        print(f"build [{time.perf_counter() - t0:5.0f} s wall] {line}", flush=True)

    report = run_build(scenario, design, args.seed, options=options, out_dir=args.out,
                       html=args.html, progress=progress)
    print(f"build: {report.outcome_line()}")
    if args.out:
        print(f"build: wrote {', '.join(sorted(report.files.values()))}")
    # A script (or CI) running a build learns from the exit code whether the bridge stands.
    return 0 if report.stands and report.sticks_placed == report.sticks_total else EXIT_FAILED


def _campaign(args) -> int:
    from drake_bridge.options import split_pipeline
    from drake_bridge.task.campaign import Cell, Matrix, load_matrix, run_campaign

    loops = args.loop or ["closed"]
    pipelines = [split_pipeline(p, "--pipeline") for p in args.pipeline or []]
    if args.matrix is not None:
        if args.pipeline or args.loop or args.design or args.replan != "on":
            raise UsageError("--matrix FILE gives the designs, pipelines, loops and replans; "
                             "do not add --design, --pipeline, --loop or --replan")
        m = load_matrix(args.matrix)
        for d in m.designs:
            _design_name(d)
    elif pipelines or len(loops) > 1:
        m = Matrix(designs=[_design_name(d) for d in args.design or ["lab"]],
                   pipelines=[f"{a}+{b}" for a, b in pipelines] or
                   [f"{args.method}+{args.calibration}"],
                   loops=loops, replans=[args.replan])
    else:
        m = None
    trials = args.trials if args.trials is not None else (
        m.trials if m is not None and args.matrix else None)
    if trials is None:
        raise UsageError("--trials is required (seeds per design), unless --matrix gives it")
    first_seed = m.first_seed if m is not None and args.matrix and args.first_seed is None else \
        (args.first_seed or 0)
    designs = list(dict.fromkeys(_design_name(d) for d in (args.design or ["lab"])))
    method, calibration, loop = args.method, args.calibration, loops[0]
    _bounded(trials, 1, MAX_TRIALS, "--trials")
    _bounded(first_seed, 0, MAX_SEED - trials + 1, "--first-seed")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    load_scenario_with_layout(args.scenario)  # a bad scenario is reported before any worker starts
    prepare_out_dir(args.out)
    cells: list[Cell] | None = m.cells() if m is not None else None
    backend = args.backend
    if args.address is not None and backend != "ray":
        raise UsageError("--address is for --backend ray (the Ray cluster to run on)")
    data = run_campaign(trials, designs, workers=args.workers, out_dir=args.out,
                        scenario_path=args.scenario, first_seed=first_seed,
                        resume=args.resume, force=args.force,
                        method=method, calibration=calibration, loop=loop, cells=cells,
                        backend=backend, address=args.address, replan=args.replan)
    jobs = trials * (len(cells) if cells else len(designs))
    if not data["complete"]:
        print(f"campaign: incomplete: {data['trials_done']} of {jobs} trials")
    for name, s in data["designs"].items():
        median = s["span_mm"]["median"]
        print(f"campaign: {name}: {s['stood']}/{s['trials']} built and standing "
              f"({100 * s['success_rate']:.0f} %), median span "
              + (f"{median:.1f} mm" if median is not None else "-")
              + "".join(f"; {k} x{v['count']} (seeds {v['seeds'][:5]})"
                        for k, v in s["failures"].items()))
    print(f"campaign: wrote {args.out}/campaign.json and {args.out}/campaign.png")
    return 0


def _scenario_options(parser, seed: bool = False) -> None:
    parser.add_argument("--scenario", default=None,
                        help="scenario YAML (default: the built-in default scenario)")
    if seed:
        parser.add_argument("--seed", type=int, default=None,
                            help="a seeded random stick layout and lens noise instead of the "
                                 "scenario's layout (the same seed gives the same run)")


def _scenario_of(args):
    """The scenario of --scenario, with --seed's random layout if given."""
    scenario = load_scenario_with_layout(args.scenario)
    if getattr(args, "seed", None) is not None:
        _bounded(args.seed, 0, MAX_SEED, "--seed")
        from drake_bridge.sessions.perceive import with_seed
        scenario = with_seed(scenario, args.seed)
        stick_poses(scenario)
    return scenario


def _pipeline_options(parser) -> None:
    """The perception pipeline: the detection method and the calibration it uses."""
    parser.add_argument("--perception", "--method", dest="method", default="robust",
                        choices=values(PerceptionMethod),
                        help="robust | lab (the report's yaw method); default robust")
    parser.add_argument("--calibration", default="full", choices=values(CalibrationKind),
                        help="full | lab (the report's planar model); default full")


def _loop_option(parser) -> None:
    parser.add_argument("--loop", default="closed", choices=values(Loop),
                        help="closed (every placement measured, the rest re-planned) | open "
                             "(the lab's way: one frame, nothing measured); default closed")


# Each subcommand's help page: what it does, and examples (`drake-bridge CMD --help`).
HELP_PAGES = {
    "snapshot": ("Render the scenario's overhead camera view (with --html, a Meshcat scene "
                 "too) without running anything.",
                 ["drake-bridge snapshot --out out/snap",
                  "drake-bridge snapshot --scenario my.yaml --out out/mine --html"]),
    "design": ("Analyse a bridge design without simulating it: every stage of the build "
               "order, its span, its stability margin and its robustness to placement "
               "errors (Monte Carlo); --plot draws the side view with the contact forces.",
               ["drake-bridge design --design lab",
                "drake-bridge design --design optimal --error-mm 2 --plot out/optimal.png",
                "drake-bridge design --design my_bridge.yaml --json"]),
    "perceive": ("Detect the sticks in one camera frame of the scenario with a perception "
                 "pipeline; write the annotated image and the detections.",
                 ["drake-bridge perceive --out out/perceive",
                  "drake-bridge perceive --perception lab --calibration lab --out out/lab"]),
    "calibrate": ("Calibrate the scenario's camera (full: checkerboard and markers; lab: the "
                  "report's planar model) and save it to a JSON file.",
                  ["drake-bridge calibrate --out out/calibration.json",
                   "drake-bridge calibrate --calibration lab --out out/lab_calibration.json"]),
    "build": ("Run the whole lab in one simulation: perceive, plan, pick, turn, stack, "
              "measure after every placement and re-plan the rest; write report.json, "
              "moves.json, pictures and the effective scenario to --out. Exit 0 when the "
              "bridge stands, 1 when it does not or the build is incomplete, 2 for bad input.",
              ["drake-bridge build --out out/demo",
               "drake-bridge build --design optimal --seed 4 --out out/opt4 --html",
               "drake-bridge build --perception lab --calibration lab --loop open --out out/lab",
               "drake-bridge build --perception lab --calibration lab --regrasp off "
               "--out out/lab-direct"]),
    "campaign": ("Many seeded builds across processes or a Ray cluster, written to "
                 "OUT/campaign.json as they finish (--resume continues); a matrix file runs "
                 "designs x pipelines x loops x disturbances for the same seeds.",
                 ["drake-bridge campaign --trials 20 --design lab --design optimal",
                  "drake-bridge campaign --matrix benchmarks/ablation.yaml --out out/ablation",
                  "drake-bridge campaign --trials 50 --backend ray --address auto"]),
    "export": ("Write a build's moves as a URScript program (servoj at the controller's "
               "rate, the suction output switched where the plan switches it) or as CSV, "
               "to run on the real UR3.",
               ["drake-bridge export --moves out/demo/moves.json --out out/demo/build.script",
                "drake-bridge export --moves out/demo/moves.json --format csv --out b.csv"]),
    "golden": ("Compare the default build's plan and executed moves with the goldens in "
               "tests/golden (0.5 mm, 0.5 deg, 5 % of time); --update rewrites them.",
               ["drake-bridge golden", "drake-bridge golden --update"]),
}


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """The examples kept as written; every option's default shown where its help has none."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" not in text and action.default not in (None, False, argparse.SUPPRESS) \
                and action.option_strings:
            text += f" (default {action.default})"
        return text


def _page(name: str) -> dict:
    import textwrap
    description, examples = HELP_PAGES[name]
    return dict(description=textwrap.fill(description, 88), formatter_class=_HelpFormatter,
                epilog="examples:\n" + "\n".join(f"  {e}" for e in examples))


class _Parser(argparse.ArgumentParser):
    """argparse, with a bad option said as every other bad input is: one line (the option,
    what is allowed, what was given; a value outside `choices` from options.py), exit 2."""

    def error(self, message):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def _check_value(self, action, value):
        if action.choices is not None and value not in action.choices:
            raise argparse.ArgumentError(
                None, f"{action.option_strings[0]} must be one of "
                      f"{', '.join(action.choices)}; got {value!r}")


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="drake-bridge", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)

    snap = sub.add_parser("snapshot", **_page("snapshot"),
                          help="render the scenario's overhead camera view")
    snap.add_argument("--scenario", default=None,
                      help="scenario YAML (default: the built-in default scenario)")
    snap.add_argument("--out", required=True, help="output folder")
    snap.add_argument("--html", action="store_true",
                      help="also write a self-contained Meshcat replay (replay.html)")
    snap.set_defaults(run=_snapshot)

    des = sub.add_parser("design", **_page("design"),
                         help="a bridge design: stages, span, margin, robustness")
    des.add_argument("--design", default="lab",
                     help="harmonic | lab | optimal | longest | FILE.yaml/.json of your own "
                          "(default lab)")
    des.add_argument("--sticks", type=int, default=11, help="number of sticks (odd, >= 3)")
    des.add_argument("--friction", type=float, default=0.0, help="Coulomb friction coefficient")
    des.add_argument("--error-mm", type=float, default=2.0,
                     help="placement error bound for the robustness estimate (mm)")
    des.add_argument("--samples", type=int, default=200, help="Monte Carlo samples")
    des.add_argument("--json", action="store_true", help="print JSON")
    des.add_argument("--analyze", action="store_true",
                     help="with --design FILE: every stage by the 3-D analysis (sticks across "
                          "the axis, x_mm, and turned off it allowed; a falling stage is "
                          "reported, not refused)")
    des.add_argument("--plot", default=None, help="write a side view with contact forces (PNG)")
    des.add_argument("--force", action="store_true",
                     help="replace an existing --plot file that this command did not write")
    des.set_defaults(run=_design)

    per = sub.add_parser("perceive", **_page("perceive"),
                         help="detect the sticks in one camera frame")
    _scenario_options(per, seed=True)
    _pipeline_options(per)
    per.add_argument("--calibration-file", default=None,
                     help="use this saved calibration (drake-bridge calibrate) instead")
    per.add_argument("--out", required=True, help="output folder")
    per.set_defaults(run=_perceive)

    cal = sub.add_parser("calibrate", **_page("calibrate"),
                         help="calibrate the scenario's camera, save to a file")
    _scenario_options(cal)
    cal.add_argument("--calibration", default="full", choices=values(CalibrationKind),
                     help="full | lab (default full)")
    cal.add_argument("--out", required=True, help="calibration file to write (JSON)")
    cal.add_argument("--force", action="store_true",
                     help="replace an existing --out file that is not a calibration file")
    cal.set_defaults(run=_calibrate)

    bld = sub.add_parser("build", **_page("build"),
                         help="the whole lab: perceive, plan, pick, stack, measure")
    _scenario_options(bld, seed=True)
    bld.add_argument("--design", default="lab",
                     help="lab | harmonic | optimal | longest | FILE.yaml/.json of your own "
                          "(default lab)")
    _pipeline_options(bld)
    _loop_option(bld)
    bld.add_argument("--regrasp", default="auto", choices=values(Regrasp),
                     help="on | off | auto: put every stick down at one spot first and pick it "
                          "from there, so that the camera's error is the same for every stick "
                          "(auto: where the pipeline's error could tip a stick off the one "
                          "below, closed loop only; default auto)")
    bld.add_argument("--replan", default="on", choices=values(Replan),
                     help="on | off: the closed loop re-plans the remaining placements on what "
                          "it measured (off: it still looks, measures and answers faults, but "
                          "every target stays the design's; default on)")
    bld.add_argument("--design-error-mm", type=float, default=None, metavar="MM",
                     help="the placement error (+-MM, uniform) the optimal or longest design is "
                          "made robust to at 95 %%, in [0.5, 30] (default: the pipeline's "
                          "expected error, at least 2)")
    bld.add_argument("--out", default=None, help="output folder (report.json and pictures)")
    bld.add_argument("--html", action="store_true", help="also write the Meshcat replay")
    bld.set_defaults(run=_build)

    cam = sub.add_parser("campaign", **_page("campaign"),
                         help="many seeded builds across processes")
    cam.add_argument("--trials", type=int, default=None,
                     help="seeds per design (per cell of a matrix)")
    cam.add_argument("--matrix", default=None,
                     help="FILE.yaml: trials, first_seed, designs, pipelines "
                          "(PERCEPTION+CALIBRATION), loops; every cell runs the same seeds")
    cam.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    cam.add_argument("--design", action="append", default=None,
                     help="a design to run: lab | harmonic | optimal | longest | FILE.yaml/.json "
                          "(repeat for several; default lab)")
    _scenario_options(cam)
    _pipeline_options(cam)
    cam.add_argument("--pipeline", action="append", default=None,
                     help="PERCEPTION+CALIBRATION, e.g. lab+lab (repeat for a matrix; "
                          "replaces --perception and --calibration)")
    cam.add_argument("--loop", action="append", default=None, choices=values(Loop),
                     help="closed | open (repeat for a matrix; default closed)")
    cam.add_argument("--replan", default="on", choices=values(Replan),
                     help="on | off: the closed loop's re-plan (see build --replan; a matrix "
                          "gives it per cell: replans)")
    cam.add_argument("--backend", default="pool", choices=values(Backend),
                     help="pool (local processes, default) | ray (a Ray cluster; the "
                          "optional extra: pip install 'drake_bridge[ray]')")
    cam.add_argument("--address", default=None,
                     help="with --backend ray: auto (the cluster this machine joined) or "
                          "HOST:PORT; default: a local cluster of --workers CPUs")
    cam.add_argument("--first-seed", type=int, default=None,
                     help="seed of the first trial (default 0)")
    cam.add_argument("--out", default="out/campaign", help="output folder")
    cam.add_argument("--resume", action="store_true",
                     help="keep the trials already in OUT/campaign.json; run the rest")
    cam.add_argument("--force", action="store_true",
                     help="replace the campaign already in OUT (its campaign.json is lost)")
    cam.set_defaults(run=_campaign)

    exp = sub.add_parser("export", **_page("export"),
                         help="a build's moves as a URScript program or CSV")
    exp.add_argument("--moves", required=True,
                     help="a build's moves.json (build --out) or a golden file")
    exp.add_argument("--format", default="urscript", choices=values(ExportFormat),
                     help="urscript | csv (default urscript)")
    exp.add_argument("--out", required=True, help="file to write (.script or .csv)")
    exp.add_argument("--rate-hz", type=float, default=125.0,
                     help="samples per second: the controller's rate (CB3 125, e-Series 500)")
    exp.add_argument("--speed-scale", type=float, default=1.0,
                     help="in (0, 1]: slows the whole program uniformly (default 1)")
    exp.add_argument("--suction-output", type=int, default=0,
                     help="the standard digital output switching the suction (default 0)")
    exp.add_argument("--force", action="store_true",
                     help="replace an existing --out file this command did not write")
    exp.set_defaults(run=_export)

    gold = sub.add_parser("golden", **_page("golden"),
                          help="compare the default build's plan and moves with the goldens")
    gold.add_argument("--update", action="store_true", help="rewrite the golden files")
    gold.add_argument("--dir", default=None, help="golden folder (default tests/golden)")
    gold.set_defaults(run=_golden)
    return parser


def _terminate(signum, frame):
    raise KeyboardInterrupt  # SIGTERM stops a run as Ctrl-C does: what is finished is kept


def main(argv: list[str] | None = None) -> int:
    import signal
    parser = make_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:   # --help (0), or a bad option said in one line (2)
        return int(e.code or 0)
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _terminate)
    try:
        code = args.run(args)
    except InputError as e:
        remove_empty_created()
        print(f"drake-bridge: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        # Stopping: a second Ctrl-C must not land in the interpreter's shutdown (joining a
        # campaign's pool threads), where it printed a traceback (seen on a loaded machine).
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        print("drake-bridge: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader went away (`drake-bridge design | head`): not a failure of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:
        if e.errno not in DISK_ERRORS:
            return _internal(args, e)
        # A full disk or a read-only folder is the machine's state, not our failure: one
        # line that says so (the files written whole so far are kept).
        remove_empty_created()
        where = f" ({e.filename})" if e.filename else ""
        print(f"drake-bridge: error: cannot write{where}: {os.strerror(e.errno)}",
              file=sys.stderr)
        return EXIT_USAGE
    except Exception as e:  # an internal failure: one line, never a bare traceback
        return _internal(args, e)
    return code


def _internal(args, e: BaseException) -> int:
    if args.debug:
        traceback.print_exc()
    remove_empty_created()
    message = " ".join(str(e).split())[:300]
    print(f"drake-bridge: {args.command} failed (internal error): {type(e).__name__}: "
          f"{message}" + ("" if args.debug else " (rerun with --debug for the traceback)"),
          file=sys.stderr)
    return EXIT_INTERNAL

if __name__ == "__main__":
    sys.exit(main())
