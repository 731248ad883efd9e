"""What the detections say about what is built: pure queries, testable without a planner.

Every function takes a `BeliefView` (the bridge's site, the camera's centre, the
pipeline's expected position error), the detections and the planner's record of what is
built (`MeasuredStick`s), and answers one question: is this detection a built stick seen
again, a stick lying on the towers, a stick lost on the site; did the towers lose a stick
since the last frame, and which.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drake_bridge import lab
from drake_bridge.design.bridge import BridgeDesign
from drake_bridge.perception.detection import DetectedStick, axis_from_x_deg
from drake_bridge.task.state import (
    BRIDGE_SITE_MARGIN,
    BUILT_MATCH,
    BUILT_SEEN,
    CARRIED_YAW,
    DROP_SEARCH,
    FALL_ZONE,
    FOREIGN_YAW_DEG,
    MeasuredStick,
    same_stick,
    seen_whole,
    uncovered,
)

Site = tuple[float, float, float, float]   # x_min, x_max, y_min, y_max (m)


def bridge_site(design: BridgeDesign) -> Site:
    """The design's footprint on the table plus BRIDGE_SITE_MARGIN: where no stick is
    picked (what lies there is built, or lost on the site)."""
    ys = [t[1] for t in design.world_targets()]
    hx = design.centre_xy[0]
    across = BRIDGE_SITE_MARGIN + lab.STICK_WIDTH / 2
    along = BRIDGE_SITE_MARGIN + lab.STICK_LENGTH / 2
    return (hx - across, hx + across, min(ys) - along, max(ys) + along)


@dataclass(frozen=True)
class BeliefView:
    """What detections are judged against: the bridge's site, the camera's centre in the
    world (None: detections are taken where they are seen), and the pipeline's expected
    position error (m)."""

    site: Site
    camera_centre: np.ndarray | None = None
    position_error: float = 0.0


def yaw_trusted(d: DetectedStick, trusted_deg: float) -> bool:
    """Whether detection d's yaw is one to place from: read where the method is trusted
    (within trusted_deg of the x axis), or carried from a turn (CARRIED_YAW)."""
    return d.reason == CARRIED_YAW or abs(axis_from_x_deg(d.yaw_deg)) <= trusted_deg + 1e-9


def at_height(view: BeliefView, d: DetectedStick, top_z: float) -> tuple[float, float]:
    """A detection (seen on the block-top plane at table level) moved along its camera
    ray to the plane z = top_z: where a stick on a stack really is."""
    if view.camera_centre is None:
        return d.x, d.y
    c = view.camera_centre
    k = (top_z - c[2]) / (lab.STICK_HEIGHT - c[2])
    return c[0] + k * (d.x - c[0]), c[1] + k * (d.y - c[1])


def seen_off(view: BeliefView, d: DetectedStick, m: MeasuredStick) -> float:
    """How far (m) a detection is from built stick m, carried along its camera ray to
    m's top."""
    return math.dist(at_height(view, d, m.level * lab.STICK_HEIGHT), (m.x, m.y))


def built_seen(view: BeliefView, d: DetectedStick, built: Sequence[MeasuredStick]) -> float:
    """How far (m) a detection is from the nearest built stick (seen_off)."""
    return min((seen_off(view, d, m) for m in built), default=math.inf)


def on_bridge(view: BeliefView, d: DetectedStick, built: Sequence[MeasuredStick]) -> bool:
    """Whether a detection is part of what is built: inside the bridge's footprint, or,
    carried along its camera ray to a built level's height, on a built stick (a stick
    on a stack is seen off the footprint on the table-level plane)."""
    site = view.site
    if site[0] <= d.x <= site[1] and site[2] <= d.y <= site[3]:
        return True
    return built_seen(view, d, built) < BUILT_MATCH


def is_built(view: BeliefView, d: DetectedStick, built: Sequence[MeasuredStick]) -> bool:
    """Whether a detection is one of the built sticks seen again: a stick seen whole
    within BUILT_SEEN of where one was measured (carried along its ray to that
    stick's level) with its axis; a stick not seen whole (a built one partly hidden
    by those above it) near one. A stick lying on top of a built one, seen whole a few
    mm off it, is not."""
    for m in built:
        dist = seen_off(view, d, m)
        if not seen_whole(d):
            if dist < BUILT_MATCH:
                return True
            continue
        axis = abs((d.yaw_deg - m.yaw_deg + 90.0) % 180.0 - 90.0)
        if dist < BUILT_SEEN and axis < FOREIGN_YAW_DEG:
            return True
    return False


def resting_level(view: BeliefView, d: DetectedStick, built: Sequence[MeasuredStick]) -> int:
    """The level a stick lying on the towers rests at: one above the highest built
    stick it is seen over (carried along its ray to that stick's top)."""
    under = [m.level for m in built if seen_off(view, d, m) < lab.STICK_LENGTH / 2]
    return max(under, default=0) + 1


def lost_on_site(view: BeliefView, d: DetectedStick, built: Sequence[MeasuredStick],
                 dropped_at: Sequence[tuple[float, float]]) -> bool:
    """Whether a detection on the bridge's site is a stick lost from the cup there, not a
    built one: it must be picked up (it lies where the bridge goes)."""
    return d.resolved and built_seen(view, d, built) > BUILT_MATCH and any(
        math.hypot(d.x - p[0], d.y - p[1]) < DROP_SEARCH for p in dropped_at)


def dropped_on_towers(view: BeliefView, sticks: Sequence[DetectedStick], built: Sequence[MeasuredStick],
                      dropped_at: Sequence[tuple[float, float]]) -> list[DetectedStick]:
    """Sticks lost in the carry that lie on the built towers: detections on the bridge,
    within DROP_SEARCH of where a stick was lost, that are not a built stick seen
    again and not lying on the table at the site (those are picked up)."""
    if not dropped_at or not built:
        return []
    return [d for d in sticks
            if any(math.hypot(d.x - p[0], d.y - p[1]) < DROP_SEARCH for p in dropped_at)
            and on_bridge(view, d, built) and not lost_on_site(view, d, built, dropped_at)
            and not is_built(view, d, built)]


def fallen_from_towers(view: BeliefView, sticks: Sequence[DetectedStick], built: Sequence[MeasuredStick],
                       seen_before: Sequence[tuple[float, float]],
                       dropped_at: Sequence[tuple[float, float]]
                       ) -> tuple[MeasuredStick, DetectedStick] | None:
    """(a built stick not seen again, a stick that no built stick explains) when the
    towers have visibly lost a stick since the last frame, else None. Both must hold:
    an uncovered built stick (nothing built on it) seen nowhere near where it was
    measured (BUILT_MATCH plus the pipeline's expected error), and a stick seen within
    FALL_ZONE of the bridge's site, as far from every built stick, where none was in
    the last frame (SAME_STICK) and not near where one was lost in the carry (those
    are picked up or cleared). A detection is the uncovered stick seen only if it is
    within BUILT_SEEN of it or nearer to it than to every other built stick: the stick
    below, uncovered by the fall, is within the tolerance of the one that fell in a
    tower planned nearly vertical (docs/case_histories.md)."""
    if not built or not seen_before:
        return None
    tol = BUILT_MATCH + view.position_error
    x0, x1, y0, y1 = view.site
    stray = [d for d in sticks
             if x0 - FALL_ZONE <= d.x <= x1 + FALL_ZONE
             and y0 - FALL_ZONE <= d.y <= y1 + FALL_ZONE and built_seen(view, d, built) > tol
             and not any(same_stick((d.x, d.y), p) for p in seen_before)
             and not any(math.hypot(d.x - p[0], d.y - p[1]) < DROP_SEARCH
                         for p in dropped_at)]
    if not stray:
        return None
    lost = not_seen(view, sticks, built)
    return (lost[0], stray[0]) if lost else None


def fallen_sticks(view: BeliefView, sticks: Sequence[DetectedStick],
                  built: Sequence[MeasuredStick]) -> list[MeasuredStick]:
    """Every built stick a fall took (after fallen_from_towers found one): an uncovered
    stick not seen, then, with those gone, every stick they uncovered not seen, and so
    on down."""
    lost: list[MeasuredStick] = []
    while True:
        more = not_seen(view, sticks, [m for m in built if m not in lost])
        if not more:
            return lost
        lost += more


def unverified(view: BeliefView, sticks: Sequence[DetectedStick],
               built: Sequence[MeasuredStick]) -> list[MeasuredStick]:
    """The sticks of `built` with nothing of `built` on them that no detection sees
    within BUILT_SEEN of where they were measured (one seen whole is seen within
    ~0.6 mm of it): after a fall, the tolerance that keeps a fall from being claimed
    falsely cannot also tell a stick still standing from the one below it, or from
    itself moved (docs/case_histories.md)."""
    return [m for m in built if uncovered(m, built) and min(
        (seen_off(view, d, m) for d in sticks), default=math.inf) > BUILT_SEEN]


def not_seen(view: BeliefView, sticks: Sequence[DetectedStick],
             built: Sequence[MeasuredStick]) -> list[MeasuredStick]:
    """The sticks of `built` with nothing of `built` on them that no detection is (see
    fallen_from_towers)."""
    if not built:
        return []
    tol = BUILT_MATCH + view.position_error
    nearest = {id(d): min(built, key=lambda b: seen_off(view, d, b)) for d in sticks}
    return [m for m in built if uncovered(m, built) and min(
        (seen_off(view, d, m) for d in sticks
         if seen_off(view, d, m) < BUILT_SEEN or nearest[id(d)] is m), default=math.inf) > tol]
