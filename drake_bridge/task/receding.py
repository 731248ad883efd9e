"""Receding-horizon design: the rest of the bridge re-optimized on where the sticks really are.

After each placement the planner measures (camera) where the stick landed. The built part
of the bridge is then what was measured, and the stability analysis predicts the margin
of every remaining stage. `next_target` is the one-step answer: the next placement at its
designed offset, or shifted (the smallest shift of up to 3 mm that restores the required
margin, else the one with the most margin). `reoptimize` is the receding horizon: all the
remaining placements' offsets are searched together (from that one-step answer) for a
completion whose every stage keeps the required margin and whose span is as long as
that allows, up to the design's (only the bottom level makes the span). Only the next placement
is committed; the rest are re-optimized after the next measurement. The required margin
follows the pipeline: a stage with margin d stands with its supports' load moved by d,
so d must cover how far the pipeline may place a stick from its target. A best predicted
margin below zero is a predicted collapse: the build stops there rather than run into it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drake_bridge import lab
from drake_bridge.design.bridge import STICK_MM, BridgeDesign, Placement
from drake_bridge.design.stability import build_margin
from drake_bridge.errors import OverlapError

SHIFTS_MM = (0.0, -1.0, 1.0, -2.0, 2.0, -3.0, 3.0)  # smallest first
REQUIRED_MARGIN_MM = 1.0  # what the camera's error (< 1 mm) can take away


@dataclass(frozen=True)
class MeasuredStick:
    """A placed stick as the camera saw it: its placement, level and world pose, and the
    world y it was aimed at (nan: not known)."""

    placement: int
    level: int
    x: float
    y: float
    yaw_deg: float
    aimed_y: float = math.nan


def measured_placements(design: BridgeDesign, built: list[MeasuredStick],
                        deadband_mm: float = 0.0) -> list[Placement]:
    """The built sticks as placements of the design's 2-D model (offset along the axis).

    A stick seen within `deadband_mm` of where it was aimed is taken to lie where it was
    aimed: where the camera errs more at the site than the arm places (regrasping with the
    lab's calibration: sticks land within ~1 mm of one common offset, the camera sees them
    up to its expected error off, 16 mm), a measured deviation inside the camera's own
    error is not evidence, and acting on it would move the rest by the camera's error.

    Two sticks of one level measured into each other (the camera's error on sticks that
    touch end to end: a fraction of a millimetre for the full calibration, several for a
    bumped camera or the lab's) are moved apart to touching, each by half the overlap:
    solid sticks cannot overlap, and the 2-D model rejects overlaps (a rejected build
    would be taken for a collapse)."""
    hy = design.centre_xy[1]

    def y_of(b):
        if deadband_mm > 0.0 and abs(1000 * (b.y - b.aimed_y)) <= deadband_mm:
            return b.aimed_y
        return b.y
    out = [Placement(b.level, 1000 * (y_of(b) - hy), design.placements[b.placement].yaw_deg)
           for b in built]
    for i, a in enumerate(out):
        for j in range(i):
            b = out[j]
            overlap = STICK_MM - abs(a.y_mm - b.y_mm)
            if a.level == b.level and overlap > 0:
                sign = 1.0 if a.y_mm >= b.y_mm else -1.0
                out[i] = Placement(a.level, a.y_mm + sign * overlap / 2, a.yaw_deg)
                out[j] = Placement(b.level, b.y_mm - sign * overlap / 2, b.yaw_deg)
                a = out[i]
    return out


@dataclass(frozen=True)
class NextTarget:
    placement: Placement
    shift_mm: float
    predicted_margin_mm: float
    design_margin_mm: float       # the same prediction with the design's own offset

    @property
    def collapse_predicted(self) -> bool:
        return not self.predicted_margin_mm >= 0.0


def _remaining_margin(prefix, candidate, rest, friction) -> float:
    sticks = prefix + [candidate] + rest
    stages = [sticks[:k + 1] for k in range(len(prefix), len(sticks))]
    try:
        return build_margin(stages, friction)
    except OverlapError:  # the shift makes two sticks of a level overlap
        return -math.inf


def remaining_indices(design: BridgeDesign, built: list[MeasuredStick], index: int) -> list[int]:
    """The placements from `index` on that are not built, in the design's order: all of
    them, but after towers that fell are rebuilt (the sticks still standing keep their
    places, and the fallen ones are placed again around them)."""
    done = {b.placement for b in built}
    return [j for j in range(index, len(design.placements)) if j not in done]


def next_target(design: BridgeDesign, built: list[MeasuredStick], index: int,
                friction: float = 0.0,
                required_margin_mm: float = REQUIRED_MARGIN_MM,
                deadband_mm: float = 0.0) -> NextTarget:
    """Placement `index` re-solved on the measured build (see the module docstring;
    `deadband_mm`: measured_placements)."""
    prefix = measured_placements(design, built, deadband_mm)
    planned = design.placements[index]
    rest = [design.placements[j] for j in remaining_indices(design, built, index)[1:]]
    best = None
    design_margin = math.nan
    for shift in SHIFTS_MM:
        candidate = Placement(planned.level, planned.y_mm + shift, planned.yaw_deg)
        margin = _remaining_margin(prefix, candidate, rest, friction)
        if shift == 0.0:
            design_margin = margin
        if best is None or margin > best[1]:
            best = (candidate, margin, shift)
        if margin >= required_margin_mm:
            return NextTarget(candidate, shift, margin, design_margin)
    assert best is not None   # the loop tries the design's own offset at least
    return NextTarget(best[0], best[2], best[1], design_margin)


@dataclass(frozen=True)
class Completion:
    """The remaining placements (from `index` on) re-optimized on the measured build."""

    index: int
    placements: tuple[Placement, ...]
    margin_mm: float          # the least margin over the remaining stages
    span_mm: float            # the bridge's span with them (nan while one bottom stick is down)
    required_margin_mm: float
    prefix_y_mm: tuple[float, ...]   # the measured build it was solved on
    design_margin_mm: float   # the remaining stages' margin at the design's own offsets
    evaluations: int          # stability analyses the search ran
    indices: tuple[int, ...] = ()   # the design's placements `placements` are, in order

    @property
    def robust(self) -> bool:
        return self.margin_mm >= self.required_margin_mm

    @property
    def collapse_predicted(self) -> bool:
        return not self.margin_mm >= 0.0

    @property
    def next(self) -> Placement:
        return self.placements[0]

    def shift_mm(self, design: BridgeDesign) -> float:
        return self.next.y_mm - design.placements[self.index].y_mm


def _span_mm(sticks: list[Placement]) -> float:
    bottom = [p.y_mm for p in sticks if p.level == 1]
    return max(bottom) - min(bottom) + STICK_MM if len(bottom) >= 2 else math.nan


SEARCH_STEPS_MM = (4.0, 2.0, 1.0, 0.5)
MAX_EVALUATIONS = 300   # ~2-4 s of stability analyses, only where the build went wrong


def reoptimize(design: BridgeDesign, built: list[MeasuredStick], index: int,
               friction: float = 0.0, required_margin_mm: float = REQUIRED_MARGIN_MM,
               search: bool = True, max_evaluations: int = MAX_EVALUATIONS,
               deadband_mm: float = 0.0) -> Completion:
    """The remaining placements from `index` on, re-optimized on the measured build.

    Starts from `next_target`'s answer (so it is never worse than the one-step shift) and
    searches all remaining offsets by compass search (steps SEARCH_STEPS_MM, each offset
    moved both ways, a move kept when it improves, in this order: the least remaining
    margin up to the required one; then the span, up to the design's (the design is the
    ambition: a margin spent on more span is not spent on the errors to come); then the
    distance from the design's own offsets, so that nothing moves without a reason). The
    levels and the build order are the design's. `search=False` keeps the design's own
    offsets (the open loop: nothing measured, nothing to answer); its margins are reported.
    `deadband_mm`: measured_placements."""
    prefix = measured_placements(design, built, deadband_mm)
    indices = remaining_indices(design, built, index)
    rest = [design.placements[j] for j in indices]
    one_step = next_target(design, built, index, friction, required_margin_mm, deadband_mm)
    x = [one_step.placement.y_mm if search else rest[0].y_mm] + [p.y_mm for p in rest[1:]]
    goal_span = design.span_mm()
    evaluations = 0

    def sticks(ys):
        return prefix + [Placement(p.level, y, p.yaw_deg) for p, y in zip(rest, ys)]

    def key(ys):
        nonlocal evaluations
        evaluations += 1
        all_sticks = sticks(ys)
        margin = _remaining_margin(prefix, all_sticks[len(prefix)],
                                   all_sticks[len(prefix) + 1:], friction)
        span = _span_mm(all_sticks)
        return (min(margin, required_margin_mm),
                min(span - goal_span, 0.0) if math.isfinite(span) else 0.0,
                -sum(abs(y - p.y_mm) for y, p in zip(ys, rest))), margin

    best, margin = key(x)
    done = best[0] >= required_margin_mm and best[1] > -0.5
    for step in SEARCH_STEPS_MM if search and not done else ():
        improved = True
        while improved and evaluations < max_evaluations:
            improved = False
            for j in range(len(x)):
                for sign in (1.0, -1.0):
                    trial = list(x)
                    trial[j] += sign * step
                    k, m = key(trial)
                    if k > best:
                        x, best, margin, improved = trial, k, m, True
                        break
    placed = sticks(x)[len(prefix):]
    return Completion(index, tuple(placed), margin, _span_mm(prefix + placed),
                      required_margin_mm, tuple(p.y_mm for p in prefix),
                      one_step.design_margin_mm, evaluations, tuple(indices))


def target_pose(design: BridgeDesign, placement: Placement) -> tuple[float, float, float, float]:
    """(x, y, z, yaw rad) of a placement's stick centre in the world."""
    hx, hy = design.centre_xy
    return (hx, hy + placement.y_mm / 1000, (placement.level - 0.5) * lab.STICK_HEIGHT,
            math.radians(placement.yaw_deg))
