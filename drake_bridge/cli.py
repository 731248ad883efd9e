"""The `drake-bridge` command line.

Errors in the input (a bad scenario file, an out-of-range option) print one line naming
what is wrong and exit 2; nothing prints a traceback unless --debug is given.
"""

from __future__ import annotations

import argparse
import sys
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
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = make_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except ScenarioError as e:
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
