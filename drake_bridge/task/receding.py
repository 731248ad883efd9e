"""Receding-horizon design: the next placement re-solved from where the sticks really are.

After each placement the planner measures (camera) where the stick landed. The built part
of the bridge is then what was measured, and the stability analysis predicts the margin
of every remaining stage with the next placement at its designed offset. If that margin
is below the required one, the next placement is shifted (the smallest shift of up to
3 mm that restores it, else the one with the most margin): the span is kept wherever
the physics allows. Only the next placement is committed; the ones after it are
re-solved in turn. A best predicted margin below zero is a predicted collapse: the build
stops there rather than run into it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drake_bridge.design.bridge import STICK_MM, BridgeDesign, Placement
from drake_bridge.design.stability import build_margin

SHIFTS_MM = (0.0, -1.0, 1.0, -2.0, 2.0, -3.0, 3.0)  # smallest first
REQUIRED_MARGIN_MM = 1.0  # what the camera's error (< 1 mm) can take away
MEASURED_OVERLAP_MM = 2.0  # an overlap this small between measured sticks is touching


@dataclass(frozen=True)
class MeasuredStick:
    """A placed stick as the camera saw it: its placement, level and world pose."""

    placement: int
    level: int
    x: float
    y: float
    yaw_deg: float


def measured_placements(design: BridgeDesign, built: list[MeasuredStick]) -> list[Placement]:
    """The built sticks as placements of the design's 2-D model (offset along the axis).

    Two sticks of one level measured a fraction of a millimetre into each other (the
    camera's error on sticks that touch end to end) are moved apart to touching: solid
    sticks cannot overlap, and the 2-D model rejects overlaps."""
    hy = design.centre_xy[1]
    out = [Placement(b.level, 1000 * (b.y - hy), design.placements[b.placement].yaw_deg)
           for b in built]
    for i, a in enumerate(out):
        for j in range(i):
            b = out[j]
            overlap = STICK_MM - abs(a.y_mm - b.y_mm)
            if a.level == b.level and 0 < overlap <= MEASURED_OVERLAP_MM:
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
    except ValueError:  # the shift makes two sticks of a level overlap
        return -math.inf


def next_target(design: BridgeDesign, built: list[MeasuredStick], index: int,
                friction: float = 0.0,
                required_margin_mm: float = REQUIRED_MARGIN_MM) -> NextTarget:
    """Placement `index` re-solved on the measured build (see the module docstring)."""
    prefix = measured_placements(design, built)
    planned = design.placements[index]
    rest = design.placements[index + 1:]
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
    return NextTarget(best[0], best[2], best[1], design_margin)


def target_pose(design: BridgeDesign, placement: Placement) -> tuple[float, float, float, float]:
    """(x, y, z, yaw rad) of a placement's stick centre in the world."""
    hx, hy = design.centre_xy
    from drake_bridge import lab
    return (hx, hy + placement.y_mm / 1000, (placement.level - 0.5) * lab.STICK_HEIGHT,
            math.radians(placement.yaw_deg))
