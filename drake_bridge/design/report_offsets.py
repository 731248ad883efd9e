"""The report's bridge: two leaning towers of five levels joined by a top stick.

Offsets are of each tower level's stick centre from the bridge centre, bottom level first.
Targets are built as the report did: top-down from 6 x 25 mm, then reversed to stack
bottom-up, alternating towers, the top stick last.
"""

from __future__ import annotations

import math
from fractions import Fraction

from drake_bridge import lab

# Harmonic ("Tower of Lire") offsets in stick lengths, bottom level first.
HARMONIC_FRACTIONS = (Fraction(137, 120), Fraction(25, 24), Fraction(11, 12), Fraction(3, 4),
                      Fraction(1, 2))
HARMONIC_OFFSETS_MM = tuple(float(f) * lab.STICK_LENGTH * 1000 for f in HARMONIC_FRACTIONS)
# The lab's compromise, hard-coded in its script.
COMPROMISE_OFFSETS_MM = (83.0, 78.0, 68.0, 54.0, 38.0)


def bridge_targets(offsets_mm=COMPROMISE_OFFSETS_MM, home_xy=lab.HOME_XY):
    """World targets (x, y, z, yaw rad) of every stick, in build order (bottom-up).

    Sticks lie along world Y (yaw 90 deg); z is the stick centre, 25 mm per level.
    """
    hx, hy = home_xy
    levels = len(offsets_mm) + 1
    top_down = [(hx, hy, (levels - 0.5) * lab.STICK_HEIGHT, math.pi / 2)]
    for level in range(levels - 1, 0, -1):
        offset = offsets_mm[level - 1] / 1000
        z = (level - 0.5) * lab.STICK_HEIGHT
        # Reversed below, so the +Y tower's stick of each level comes first when stacking.
        top_down.append((hx, hy - offset, z, math.pi / 2))
        top_down.append((hx, hy + offset, z, math.pi / 2))
    return list(reversed(top_down))


def bridge_span_mm(offsets_mm=COMPROMISE_OFFSETS_MM) -> float:
    """Outer end to outer end of the bottom sticks."""
    return 2 * offsets_mm[0] + lab.STICK_LENGTH * 1000
