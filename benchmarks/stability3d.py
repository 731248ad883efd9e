"""How fast the 3-D static-stability analysis is, against the 2-D one in the same process.

    python benchmarks/stability3d.py [--repeat N]

For every stage of the built-in designs (harmonic, lab, optimal; 11 sticks, frictionless
and with friction 0.5): the median time of one balance solve (one feasibility program,
what the margin's bisection repeats) and of one stage's margin, 3-D and 2-D, printed with
their ratio (this machine's speed varies hour to hour: compare within one run). The issue's
target is a median solve per stage of at most 5 ms.
"""

from __future__ import annotations

import argparse
import statistics
import time

from drake_bridge.design import get_design
from drake_bridge.design.stability import analyze, stage_feasible
from drake_bridge.design.stability import find_contacts as contacts_2d
from drake_bridge.design.stability3d import balanced, blocks_of, find_contacts, stage_margin


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="timings per stage (median)")
    args = parser.parse_args()
    for friction in (0.0, 0.5):
        rows = [_stage_times(stage, friction, args.repeat)
                for name in ("harmonic", "lab", "optimal") for stage in get_design(name).stages()]
        solve3, solve2, margin3, margin2 = (statistics.median(r[k] for r in rows)
                                            for k in range(4))
        print(f"friction {friction}: {len(rows)} stages; median solve 3-D {1000 * solve3:.2f} "
              f"ms, 2-D {1000 * solve2:.2f} ms ({solve3 / solve2:.1f}x); median stage margin "
              f"3-D {1000 * margin3:.1f} ms, 2-D {1000 * margin2:.1f} ms "
              f"({margin3 / margin2:.1f}x)")


def _stage_times(stage, friction: float, repeat: int) -> tuple[float, float, float, float]:
    """One stage: a solve 3-D and 2-D (median of `repeat`), its margin 3-D and 2-D."""
    blocks = blocks_of(stage)
    c3, c2 = find_contacts(blocks), contacts_2d(stage)
    return (median_time(lambda: balanced(blocks, c3, 0.0, friction), repeat),
            median_time(lambda: stage_feasible([stage], [c2], 0.0, friction), repeat),
            median_time(lambda: stage_margin(blocks, friction), 1),
            median_time(lambda: analyze(stage, friction, binding=False), 1))

if __name__ == "__main__":
    main()
