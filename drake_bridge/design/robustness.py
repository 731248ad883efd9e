"""How a design survives placement errors: a Monte Carlo estimate.

Each stick's y is placed with an independent uniform error in [-e, +e] mm. A stick that
would overlap one already placed on its level is placed against it instead (the robot
cannot push one stick into another). A sample stands iff every stage of the build
balances. Samples use common random numbers, so P(stand) is smooth in e and e95 (the
error survived with 95 % probability) is found by bisection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_bridge.design.bridge import STICK_MM, BridgeDesign, Placement
from drake_bridge.design.stability import build_stands
from drake_bridge.errors import DesignError


def perturbed_placements(design: BridgeDesign, errors_mm: np.ndarray) -> list[Placement]:
    """The design's placements with errors added, in build order, overlaps resolved."""
    placed: list[Placement] = []
    for p, e in zip(design.placements, errors_mm):
        y = p.y_mm + float(e)
        for q in placed:
            if q.level == p.level and abs(y - q.y_mm) < STICK_MM:
                y = q.y_mm + (STICK_MM if y >= q.y_mm else -STICK_MM)
        placed.append(Placement(p.level, y, p.yaw_deg))
    return placed


def _stages(placements):
    return [placements[: k + 1] for k in range(len(placements))]


@dataclass
class Robustness:
    error_mm: float
    samples: int
    p_stand: float
    e95_mm: float | None = None


MAX_SAMPLES = 100_000


def unit_errors(design: BridgeDesign, samples: int, seed: int) -> np.ndarray:
    if not 1 <= samples <= MAX_SAMPLES:
        raise DesignError(f"samples must be in [1, {MAX_SAMPLES}], got {samples}")
    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=(samples, len(design.placements)))


def p_stand(design: BridgeDesign, error_mm: float, *, friction: float = 0.0, samples: int = 200,
            seed: int = 0, units: np.ndarray | None = None, stages: bool = True) -> float:
    """Probability that every stage stands under uniform +-error_mm placement errors (with
    stages=False: that the finished bridge stands). A sample with a stick that cannot go
    where it is put (a top stick between two sticks pushed closer than its length) falls."""
    if error_mm < 0:
        raise DesignError(f"placement error must be >= 0 mm, got {error_mm:g}")
    units = unit_errors(design, samples, seed) if units is None else units

    def stands(u) -> bool:
        placed = perturbed_placements(design, error_mm * u)
        try:
            return build_stands(_stages(placed) if stages else [placed], friction)
        except DesignError:   # sticks of one level overlap
            return False
    return sum(stands(u) for u in units) / len(units)


def e95(design: BridgeDesign, *, friction: float = 0.0, samples: int = 200, seed: int = 0,
        tol_mm: float = 0.05, max_mm: float = 40.0) -> float:
    """The largest error e (mm, to tol_mm) with P(stand | +-e) >= 0.95."""
    units = unit_errors(design, samples, seed)
    if p_stand(design, 0.0, friction=friction, units=units[:1]) < 1.0:
        return 0.0
    lo, hi = 0.0, 2.0
    while p_stand(design, hi, friction=friction, units=units) >= 0.95:
        lo, hi = hi, 2 * hi
        if hi > max_mm:
            return max_mm
    while hi - lo > tol_mm:
        mid = 0.5 * (lo + hi)
        if p_stand(design, mid, friction=friction, units=units) >= 0.95:
            lo = mid
        else:
            hi = mid
    return lo


def robustness(design: BridgeDesign, *, error_mm: float = 2.0, friction: float = 0.0,
               samples: int = 200, seed: int = 0, with_e95: bool = True) -> Robustness:
    p = p_stand(design, error_mm, friction=friction, samples=samples, seed=seed)
    e = e95(design, friction=friction, samples=samples, seed=seed) if with_e95 else None
    return Robustness(error_mm, samples, p, e)
