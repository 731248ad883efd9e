"""Every layer profile of a tower of N sticks, placed exactly: how long can it be?

    python benchmarks/layer_profiles.py [--sticks-per-tower M] [--per-level K]
                                        [--friction MU]

For each way of putting M tower sticks on levels (one on the table, at most K per level,
the sticks of adjacent levels touching), each level of the top stick and each build order
(the sticks of a level placed in either order), design/layer_program.py's longest offsets
with a margin of 0.001 mm (the push's resolution), with every stage standing and with only
the finished bridge required; each result is kept only if the stability analysis agrees.
Printed: the span of each (mm, "-" if none stands) and which order it needs. This is the
search behind the README's list of profiles: which ones longest.py builds with the
robustness requirement.
"""

from __future__ import annotations

import argparse
import itertools

from drake_bridge.design.layer_program import TowerProfile, longest_offsets
from drake_bridge.design.stability import analyze_build
from drake_bridge.errors import DesignError

MARGIN_MM = 1e-3


def tower_levels(m: int, per_level: int):
    """Every nondecreasing level list of m sticks: one on the table, steps of 0 or 1."""
    def grow(levels):
        if len(levels) == m:
            yield tuple(levels)
            return
        for nxt in (levels[-1], levels[-1] + 1):
            if nxt > 1 and levels.count(nxt) < per_level:
                yield from grow(levels + [nxt])
    yield from grow([1])


def orders(levels):
    """Build orders: level by level, a level's sticks in every order."""
    groups = [[i for i, lv in enumerate(levels) if lv == k] for k in sorted(set(levels))]
    for perm in itertools.product(*(itertools.permutations(g) for g in groups)):
        yield tuple(i for g in perm for i in g)


def longest(profile: TowerProfile, friction: float, stages: bool) -> float | None:
    offsets = longest_offsets(profile, MARGIN_MM, friction, stages)
    if offsets is None:
        return None
    analysis = analyze_build(profile.design(offsets), friction, binding=False)
    ok = analysis.buildable if stages else analysis.final.balanced
    return 2 * offsets[0] + 75.0 if ok else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sticks-per-tower", type=int, default=5)
    ap.add_argument("--per-level", type=int, default=2)
    ap.add_argument("--friction", type=float, default=0.0)
    args = ap.parse_args()
    print(f"{'tower levels':<18} {'top':>3}  {'built (mm)':>10}  {'order':<16} {'finished (mm)':>13}")
    for levels in tower_levels(args.sticks_per_tower, args.per_level):
        for top in range(2, max(levels) + 2):
            try:
                TowerProfile(levels, top).check()
            except DesignError:
                continue
            built = [(longest(TowerProfile(levels, top, o), args.friction, True), o)
                     for o in orders(levels)]
            best = max(((s, o) for s, o in built if s is not None), default=(None, None))
            finished = longest(TowerProfile(levels, top), args.friction, False)
            fmt = (lambda v: "-" if v is None else f"{v:.1f}")
            print(f"{str(levels):<18} {top:>3}  {fmt(best[0]):>10}  "
                  f"{'-' if best[1] is None else str(best[1]):<16} {fmt(finished):>13}",
                  flush=True)


if __name__ == "__main__":
    main()
