"""Scoring detections against the simulator's truth (tests, benchmarks, `perceive`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from drake_bridge.perception.detection import DetectedStick

MATCH_RADIUS = 0.015  # m: a detection farther than this from every true stick is false


@dataclass
class Score:
    """Per true stick: the matched detection's index (or -1), position error (mm) and yaw
    error (deg); the missed true sticks and the false detections."""

    matched: list[int] = field(default_factory=list)
    position_mm: list[float] = field(default_factory=list)
    yaw_deg: list[float] = field(default_factory=list)
    missed: list[int] = field(default_factory=list)
    false: list[int] = field(default_factory=list)


def yaw_error(detected_deg: float, true_deg: float, full_turn: bool = True) -> float:
    """|detected - true| wrapped: over 360 deg (yellow-to-green), or over 180 deg
    (the axis only) when `full_turn` is False."""
    period = 360.0 if full_turn else 180.0
    return abs((detected_deg - true_deg + period / 2) % period - period / 2)


def score(detected: list[DetectedStick], truth: list[tuple[float, float, float]],
          full_turn: bool = True) -> Score:
    """Match resolved detections to true sticks (x, y, yaw deg), nearest pairs first, each
    used once. An unresolved detection (no yaw) never matches: its stick is missed."""
    usable = [k for k, d in enumerate(detected) if d.resolved and math.isfinite(d.yaw_deg)]
    pairs = sorted((math.hypot(detected[k].x - t[0], detected[k].y - t[1]), k, j)
                   for k in usable for j, t in enumerate(truth))
    s = Score(matched=[-1] * len(truth), position_mm=[math.nan] * len(truth),
              yaw_deg=[math.nan] * len(truth))
    used = set()
    for dist, k, j in pairs:
        if dist > MATCH_RADIUS or k in used or s.matched[j] >= 0:
            continue
        used.add(k)
        s.matched[j] = k
        s.position_mm[j] = 1000 * dist
        s.yaw_deg[j] = yaw_error(detected[k].yaw_deg, truth[j][2], full_turn)
    s.missed = [j for j, k in enumerate(s.matched) if k < 0]
    s.false = [k for k in usable if k not in used]
    return s


def percentiles(values, qs=(50, 95, 100)) -> list[float]:
    v = np.asarray([x for x in values if math.isfinite(x)])
    return [float(np.percentile(v, q)) if len(v) else math.nan for q in qs]
