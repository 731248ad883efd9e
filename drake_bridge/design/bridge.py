"""Bridge designs as data: placements in build order, and the world targets they give.

A placement is a stick's level (1 = on the table) and its centre's offset (mm) from the
bridge centre along the bridge axis (world Y through the home point). The report's
procedure: targets generated top-down from 6 x 25 mm, then reversed to build bottom-up,
alternating towers, the top stick last.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

from drake_bridge import lab
from drake_bridge.errors import DesignError

STICK_MM = round(lab.STICK_LENGTH * 1000, 9)  # 75 mm, without the float's last-digit noise
LEVEL_MM = round(lab.STICK_HEIGHT * 1000, 9)

# Harmonic ("Tower of Lire") offsets in stick lengths, bottom level first.
HARMONIC_FRACTIONS = (Fraction(137, 120), Fraction(25, 24), Fraction(11, 12), Fraction(3, 4),
                      Fraction(1, 2))
HARMONIC_OFFSETS_MM = tuple(float(f * Fraction(STICK_MM)) for f in HARMONIC_FRACTIONS)  # 11 sticks
# The lab's compromise, hard-coded in its script.
LAB_OFFSETS_MM = (83.0, 78.0, 68.0, 54.0, 38.0)


@dataclass(frozen=True)
class Placement:
    level: int
    y_mm: float
    yaw_deg: float = 90.0  # along world Y
    x_mm: float = 0.0      # across the axis (world x); only the 3-D analysis sees it


@dataclass
class BridgeDesign:
    """An ordered list of placements (the build order) around a home point."""

    name: str
    placements: list[Placement]
    centre_xy: tuple[float, float] = lab.BRIDGE_CENTRE_XY
    notes: dict = field(default_factory=dict)

    @property
    def levels(self) -> int:
        return max(p.level for p in self.placements)

    def world_targets(self) -> list[tuple[float, float, float, float]]:
        """(x, y, z, yaw rad) of each stick centre in the world, in build order."""
        hx, hy = self.centre_xy
        return [(hx + p.x_mm / 1000, hy + p.y_mm / 1000, (p.level - 0.5) * lab.STICK_HEIGHT,
                 math.radians(p.yaw_deg)) for p in self.placements]

    def span_mm(self) -> float:
        """The lab's measure: outer end to outer end of the bottom sticks."""
        bottom = [p.y_mm for p in self.placements if p.level == 1]
        return max(bottom) - min(bottom) + STICK_MM

    def stages(self) -> list[list[Placement]]:
        """The placed sticks after each placement of the build."""
        return [self.placements[: k + 1] for k in range(len(self.placements))]


def two_tower_design(name: str, offsets_mm) -> BridgeDesign:
    """Two mirrored towers (offsets of each level from the centre, bottom first) joined by a
    centred top stick, built as the report did."""
    offsets = [float(o) for o in offsets_mm]
    top_level = len(offsets) + 1
    top_down = [Placement(top_level, 0.0)]
    for level in range(top_level - 1, 0, -1):
        # Reversed below, so the +Y tower's stick of each level is placed first.
        top_down += [Placement(level, -offsets[level - 1]), Placement(level, offsets[level - 1])]
    return BridgeDesign(name, list(reversed(top_down)),
                        notes={"tower_offsets_mm": offsets})


def harmonic_design(n_sticks: int = 11) -> BridgeDesign:
    check_stick_count(n_sticks)
    return two_tower_design("harmonic", harmonic_offsets_mm((n_sticks - 1) // 2))


def lab_design(n_sticks: int = 11) -> BridgeDesign:
    if n_sticks != 11:
        raise DesignError(f"the lab design has 11 sticks (its offsets are the report's), "
                         f"got {n_sticks}")
    return two_tower_design("lab", LAB_OFFSETS_MM)


def check_stick_count(n_sticks: int) -> None:
    if n_sticks < 3:
        raise DesignError(f"a bridge needs at least 3 sticks (two towers and a top), got {n_sticks}")
    if n_sticks % 2 == 0:
        raise DesignError(f"two mirrored towers and a top stick take an odd number of sticks, "
                         f"got {n_sticks}")


def harmonic_offsets_mm(levels: int) -> list[float]:
    """Tower of Lire offsets (bottom first) of a tower of `levels` under a top stick: level k
    from the top sits H_k / 2 stick lengths out (H_k the k-th harmonic number)."""
    harmonic = [sum(Fraction(1, j) for j in range(1, k + 1)) / 2 for k in range(1, levels + 1)]
    return [float(h * Fraction(STICK_MM)) for h in reversed(harmonic)]
