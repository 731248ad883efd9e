"""Measuring the last placement: where the stick the arm released landed, seen by the
camera (or that it fell off, or was not seen)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_bridge import lab
from drake_bridge.perception.system import Detections
from drake_bridge.task.belief import at_height, built_seen, seen_off
from drake_bridge.task.context import PlanningContext
from drake_bridge.task.events import EventKind
from drake_bridge.task.receding import MeasuredStick, remaining_indices
from drake_bridge.task.state import (
    BUILT_SEEN,
    RELEASE_GATE,
    SEEN_AGAIN,
    TaskState,
    uncovered,
)


def measure_last(ctx: PlanningContext, s: TaskState, detections: Detections,
                 t: float) -> TaskState:
    """Where the last stick landed: the resolved detection nearest to where the arm
    released it (within the release gate: RELEASE_GATE plus the pipeline's expected
    error; a regrasped stick: from its release plus the offset the regrasped ones were
    seen with). None there, but the stick below seen whole
    where it was built: the new one fell off, and the placement is tried again (once).
    (Position alone cannot tell a stick from the one below it when the level's offset
    equals the camera's parallax over one level, ~8 mm at the default camera; the
    release pose decides: a stick seen where it was released is the new one.)"""
    c = s.in_cycle()
    record = s.records[-1]
    x, y, z, _ = record.target_xyz_yaw_rad
    released = record.released_xyz_yaw_deg
    ref = released[:2] if released is not None else (x, y)
    if record.regrasped:   # seen off its release by the offset every regrasped stick carries
        ref = tuple(np.add(ref, _regrasp_offset(s)))
    top_z = z + lab.STICK_HEIGHT / 2
    gate = ctx.cfg.release_gate()
    view = ctx.view
    best, nearest = None, math.inf
    for d in detections.sticks:
        p = at_height(view, d, top_z)
        dist = math.hypot(p[0] - ref[0], p[1] - ref[1])
        if not math.isfinite(dist):
            continue
        if dist > RELEASE_GATE and _seen_again(ctx, d, s):
            # A built stick seen again where it was measured, farther from the release
            # than a stick lands: not the new one (a pipeline's wide gate must not take
            # the stick below, uncovered when the new one fell off, for it). Nearer, the
            # release decides: a stick on top can be seen where the one below was measured
            # (its offset equal to the camera's parallax over a level).
            continue
        nearest = min(nearest, dist)
        # A stick seen where it was released but not resolved (the report's arcsin gives
        # no yaw for a stick along the bridge axis) is still where it landed: its position
        # is measured, its yaw is the one it was released at.
        yaw = d.yaw_deg if d.resolved and math.isfinite(d.yaw_deg) else math.degrees(
            record.target_xyz_yaw_rad[3])
        if dist < gate and (best is None or dist < best[0]):
            best = (dist, p, yaw)
    if best is None:
        below = [d for d in detections.sticks if d.resolved and
                 math.dist(at_height(view, d, top_z), (x, y)) < 0.03 and
                 built_seen(view, d, s.built) < BUILT_SEEN]
        if below and c.placement not in s.fell_retried:
            s = ctx.event(s, t, EventKind.PLACEMENT_FELL,
                            f"placement {c.placement + 1}: no stick seen within "
                            f"{1000 * gate:.0f} mm of its release (nearest "
                            f"{1000 * nearest:.0f} mm), and the stick below is seen whole "
                            "where it was built: the new one fell off; the placement is "
                            "tried again", c.placement, gate_mm=1000 * gate,
                            nearest_mm=1000 * nearest)
            return dataclasses.replace(s, records=s.records[:-1], cycle=None,
                                       fell_retried=s.fell_retried + (c.placement,))
        unresolved = [d.reason for d in detections.sticks if not d.resolved and
                      math.dist(at_height(view, d, top_z), (x, y)) < 0.03]
        s = ctx.event(s, t, EventKind.PLACEMENT_NOT_SEEN,
                        f"placement {c.placement + 1}: no stick seen within "
                        f"{1000 * gate:.0f} mm of where it was released "
                        f"(nearest {1000 * nearest:.0f} mm; frame at "
                        f"t = {detections.time:.2f} s"
                        + (f"; unresolved there: {unresolved[0]}" if unresolved else "")
                        + ")", c.placement, gate_mm=1000 * gate, nearest_mm=1000 * nearest,
                        frame_time=detections.time, unresolved=unresolved[:1])
        return ctx.stop(s, t, f"placement {c.placement + 1} was not where it was put")
    _, (mx, my), yaw = best
    m = MeasuredStick(c.placement, record.level, mx, my, yaw, aimed_y=y)
    records = s.records[:-1] + (dataclasses.replace(record, measured=m),)
    ctx.say(f"t = {t:6.1f} s  placed {c.placement + 1} of {len(ctx.targets)}: seen "
              f"{1000 * (my - y):+.1f} mm along the axis, {1000 * (mx - x):+.1f} mm across")
    built = s.built + (m,)
    # The next placement is the next not built (after towers that fell were rebuilt, one
    # that still stands is skipped).
    missing = remaining_indices(ctx.design, list(built), c.placement + 1)
    return dataclasses.replace(s, built=built, records=records, cycle=None,
                               next_placement=missing[0] if missing else len(ctx.targets))


def _regrasp_offset(s: TaskState) -> tuple[float, float]:
    """Where the camera sees a regrasped stick from its release (m, x and y): the mean over
    the regrasped placements measured so far (each carries the same offset from the cup,
    and the camera's error at the site with it: measured for the lab's pipeline, 7-12 mm,
    within ~2 mm of each other); (0, 0) before the first."""
    seen = [(r.measured.x - r.released_xyz_yaw_deg[0], r.measured.y - r.released_xyz_yaw_deg[1])
            for r in s.records[:-1] if r.regrasped and r.measured is not None
            and r.released_xyz_yaw_deg is not None]
    return tuple(np.mean(seen, axis=0)) if seen else (0.0, 0.0)


def _seen_again(ctx: PlanningContext, d, s: TaskState) -> bool:
    """Whether a detection is a built stick seen whole again: within its detection's
    repeatability (SEEN_AGAIN) of where a built stick with nothing built on it was
    measured. Only such a stick can be seen whole (one under another is hidden or seen
    off), and only its repeatability tells it from a new stick landed on it: a pipeline
    whose sticks land 5-15 mm from their release (the lab's) puts a new stick a couple of
    millimetres from where the one below was seen, in towers planned nearly vertical."""
    view = ctx.view
    for m in s.built:
        if uncovered(m, s.built) and seen_off(view, d, m) < SEEN_AGAIN:
            return True
    return False
