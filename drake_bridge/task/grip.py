"""Watching the grip through a cycle: an empty pick, a seal off centre, a stick lost in
the carry; the release pose; and the way home when a cycle is given up."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_bridge import lab
from drake_bridge.motion.primitives import (
    HOVER,
    MoveKind,
    PlannedMove,
    PlanningError,
    Waypoint,
    time_parameterize,
)
from drake_bridge.task.context import PlanningContext
from drake_bridge.task.events import EventKind
from drake_bridge.task.state import OFF_CENTRE, Cycle, CycleKind, Phase, TaskState


def watch_grip(ctx: PlanningContext, s: TaskState, sealed: bool, q, t: float) -> TaskState:
    """During a cycle: check the grip after the pick (an empty pick, an off-centre seal)
    and through the carry (a drop), note where the arm held the stick at its release, and
    back home, look again. `sealed`: the cup's vacuum sensor; q: the arm's joints."""
    c = s.in_cycle()
    holding = sealed
    if c.grip_check_time <= t < c.release_time:
        if holding and not c.grip_confirmed:
            X = ctx.kin.fk(q)
            off = math.hypot(X[0, 3] - c.pick_xy[0], X[1, 3] - c.pick_xy[1])
            if off > OFF_CENTRE:  # the arm did not get where it was sent
                attempts = ctx.attempts(s, c.stick_xy)
                s = ctx.event(s, t, EventKind.OFF_CENTRE_GRIP,
                                f"placement {c.placement + 1}: the cup sealed {1000 * off:.0f} mm"
                                f" from where it was sent, at ({X[0, 3]:.3f}, {X[1, 3]:.3f})"
                                f" m (attempt {attempts}); released where it lies",
                                c.placement, off_mm=1000 * off, cup_xy=_xy(X),
                                attempt=attempts)
                if attempts >= ctx.cfg.max_pick_attempts:
                    s = skip(ctx, s, t, c, f"{attempts} picks that did not reach it")
                return abort(ctx, s, q, t)
            return dataclasses.replace(s, cycle=dataclasses.replace(c, grip_confirmed=True))
        if not holding and not c.grip_confirmed:
            attempts = ctx.attempts(s, c.stick_xy)
            s = ctx.event(s, t, EventKind.EMPTY_PICK,
                            f"placement {c.placement + 1}: the cup holds nothing after the pick "
                            f"at ({c.pick_xy[0]:.3f}, {c.pick_xy[1]:.3f}) m of the stick at "
                            f"({c.stick_xy[0]:.3f}, {c.stick_xy[1]:.3f}) m (attempt "
                            f"{attempts})", c.placement, pick_xy=c.pick_xy,
                            stick_xy=c.stick_xy, attempt=attempts)
            if attempts >= ctx.cfg.max_pick_attempts:
                s = skip(ctx, s, t, c, f"{attempts} empty picks")
            return abort(ctx, s, q, t)
        if not holding and c.grip_confirmed:
            X = ctx.kin.fk(q)
            s = ctx.event(s, t, EventKind.DROPPED,
                            f"placement {c.placement + 1}: the stick was lost during the carry"
                            f", the cup at ({X[0, 3]:.3f}, {X[1, 3]:.3f}) m", c.placement,
                            cup_xy=_xy(X))
            s = dataclasses.replace(s, dropped_at=s.dropped_at + ((X[0, 3], X[1, 3]),))
            return abort(ctx, s, q, t)
    if t >= c.release_time and not s.last_release >= c.release_time and c.kind == CycleKind.PLACE:
        X = ctx.kin.fk(q)
        held = (float(X[0, 3]), float(X[1, 3]),
                float(X[2, 3] - HOVER - lab.STICK_HEIGHT / 2),
                math.degrees(math.atan2(X[1, 0], X[0, 0])))
        records = s.records[:-1] + (dataclasses.replace(s.records[-1],
                                                        released_xyz_yaw_deg=held),)
        s = dataclasses.replace(s, last_release=c.release_time, records=records)
    if t >= c.end_time - 1e-9:
        return dataclasses.replace(s, phase=Phase.OBSERVE,
                                   ready_time=t + ctx.cfg.settle_before_observe)
    return s


def skip(ctx: PlanningContext, s: TaskState, t: float, c: Cycle, why: str) -> TaskState:
    """The stick of cycle c is not tried again."""
    s = ctx.event(s, t, EventKind.SKIPPED_STICK, f"stick at ({c.stick_xy[0]:.3f}, "
                    f"{c.stick_xy[1]:.3f}) m: {why}; not tried again", c.placement,
                  stick_xy=c.stick_xy, attempts=ctx.attempts(s, c.stick_xy))
    return dataclasses.replace(s, avoid=s.avoid + (c.stick_xy,))


def _xy(X) -> tuple[float, float]:
    return float(X[0, 3]), float(X[1, 3])


def abort(ctx: PlanningContext, s: TaskState, q, t: float) -> TaskState:
    """Suction off, up and home from the arm's joints q; the placement is tried again from
    a new frame."""
    try:
        home = ctx.placements.way_home(q, t)
    except PlanningError:
        home = time_parameterize(ctx.arm_plant, np.linspace(q, ctx.q_home, 25),
                                 ctx.cfg.limits, t)
    c = s.in_cycle()
    cycle = dataclasses.replace(c, aborted=True, end_time=home.end_time())
    start = Waypoint("start", t, np.asarray(q, dtype=float), ctx.kin.fk(q))
    s = ctx.send(s, t, CycleKind.ABORT, c.placement,
                   PlannedMove("abort", MoveKind.WAY_HOME, home, [start]), home, home.end_time())
    return dataclasses.replace(
        s, trajectory=home, suction=((t, False),), cycle=cycle,
        records=s.records[:-1] if c.kind == CycleKind.PLACE else s.records,
        phase=Phase.OBSERVE, ready_time=home.end_time() + ctx.cfg.settle_before_observe)
