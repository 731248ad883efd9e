"""The longest bridge that still stands, robustly, with every stage of its build standing.

Two mirrored towers of n = (N - 1) / 2 levels joined by a centred top stick, in two
topologies: the report's (the level-n sticks touch under the top stick) and separated
level-n sticks with the top stick spanning the gap.

For a required margin delta the design is built top-down by the stability analysis itself:
each tower level is pushed outward (bisection) as far as the structure above it, standing
on a virtual table, keeps margin delta. That is the greedy recursion of the overhang
problem, computed by the linear program, so friction and end-face contacts count where they
help. The robustness requirement (P(stand) under +-e placement errors) is then met by the
smallest delta that satisfies it (bisection on delta, Monte Carlo at each step), and the
whole build is verified stage by stage.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path

from drake_bridge.cache import cache_file, cache_key, cached
from drake_bridge.design.bridge import (
    STICK_MM,
    BridgeDesign,
    Placement,
    check_stick_count,
    two_tower_design,
)
from drake_bridge.design.robustness import p_stand, unit_errors
from drake_bridge.design.stability import build_margin, find_contacts, stage_feasible
from drake_bridge.errors import DesignError, OverlapError
from drake_bridge.jsonio import dumps
from drake_bridge.outputs import write_text

TOPOLOGIES = ("touching", "separated")


def check_search_options(n_sticks: int, friction: float, error_mm: float,
                         probability: float) -> None:
    check_stick_count(n_sticks)
    if friction < 0 or not math.isfinite(friction):
        raise DesignError(f"friction must be >= 0, got {friction:g}")
    if error_mm < 0 or not math.isfinite(error_mm):
        raise DesignError(f"placement error must be >= 0 mm, got {error_mm:g}")
    if not 0 < probability < 1:
        raise DesignError(f"required probability must be in (0, 1), got {probability:g}")


def _structure_above(offsets_top_down: list[float]) -> list[Placement]:
    """The top stick and the tower levels given so far (top level first), re-levelled so that
    the lowest given level stands on the (virtual) table."""
    k = len(offsets_top_down)
    sticks = []
    for i, c in enumerate(reversed(offsets_top_down)):  # lowest given level first
        sticks += [Placement(i + 1, c), Placement(i + 1, -c)]
    sticks.append(Placement(k + 1, 0.0))
    return sticks


def _push_out(offsets_top_down, lo, hi, delta, friction, tol) -> float:
    """The largest offset in [lo, hi] for the next level down keeping margin delta above it."""
    def ok(c):  # margin >= delta  <=>  balanced with every interval shrunk by delta
        sticks = _structure_above(offsets_top_down + [c])
        try:
            return stage_feasible([sticks], [find_contacts(sticks)], delta, friction)
        except OverlapError:  # sticks of one level overlap
            return False
    if not ok(lo):
        return lo
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


def greedy_design(n_sticks: int, topology: str, delta, friction: float = 0.0,
                  tol: float = 1e-3) -> BridgeDesign:
    """The longest two-tower design of the topology whose structure keeps margin delta.

    `delta` (mm) is one margin for every level, or one per level from the top down (the
    margin kept while placing that level: index 0 is the top stick's supports).
    """
    if topology not in TOPOLOGIES:
        raise DesignError(f"topology must be one of {', '.join(TOPOLOGIES)}, got {topology!r}")
    levels = (n_sticks - 1) // 2
    deltas = [float(delta)] * levels if isinstance(delta, (int, float)) else list(delta)
    if len(deltas) != levels:
        raise DesignError(f"{len(deltas)} margins given for {levels} tower levels")
    half = STICK_MM / 2
    if topology == "touching":
        top_offsets = [half]
    else:
        # The level-n sticks as far apart as the top stick's two supports allow.
        top_offsets = [_push_out([], half + tol, STICK_MM, deltas[0], friction, tol)]
    for k in range(1, levels):
        c = top_offsets[-1]
        top_offsets.append(_push_out(top_offsets, c, c + STICK_MM, deltas[k], friction, tol))
    offsets_bottom_first = list(reversed(top_offsets))
    design = two_tower_design(f"optimal-{topology}", offsets_bottom_first)
    design.notes.update(topology=topology, delta_mm=delta, friction=friction)
    return design


@dataclass
class OptimalResult:
    design: BridgeDesign
    span_mm: float
    margin_mm: float
    p_stand: float
    candidates: dict  # topology -> (span_mm, margin_mm, p_stand, margins top-down)


def margin_profile(levels: int, bottom: float, taper: float) -> list[float]:
    """Per-level margins, top level first: `bottom` at the lowest level, growing linearly by
    `taper` toward the top. Errors average out over the many sticks a low level carries,
    so the upper levels need more room than the lower ones."""
    if levels == 1:
        return [bottom + taper]
    return [bottom + taper * (levels - 1 - k) / (levels - 1) for k in range(levels)]


def optimal_design(*, n_sticks: int = 11, friction: float = 0.0, error_mm: float = 2.0,
                   probability: float = 0.95, topologies=TOPOLOGIES, samples: int = 200,
                   seed: int = 0, tapers=(0.0, 0.4, 0.8), delta_tol: float = 0.05) -> OptimalResult:
    """The longest buildable design meeting P(stand | +-error_mm) >= probability.

    For each topology and margin taper, the smallest bottom margin meeting the requirement
    is found by bisection (the same random placement errors for every candidate, so the
    comparison is fair); the longest candidate wins.
    """
    check_search_options(n_sticks, friction, error_mm, probability)
    levels = (n_sticks - 1) // 2
    units = unit_errors(two_tower_design("", [0.0] * levels), samples, seed)
    candidates: dict = {}
    best = None
    for topology in topologies:
        for taper in tapers if error_mm > 0 else (0.0,):
            def robust(bottom):
                margins = margin_profile(levels, bottom, taper)  # noqa: B023 (called within this iteration)
                design = greedy_design(n_sticks, topology, margins, friction)  # noqa: B023 (called within this iteration)
                if error_mm == 0:
                    return design, 1.0 if build_margin(design, friction) >= 0 else 0.0
                return design, p_stand(design, error_mm, friction=friction, units=units)

            found = smallest_robust(robust, probability, max(error_mm, 1.0), delta_tol)
            if found is None:
                continue
            design, p = found
            margin = build_margin(design, friction)
            if margin < 0:
                continue  # an intermediate stage cannot stand: not buildable
            key = topology
            if key not in candidates or design.span_mm() > candidates[key][0]:
                candidates[key] = (design.span_mm(), margin, p, design.notes["delta_mm"])
            if best is None or design.span_mm() > best[0].span_mm():
                best = (design, p, margin)
    if best is None:
        raise DesignError("no design meets the robustness requirement")
    design, p, margin = best
    design.name = "optimal"
    return OptimalResult(design, design.span_mm(), margin, p, candidates)


def smallest_robust(robust, probability, start, tol):
    """Bisection for the smallest margin whose design meets the probability."""
    lo, hi = 0.0, start
    design, p = robust(lo)
    if p >= probability:
        return design, p
    while True:
        design, p = robust(hi)
        if p >= probability:
            break
        if hi > STICK_MM / 4:
            return None
        lo, hi = hi, 2 * hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        d_mid, p_mid = robust(mid)
        if p_mid >= probability:
            hi, design, p = mid, d_mid, p_mid
        else:
            lo = mid
    return design, p


def design_cache_file(params: dict, kind: str = "optimal", extra=()) -> Path:
    """The per-user cache file (cache.py) of a searched design, keyed by its parameters and
    by the code that computes it (a change to the analysis invalidates every cached
    design)."""
    here = Path(__file__).parent
    return cache_file(kind, cache_key(params, [
        here / f for f in ("bridge.py", "stability.py", "robustness.py", "optimizer.py",
                           *extra)]))


def _load_cached(path: Path, n_sticks: int, friction: float) -> OptimalResult | None:
    """A cached optimal design, checked: the right number of finite placements whose span
    and build margin, recomputed, are the ones stored (a hand-edited or corrupt entry is
    None, and the caller recomputes it)."""
    try:
        data = json.loads(path.read_text())
        placements = [Placement(int(p["level"]), float(p["y_mm"]), float(p.get("yaw_deg", 90.0)))
                      for p in data["placements"]]
        if not isinstance(data["notes"], dict):
            return None
        design = BridgeDesign("optimal", placements, notes=dict(data["notes"]))
        numbers = [float(data[k]) for k in ("span_mm", "margin_mm", "p_stand")]
        if len(placements) != n_sticks or not all(map(math.isfinite, numbers)) or \
                not all(math.isfinite(p.y_mm) and p.level >= 1 for p in placements):
            return None
        if abs(design.span_mm() - numbers[0]) > 1e-6 or \
                abs(build_margin(design, friction) - numbers[1]) > 0.01:
            return None
        return OptimalResult(design, numbers[0], numbers[1], numbers[2], data["candidates"])
    except (OSError, KeyError, TypeError, ValueError, AttributeError):
        return None


def cached_search(kind: str, params: dict, compute, load, dump, use_cache: bool = True,
                  extra=()):
    """compute(), remembered per user (cache.py) in a file keyed by `params` and the code
    (design_cache_file): load(path) gives the cached result or None (checked, corrupt:
    recomputed), dump(result) its text."""
    return cached(design_cache_file(params, kind, extra), compute, load,
                  lambda result, path: write_text(path, dump(result)), use_cache=use_cache)


def optimal_design_cached(*, n_sticks: int = 11, friction: float = 0.0, error_mm: float = 2.0,
                          probability: float = 0.95, samples: int = 200, seed: int = 0,
                          use_cache: bool = True) -> OptimalResult:
    """optimal_design(), remembered per user: the search takes tens of seconds."""
    params = dict(n_sticks=n_sticks, friction=friction, error_mm=error_mm,
                  probability=probability, samples=samples, seed=seed)
    return cached_search(
        "optimal", params,
        lambda: optimal_design(n_sticks=n_sticks, friction=friction, error_mm=error_mm,
                               probability=probability, samples=samples, seed=seed),
        lambda path: _load_cached(path, n_sticks, friction),
        lambda result: dumps(dict(
            placements=[dataclasses.asdict(p) for p in result.design.placements],
            notes=result.design.notes, span_mm=result.span_mm, margin_mm=result.margin_mm,
            p_stand=result.p_stand, candidates=result.candidates)),
        use_cache)
