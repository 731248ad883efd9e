"""The `drake-bridge` command line.

Errors in the input (a bad scenario file, an out-of-range option) print one line naming
what is wrong and exit 2; nothing prints a traceback unless --debug is given.
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback

from drake_bridge.scenario import ScenarioError, load_scenario


def _snapshot(args) -> int:
    from drake_bridge.snapshot import run_snapshot

    scenario = load_scenario(args.scenario)
    result = run_snapshot(scenario, args.out, html=args.html)
    print(f"snapshot: wrote {result.camera_png}"
          + (f" and {result.replay_html}" if result.replay_html else "")
          + f" (simulated {result.sim_time_s:.2f} s)")
    return 0


def _design(args) -> int:
    import json

    from drake_bridge.design.report import design_report, format_report

    try:
        report = design_report(args.design, args.sticks, args.friction, args.error_mm,
                               args.samples)
    except ValueError as e:
        raise UsageError(str(e)) from None
    analysis = report.pop("_analysis")
    if args.plot:
        from drake_bridge.design.plot import plot_side_view
        plot_side_view(analysis.final, args.plot,
                       f"{report['design']}: span {report['span_mm']:.1f} mm, margin "
                       f"{report['margin_mm']:.2f} mm (binding contacts in red)")
    print(json.dumps(report, indent=2) if args.json else format_report(report))
    if args.plot and not args.json:
        print(f"plot    {args.plot}")
    return 0


def _golden(args) -> int:
    from pathlib import Path

    from drake_bridge.motion.golden import GOLDEN_DIR, compare_with_golden, write_golden

    directory = Path(args.dir) if args.dir else GOLDEN_DIR
    if args.update:
        print(f"golden: wrote {write_golden(directory)} (review the diff before committing)")
        return 0
    problems = compare_with_golden(directory)
    for p in problems:
        print(f"golden: {p}")
    print("golden: the plan matches the goldens" if not problems else
          f"golden: {len(problems)} differences (drake-bridge golden --update to accept)")
    return 0 if not problems else 1


def _perceive(args) -> int:
    from drake_bridge.perception.detection import METHODS
    from drake_bridge.perception.job import run_perceive

    if args.method not in METHODS:
        raise UsageError(f"--method must be one of {', '.join(METHODS)}; got {args.method!r}")
    _calibration_kind(args.calibration)
    scenario = _scenario_of(args)
    try:
        r = run_perceive(scenario, args.out, args.method, args.calibration,
                         args.calibration_file)
    except ValueError as e:  # a bad calibration file, a calibration that failed
        raise UsageError(str(e)) from None
    print(f"perceive: {r.resolved} of {r.found} sticks resolved ({r.truth} on the table; "
          f"missed {r.missed}, false {r.false}); position error p50 {r.position_mm_p50_max[0]:.2f}"
          f" / max {r.position_mm_p50_max[1]:.2f} mm, yaw p50 {r.yaw_deg_p50_max[0]:.2f} / max "
          f"{r.yaw_deg_p50_max[1]:.2f} deg")
    print(f"perceive: wrote {r.detections_json} and {r.overlay_png}")
    return 0


def _calibrate(args) -> int:
    from drake_bridge.perception.calibration import calibrate, save_calibration

    result = calibrate(load_scenario(args.scenario), _calibration_kind(args.calibration))
    path = save_calibration(result, args.out)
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


def _design_name(name: str) -> str:
    from drake_bridge.design import DESIGNS

    if name not in DESIGNS:
        raise UsageError(f"--design must be one of {', '.join(DESIGNS)}; got {name!r}")
    return name


def _build(args) -> int:
    from drake_bridge.task.build import run_build

    design = _design_name(args.design)
    if args.html and not args.out:
        raise UsageError("--html needs --out (the folder replay.html is written to)")
    scenario = _scenario_of(args)
    t0 = time.perf_counter()

    def progress(line: str) -> None:
        print(f"build [{time.perf_counter() - t0:5.0f} s wall] {line}", flush=True)

    report = run_build(scenario, design, args.seed, None, args.out, args.html, progress)
    print(f"build: {report.outcome_line()}")
    if args.out:
        print(f"build: wrote {', '.join(sorted(report.files.values()))}")
    return 0


def _campaign(args) -> int:
    from drake_bridge.task.campaign import run_campaign

    designs = [_design_name(d) for d in args.design]
    if args.trials < 1:
        raise UsageError(f"--trials must be >= 1, got {args.trials}")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be >= 1, got {args.workers}")
    load_scenario(args.scenario)  # a bad scenario is reported before any worker starts
    data = run_campaign(args.trials, designs, args.workers, args.out, args.scenario,
                        args.first_seed, resume=args.resume)
    if not data["complete"]:
        print(f"campaign: incomplete: {data['trials_done']} of "
              f"{args.trials * len(designs)} trials")
    for name, s in data["designs"].items():
        median = s["span_mm"]["median"]
        print(f"campaign: {name}: {s['stood']}/{s['trials']} built and standing "
              f"({100 * s['success_rate']:.0f} %), median span "
              + (f"{median:.1f} mm" if median is not None else "-")
              + "".join(f"; {k} x{v['count']} (seeds {v['seeds'][:5]})"
                        for k, v in s["failures"].items()))
    print(f"campaign: wrote {args.out}/campaign.json and {args.out}/campaign.png")
    return 0


class UsageError(ValueError):
    """A bad option value: reported like a bad scenario (one line, exit 2)."""


def _scenario_options(parser, seed: bool = False) -> None:
    parser.add_argument("--scenario", default=None,
                        help="scenario YAML (default: the built-in default scenario)")
    if seed:
        parser.add_argument("--seed", type=int, default=None,
                            help="a seeded random stick layout and lens noise instead of the "
                                 "scenario's layout (the same seed gives the same run)")


def _scenario_of(args):
    """The scenario of --scenario, with --seed's random layout if given."""
    scenario = load_scenario(args.scenario)
    if getattr(args, "seed", None) is not None:
        if args.seed < 0:
            raise UsageError(f"--seed must be >= 0, got {args.seed}")
        from drake_bridge.perception.job import with_seed
        scenario = with_seed(scenario, args.seed)
    return scenario


def _calibration_kind(kind: str) -> str:
    from drake_bridge.perception.calibration import KINDS

    if kind not in KINDS:
        raise UsageError(f"--calibration must be one of {', '.join(KINDS)}; got {kind!r}")
    return kind


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="drake-bridge", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)

    snap = sub.add_parser("snapshot", help="render the scenario's overhead camera view")
    snap.add_argument("--scenario", default=None,
                      help="scenario YAML (default: the built-in default scenario)")
    snap.add_argument("--out", required=True, help="output folder")
    snap.add_argument("--html", action="store_true",
                      help="also write a self-contained Meshcat replay (replay.html)")
    snap.set_defaults(run=_snapshot)

    des = sub.add_parser("design", help="a bridge design: stages, span, margin, robustness")
    des.add_argument("--design", default="lab", help="harmonic | lab | optimal (default lab)")
    des.add_argument("--sticks", type=int, default=11, help="number of sticks (odd, >= 3)")
    des.add_argument("--friction", type=float, default=0.0, help="Coulomb friction coefficient")
    des.add_argument("--error-mm", type=float, default=2.0,
                     help="placement error bound for the robustness estimate (mm)")
    des.add_argument("--samples", type=int, default=200, help="Monte Carlo samples")
    des.add_argument("--json", action="store_true", help="print JSON")
    des.add_argument("--plot", default=None, help="write a side view with contact forces (PNG)")
    des.set_defaults(run=_design)

    per = sub.add_parser("perceive", help="detect the sticks in one camera frame")
    _scenario_options(per, seed=True)
    per.add_argument("--method", default="robust", help="robust | lab (default robust)")
    per.add_argument("--calibration", default="full", help="full | lab (default full)")
    per.add_argument("--calibration-file", default=None,
                     help="use this saved calibration (drake-bridge calibrate) instead")
    per.add_argument("--out", required=True, help="output folder")
    per.set_defaults(run=_perceive)

    cal = sub.add_parser("calibrate", help="calibrate the scenario's camera, save to a file")
    _scenario_options(cal)
    cal.add_argument("--calibration", default="full", help="full | lab (default full)")
    cal.add_argument("--out", required=True, help="calibration file to write (JSON)")
    cal.set_defaults(run=_calibrate)

    bld = sub.add_parser("build", help="the whole lab: perceive, plan, pick, stack, measure")
    _scenario_options(bld, seed=True)
    bld.add_argument("--design", default="lab", help="lab | harmonic | optimal (default lab)")
    bld.add_argument("--out", default=None, help="output folder (report.json and pictures)")
    bld.add_argument("--html", action="store_true", help="also write the Meshcat replay")
    bld.set_defaults(run=_build)

    cam = sub.add_parser("campaign", help="many seeded builds across processes")
    cam.add_argument("--trials", type=int, required=True, help="seeds per design")
    cam.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    cam.add_argument("--design", action="append", default=None,
                     help="a design to run (repeat for several; default lab)")
    _scenario_options(cam)
    cam.add_argument("--first-seed", type=int, default=0, help="seed of the first trial")
    cam.add_argument("--out", default="out/campaign", help="output folder")
    cam.add_argument("--resume", action="store_true",
                     help="keep the trials already in OUT/campaign.json; run the rest")
    cam.set_defaults(run=_campaign)

    gold = sub.add_parser("golden", help="compare the default build's plan with the goldens")
    gold.add_argument("--update", action="store_true", help="rewrite the golden files")
    gold.add_argument("--dir", default=None, help="golden folder (default tests/golden)")
    gold.set_defaults(run=_golden)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    if getattr(args, "command", None) == "campaign" and args.design is None:
        args.design = ["lab"]
    try:
        return args.run(args)
    except (ScenarioError, UsageError) as e:
        print(f"drake-bridge: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("drake-bridge: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # report, never a bare traceback
        if args.debug:
            traceback.print_exc()
        print(f"drake-bridge: {args.command} failed: {type(e).__name__}: {e}"
              + ("" if args.debug else " (rerun with --debug for the traceback)"),
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
