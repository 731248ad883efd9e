"""The longest bridge N sticks make: layer profiles beyond one stick per tower level.

Every profile is two mirrored towers joined by a top stick; they differ in where the
sticks that are not the towers' spine go (Paterson and Zwick's counterweights, "Overhang",
Amer. Math. Monthly 2009: weight on the back of a block lets the blocks under it reach
further):

- `spine-touching`, `spine-separated`: one stick per tower level (optimizer.py's designs).
- `top-counterweights`: the top layer holds the top stick and, on each side, a
  counterweight on the outer end of the highest tower stick; one tower level fewer.
- `stacked-counterweights`: as top-counterweights, with a second counterweight on the
  outer end of each (several counterweights); two tower levels fewer.
- `counterweight-level-k`: one stick per tower level and, at level k, a second stick
  beside the tower's on its outer side, resting on the level below; one tower level fewer.
- `bridged-counterweight`: brick bond under the top layer: the highest tower stick (the
  tip the top stick rests on) has a counterweight beside it on its outer side, both on
  the stick below, and a stick of the top stick's level rests on the two of them, beside
  the top stick; one tower level fewer. Its sticks' places depend on each other at once,
  so layer_program.py solves its offsets and forces together.

Each profile is built top-down by the stability analysis, as optimizer.py builds the
spine: every level pushed outward (bisection) as far as the structure above it, on a
virtual table, keeps the required margin, with every stage of the build order (bottom-up,
the +y tower's stick of a level first, counterweights after their level, the top stick
last) standing. The same profile built with the finished structure alone required shows
what the build order costs: a longer structure that stands when finished but not while it
is built is reported as unbuildable, with the stage that falls. The robustness requirement
is optimizer.py's (P(stand) under uniform +-error placement errors, by bisection on the
margin with the same random errors for every candidate).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from dataclasses import dataclass, field
from typing import Any

from drake_bridge.design.bridge import STICK_MM, BridgeDesign, Placement, check_stick_count
from drake_bridge.design.layer_program import TowerProfile, longest_offsets
from drake_bridge.design.optimizer import (
    cached_search,
    check_search_options,
    margin_profile,
    optimal_design_cached,
    smallest_robust,
)
from drake_bridge.design.robustness import p_stand, unit_errors
from drake_bridge.design.stability import (
    analyze_build,
    build_margin,
    find_contacts,
    stage_feasible,
)
from drake_bridge.errors import DesignError, OverlapError
from drake_bridge.jsonio import dumps

_HALF = STICK_MM / 2
_TOL = 1e-3           # mm: the bisections' resolution
_TOP_GRID = 10        # top-layer support positions tried for the top counterweights


@dataclass(frozen=True)
class Profile:
    """Where a design's sticks go: `levels` tower levels under the top layer; a
    counterweight beside the tower stick of `side_level` (0: none); counterweights in the
    top layer (`top_counterweights`), each with a second one on it (`stacked`); the
    highest tower sticks touching under the top stick or apart (`separated`)."""

    name: str
    levels: int
    side_level: int = 0
    top_counterweights: bool = False
    separated: bool = True
    stacked: bool = False
    bridged: bool = False

    def sticks(self) -> int:
        return (2 * self.levels + 1 + 2 * (self.side_level > 0)
                + 2 * self.top_counterweights + 2 * self.stacked + 2 * self.bridged)

    def tower(self) -> TowerProfile:
        """The bridged counterweight's tower for layer_program.py: levels 1 .. levels-1,
        a second stick (the counterweight) at levels-1, one at `levels` on both, the top
        stick at `levels`."""
        k = self.levels
        return TowerProfile(tuple(range(1, k)) + (k - 1, k), k)


def profiles(n_sticks: int) -> list[Profile]:
    """Every profile of n_sticks this module builds."""
    check_stick_count(n_sticks)
    n = (n_sticks - 1) // 2
    out = [Profile("spine-touching", n, separated=False), Profile("spine-separated", n)]
    if n >= 2:
        out.append(Profile("top-counterweights", n - 1, top_counterweights=True))
        # Level 1 is left out: beside a stick on the table a counterweight holds nothing up.
        out += [Profile(f"counterweight-level-{k}", n - 1, side_level=k) for k in range(2, n)]
    if n >= 3:
        out.append(Profile("stacked-counterweights", n - 2, top_counterweights=True,
                           stacked=True))
    if n >= 4:   # below that the counterweight's level is the table
        out.append(Profile("bridged-counterweight", n - 1, bridged=True))
    return out


def _placements(p: Profile, tower_top_down: list[float], w: float | None,
                stack_mm: float = 0.0) -> list[Placement]:
    """The build order of a profile whose tower sticks are at `tower_top_down` (+y offsets,
    highest first; the lowest of them on the table) and top counterweights at +-w (and,
    stacked, a second one on each, stack_mm further out)."""
    k = len(tower_top_down)
    out = []
    for i, c in enumerate(reversed(tower_top_down)):
        level = i + 1
        out += [Placement(level, c), Placement(level, -c)]
        if p.side_level and level == p.side_level - (p.levels - k):
            out += [Placement(level, c + STICK_MM), Placement(level, -c - STICK_MM)]
    if w is not None:
        out += [Placement(k + 1, w), Placement(k + 1, -w)]
        if p.stacked:
            out += [Placement(k + 2, w + stack_mm), Placement(k + 2, -w - stack_mm)]
    out.append(Placement(k + 1, 0.0))
    return out


def _stands(sticks: list[Placement], delta: float, friction: float, stages: bool) -> bool:
    sets = [sticks[: j + 1] for j in range(len(sticks))] if stages else [sticks]
    try:
        return stage_feasible(sets, [find_contacts(s) for s in sets], delta, friction)
    except OverlapError:  # two sticks of a level overlap
        return False


def _push(ok, lo: float, hi: float) -> float | None:
    """The largest x in [lo, hi] with ok(x), from the first ok point of a coarse scan up
    from lo (a counterweight's support is feasible only some way out); None if none."""
    start = next((x for x in (lo + (hi - lo) * i / 64 for i in range(65)) if ok(x)), None)
    if start is None:
        return None
    lo = start
    while hi - lo > _TOL:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def build_profile(p: Profile, deltas_top_down, friction: float = 0.0, stages: bool = True,
                  c_top: float | None = None) -> BridgeDesign | None:
    """The profile's longest design keeping margin deltas_top_down[i] while placing the
    i-th layer from the top (0: the top layer's supports), or None if none stands.
    c_top fixes the highest tower sticks' offset (top counterweights: they rest on them)."""
    deltas = list(deltas_top_down)
    if len(deltas) != p.levels:
        raise DesignError(f"{len(deltas)} margins given for {p.levels} tower levels")
    w, stack = None, 0.0
    if p.top_counterweights:
        if c_top is None:
            raise DesignError("the top counterweights need the highest tower sticks' offset")
        tower = [c_top]
        # A stacked counterweight sits on the outer end of the one under it, as far out as
        # it stands there with the top layer's margin.
        stack = _HALF - deltas[0] - _TOL if p.stacked else 0.0
        w = _push(lambda x: _stands(_placements(p, tower, x, stack), deltas[0], friction,
                                    stages),
                  STICK_MM + _TOL, c_top + _HALF)
        if w is None:
            return None
    elif p.separated:
        c = _push(lambda x: _stands(_placements(p, [x], None), deltas[0], friction, stages),
                  _HALF + _TOL, STICK_MM)
        if c is None:
            return None
        tower = [c]
    else:
        tower = [_HALF]
    for k in range(1, p.levels):
        c = tower[-1]
        nxt = _push(lambda x: _stands(_placements(p, tower + [x], w, stack), deltas[k],  # noqa: B023 (called within this iteration)
                                      friction, stages), c, c + STICK_MM)
        if nxt is None:
            return None
        tower.append(nxt)
    design = BridgeDesign(p.name, _placements(p, tower, w, stack))
    design.notes.update(profile=p.name, tower_offsets_mm=list(reversed(tower)),
                        top_counterweight_mm=w,
                        stacked_counterweight_mm=w + stack if p.stacked and w is not None
                        else None,
                        friction=friction)
    return design


def _best_top(p: Profile, deltas, friction, stages) -> BridgeDesign | None:
    """The top counterweights' profile at the best of a grid of highest-stick offsets (the
    top stick's supports from touching to as far apart as it spans: its overlap with each
    of them kept wider than twice the margin, which it loses at both ends)."""
    best = None
    hi = STICK_MM - 2 * deltas[0] - _TOL
    for i in range(_TOP_GRID):
        c_top = _HALF + deltas[0] + (hi - _HALF - deltas[0]) * i / (_TOP_GRID - 1)
        d = build_profile(p, deltas, friction, stages, c_top)
        if d is not None and (best is None or d.span_mm() > best.span_mm()):
            best = d
    return best


@functools.lru_cache(maxsize=16)
def _exact_offsets(tower: TowerProfile, friction: float, stages: bool):
    """The zero-margin offsets (every margin search warm-starts from them), once per search."""
    return longest_offsets(tower, 0.0, friction, stages)


def _bridged(p: Profile, deltas, friction, stages) -> BridgeDesign | None:
    """The bridged counterweight's longest design with margin deltas[i] at the i-th layer
    from the top, its offsets from layer_program.py (warm-started from the zero-margin
    solution), kept only if the stability analysis agrees that it stands."""
    tower = p.tower()
    # Per level, bottom first; at least the push's resolution, as the push stays that far
    # inside the edge where a contact shrinks to a point (which the analysis does not count).
    margins = [max(float(d), _TOL) for d in reversed(list(deltas))]
    exact = _exact_offsets(tower, friction, stages)
    if exact is None:
        return None
    offsets = longest_offsets(tower, margins, friction, stages, guess_mm=exact)
    if offsets is None:
        return None
    design = tower.design(offsets, p.name)
    if not _stands(design.placements, 0.0, friction, stages):
        return None
    design.notes.update(profile=p.name, tower_levels=list(tower.levels),
                        tower_offsets_mm=[float(v) for v in offsets], friction=friction)
    return design


def _design(p, deltas, friction, stages):
    if p.bridged:
        return _bridged(p, deltas, friction, stages)
    if p.top_counterweights:
        return _best_top(p, deltas, friction, stages)
    return build_profile(p, deltas, friction, stages)


def span_limit(p: Profile, friction: float = 0.0, stages: bool = True) -> float | None:
    """The profile's span with no margin at all (placed exactly: no placement error), every
    stage standing or (stages=False) only the finished structure; None if none stands.
    The same search as the robust designs' with every margin 0, so none of them is longer:
    what is left of the profile when no error has to be survived."""
    d = _design(p, [0.0] * p.levels, friction, stages)
    return None if d is None else d.span_mm()


def falling_stage(design: BridgeDesign, friction: float = 0.0) -> str:
    """The first stage of the build that cannot stand, in words ('' if every one does)."""
    analysis = analyze_build(design, friction, tol=1e-3, binding=False)
    for k, stage in enumerate(analysis.stages):
        if not stage.balanced:
            p = design.placements[k]
            return (f"stick {k + 1} (level {p.level}, {p.y_mm:+.1f} mm) cannot stand when it "
                    f"is placed")
    return ""


@dataclass
class ProfileResult:
    profile: str
    span_mm: float | None        # None: no design of this profile meets the requirement
    margin_mm: float | None
    p_stand: float | None
    buildable: bool
    reason: str = ""             # why not buildable, or why it has no design
    design: BridgeDesign | None = field(default=None, repr=False)
    limit_mm: float | None = None            # span_limit(): no margin, every stage
    limit_finished_mm: float | None = None   # no margin, the finished structure only


@dataclass
class LongestResult:
    design: BridgeDesign
    span_mm: float
    margin_mm: float
    p_stand: float
    profiles: list[ProfileResult]
    unbuildable: ProfileResult | None   # a longer structure that stands only when finished


def _robust(p, friction, error_mm, probability, units, tapers, stages, delta_tol):
    """The longest design of a profile meeting the requirement, or None."""
    best = None
    for taper in tapers if error_mm > 0 else (0.0,):
        def robust(bottom):
            design = _design(p, margin_profile(p.levels, bottom, taper), friction, stages)  # noqa: B023 (called within this iteration)
            if design is None:
                return None, 0.0
            if error_mm == 0:
                return design, 1.0 if build_margin(design, friction) >= 0 else 0.0
            return design, p_stand(design, error_mm, friction=friction, units=units, stages=stages)

        found = smallest_robust(robust, probability, max(error_mm, 1.0), delta_tol)
        if found is not None and found[0] is not None and (
                best is None or found[0].span_mm() > best[0].span_mm()):
            best = found
    return best


def _profile_results(p, spine, friction, error_mm, probability, samples, seed, tapers,
                     delta_tol, limits: dict) -> list[ProfileResult]:
    """The profile's best design (or why it has none) and the longer one that stands only
    when finished if there is one, each with the profile's span limits."""
    if not p.top_counterweights and not p.side_level and not p.bridged:
        c = spine.candidates.get("separated" if p.separated else "touching")
        span, margin, p_stand = c[:3] if c else (None, None, None)
        return [ProfileResult(p.name, span, margin, p_stand, c is not None,
                              "" if c else "no design meets the requirement",
                              spine.design if c and c[0] == spine.span_mm else None, **limits)]
    units = unit_errors(BridgeDesign("", [Placement(1, 0.0)] * p.sticks()), samples, seed)
    found = _robust(p, friction, error_mm, probability, units, tapers, True, delta_tol)
    if found is not None:
        d, ps = found
        results = [ProfileResult(p.name, d.span_mm(), build_margin(d, friction), ps, True,
                                 design=d, **limits)]
    else:
        results = [ProfileResult(p.name, None, None, None, False,
                                 "no arrangement stands while it is built", **limits)]
    finished = _robust(p, friction, error_mm, probability, units, tapers, False,
                       delta_tol)
    if finished is None:
        if not results[-1].buildable:
            results[-1].reason = "no arrangement stands even when finished"
        return results
    d, ps = finished
    why = falling_stage(d, friction)
    if why and (found is None or d.span_mm() > found[0].span_mm()):
        # Longer when only the finished structure has to stand: the build order's cost.
        results.append(ProfileResult(f"{p.name} (finished only)", d.span_mm(),
                                     build_margin(d, friction), ps, False, why, design=d,
                                     **limits))
    return results


def longest_design(*, n_sticks: int = 11, friction: float = 0.0, error_mm: float = 2.0,
                   probability: float = 0.95, samples: int = 200, seed: int = 0,
                   tapers=(0.0, 0.4, 0.8), delta_tol: float = 0.05) -> LongestResult:
    """The longest buildable design over every profile meeting P(stand | +-error_mm) >=
    probability, each profile's best, and the longest structure that would meet it only
    once finished (when it is longer than every buildable one)."""
    check_search_options(n_sticks, friction, error_mm, probability)
    spine = optimal_design_cached(n_sticks=n_sticks, friction=friction, error_mm=error_mm,
                                  probability=probability, samples=samples, seed=seed)
    results = []
    for p in profiles(n_sticks):
        limits: dict[str, Any] = dict(limit_mm=span_limit(p, friction),
                                      limit_finished_mm=span_limit(p, friction, stages=False))
        if limits["limit_finished_mm"] is None:
            # Not even placed exactly: the Monte Carlo searches would find nothing.
            results.append(ProfileResult(p.name, None, None, None, False,
                                         "no arrangement stands even when finished", **limits))
            continue
        results += _profile_results(p, spine, friction, error_mm, probability, samples, seed,
                                    tapers, delta_tol, limits)
    buildable = [r for r in results if r.buildable and r.span_mm is not None]
    best = max(buildable, key=_span)
    design = best.design if best.design is not None else spine.design
    design = BridgeDesign("longest", design.placements, design.centre_xy,
                          dict(design.notes, profile=best.profile))
    better = [r for r in results if not r.buildable and _span(r) > _span(best)]
    unbuildable = max(better, key=_span) if better else None
    assert best.margin_mm is not None and best.p_stand is not None   # buildable: measured
    return LongestResult(design, _span(best), best.margin_mm, best.p_stand, results,
                         unbuildable)


def _span(r: ProfileResult) -> float:
    """A result's span (-inf where no design of its profile meets the requirement)."""
    return -math.inf if r.span_mm is None else r.span_mm


def _placement_list(rows) -> list[Placement]:
    out = [Placement(int(r["level"]), float(r["y_mm"]), float(r.get("yaw_deg", 90.0)))
           for r in rows]
    if not all(math.isfinite(p.y_mm) and p.level >= 1 for p in out):
        raise ValueError("a cached placement is not finite")
    return out


def _to_json(r: LongestResult) -> str:
    def profile(p: ProfileResult):
        row = dataclasses.asdict(dataclasses.replace(p, design=None))
        row.pop("design")
        row["placements"] = None if p.design is None else [
            dataclasses.asdict(q) for q in p.design.placements]
        return row
    return dumps(dict(placements=[dataclasses.asdict(p) for p in r.design.placements],
                      notes=r.design.notes, span_mm=r.span_mm, margin_mm=r.margin_mm,
                      p_stand=r.p_stand, profiles=[profile(p) for p in r.profiles],
                      unbuildable=None if r.unbuildable is None else r.unbuildable.profile))


def _from_json(text: str, n_sticks: int, friction: float) -> LongestResult | None:
    """A cached result, checked as optimizer.py checks its own (recomputed span and build
    margin equal to the stored ones); None when anything is off (then it is recomputed)."""
    try:
        data = json.loads(text)
        design = BridgeDesign("longest", _placement_list(data["placements"]),
                              notes=dict(data["notes"]))
        if len(design.placements) != n_sticks or \
                abs(design.span_mm() - float(data["span_mm"])) > 1e-6 or \
                abs(build_margin(design, friction) - float(data["margin_mm"])) > 0.01:
            return None
        rows = []
        for row in data["profiles"]:
            placements = row.pop("placements")
            rows.append(ProfileResult(**row, design=None if placements is None else
                                      BridgeDesign(row["profile"],
                                                   _placement_list(placements))))
        unbuildable = next((r for r in rows if r.profile == data["unbuildable"]), None)
        return LongestResult(design, float(data["span_mm"]), float(data["margin_mm"]),
                             float(data["p_stand"]), rows, unbuildable)
    except (KeyError, TypeError, ValueError, AttributeError):
        return None


def longest_design_cached(*, n_sticks: int = 11, friction: float = 0.0, error_mm: float = 2.0,
                          probability: float = 0.95, samples: int = 200, seed: int = 0,
                          use_cache: bool = True) -> LongestResult:
    """longest_design(), remembered per user: the search over profiles takes minutes."""
    params = dict(n_sticks=n_sticks, friction=friction, error_mm=error_mm,
                  probability=probability, samples=samples, seed=seed)
    return cached_search(
        "longest", params,
        lambda: longest_design(n_sticks=n_sticks, friction=friction, error_mm=error_mm,
                               probability=probability, samples=samples, seed=seed),
        lambda path: _from_json(path.read_text(), n_sticks, friction), _to_json, use_cache,
        extra=("longest.py", "layer_program.py"))
