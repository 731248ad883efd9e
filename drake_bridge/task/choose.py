"""Which option, in what order: what the planner does with a frame (`observe_and_plan`, as
named steps) and, for the next placement, which stick and which way to move it (the
fallbacks, one ordered table: FALLBACKS).

The options themselves are planned in moves.py (one each), where a stick may go down in
put_down.py, and what the detections say about what is built in belief.py.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from drake_bridge.options import Loop
from drake_bridge.perception.detection import ARCSIN_NO_YAW, DetectedStick
from drake_bridge.perception.system import Detections
from drake_bridge.task.belief import (
    built_seen,
    dropped_on_towers,
    fallen_from_towers,
    fallen_sticks,
    is_built,
    lost_on_site,
    on_bridge,
    unverified,
    yaw_trusted,
)
from drake_bridge.task.context import PlanningContext
from drake_bridge.task.events import EventKind
from drake_bridge.task.measure import measure_last
from drake_bridge.task.moves import (
    Attempt,
    Declined,
    Planned,
    plan_align,
    plan_blind_turn,
    plan_clear,
    plan_cycle,
    plan_regrasp,
    plan_turn,
)
from drake_bridge.task.open_loop import open_loop_view
from drake_bridge.task.put_down import choose_regrasp_spot
from drake_bridge.task.receding import Completion, MeasuredStick, target_pose
from drake_bridge.task.state import (
    BLIND_TURNS_DEG,
    BUILT_SEEN,
    CARRIED_YAW,
    MAX_REBUILDS,
    MAX_RESTAGES,
    MAX_TURNS,
    REGRASP_TURN_DEG,
    CycleKind,
    Phase,
    TaskState,
    same_stick,
    seen_whole,
    times_turned,
)


@dataclass(frozen=True)
class Done:
    """A step that ended the update: the arm has a move, or the build stops."""

    state: TaskState


@dataclass(frozen=True)
class Seen:
    """The state and the frame to plan from, after the last cycle was taken in."""

    state: TaskState
    detections: Detections


@dataclass(frozen=True)
class Next:
    """The state and the placement to make next."""

    state: TaskState
    index: int


def observe_and_plan(ctx: PlanningContext, s: TaskState, detections: Detections, q: np.ndarray,
                     t: float) -> TaskState:
    """A frame in, the next move (or the stop) out: the camera's marker check, the last
    cycle taken in, a fall of the towers answered, a stick lost on them cleared, then the
    next placement planned."""
    s = note_camera_moved(ctx, s, detections, t)
    seen = take_in_last_cycle(ctx, s, detections, t)
    if isinstance(seen, Done):
        return seen.state
    s, detections = dataclasses.replace(seen.state, cycle=None), seen.detections
    after = answer_a_fall(ctx, s, detections, t)
    if isinstance(after, Done):
        return after.state
    cleared = clear_the_towers(ctx, after.state, detections, after.index, q, t)
    if isinstance(cleared, Done):
        return cleared.state
    return plan_placement(ctx, cleared, detections, after.index, q, t)


def note_camera_moved(ctx: PlanningContext, s: TaskState, detections: Detections,
                      t: float) -> TaskState:
    """Said once per build: the table markers seen off where the calibration puts them."""
    m = detections.marker_shift
    if m is None or not m.moved:
        return s
    return ctx.say_once(s, t, EventKind.CAMERA_MOVED,
                        f"the table markers are seen {1000 * -m.shift[0]:+.1f} mm in x, "
                        f"{1000 * -m.shift[1]:+.1f} mm in y from where the calibration "
                        f"puts them ({m.markers} markers; chance: {1000 * m.noise:.1f} mm): "
                        "the camera moved after its calibration; every detection is "
                        f"corrected by the markers (residual {1000 * m.residual_rms:.1f} mm)",
                        None, shift_mm=(-1000 * m.shift[0], -1000 * m.shift[1]),
                        markers=m.markers, chance_mm=1000 * m.noise,
                        residual_mm=1000 * m.residual_rms)


def take_in_last_cycle(ctx: PlanningContext, s: TaskState, detections: Detections,
                       t: float) -> Seen | Done:
    """The last cycle's result: the open loop's one frame updated as planned; the closed
    loop's placement measured (Done if it stops there); a turned stick's yaw carried."""
    if ctx.cfg.loop == Loop.OPEN:
        s, detections = open_loop_view(ctx, s, detections, t)
    elif s.cycle is not None and not s.cycle.aborted and s.cycle.kind == CycleKind.PLACE:
        s = measure_last(ctx, s, detections, t)
        if s.phase is not Phase.OBSERVE:
            return Done(s)
    else:
        s, detections = carry_turned_yaw(ctx, s, detections, t)
    return Seen(s, detections)


def answer_a_fall(ctx: PlanningContext, s: TaskState, detections: Detections,
                  t: float) -> Next | Done:
    """The closed loop's check that the towers still stand: after a fall, what still stands
    verified is rebuilt around (once, MAX_REBUILDS), else the build stops."""
    index = s.next_placement
    if ctx.cfg.loop != Loop.CLOSED:
        return Next(s, index)
    view = ctx.view
    fallen = fallen_from_towers(view, detections.sticks, s.built, s.seen_before, s.dropped_at)
    s = dataclasses.replace(s, seen_before=tuple((d.x, d.y) for d in detections.sticks))
    if fallen is None:
        return Next(s, index)
    m, d = fallen
    fell = dict(missing=m.placement + 1, missing_level=m.level, beside_xy=(d.x, d.y))
    what = (f"placement {index + 1}: built stick {m.placement + 1} (level {m.level}) is "
            f"not seen where it was measured, and a stick lies beside the bridge's site, "
            f"({d.x:.3f}, {d.y:.3f}) m, {1000 * built_seen(view, d, s.built):.0f} mm from "
            "every built stick: the towers fell")
    if s.rebuilds >= MAX_REBUILDS:
        s = ctx.event(s, t, EventKind.BRIDGE_FELL, what + "; the build stops", index,
                      **fell, rebuilds=s.rebuilds)
        return Done(ctx.stop(s, t, "the towers fell"))
    lost = fallen_sticks(view, detections.sticks, s.built)
    unsure = unverified(view, detections.sticks, [b for b in s.built if b not in lost])
    if unsure:
        s = ctx.event(s, t, EventKind.BRIDGE_FELL,
                      what + f"; built stick {unsure[0].placement + 1} is not seen within "
                      f"{1000 * BUILT_SEEN:.0f} mm of where it was measured, so what "
                      "still stands is not known; the build stops", index,
                      **fell, gone=[b.placement + 1 for b in lost],
                      unverified=[b.placement + 1 for b in unsure])
        return Done(ctx.stop(s, t, "the towers fell"))
    s, index = rebuild(ctx, s, detections, lost, t, what, fell)
    return Next(s, index)


def clear_the_towers(ctx: PlanningContext, s: TaskState, detections: Detections, index: int,
                     q: np.ndarray, t: float) -> TaskState | Done:
    """A stick lost in the carry that lies on the built towers is picked off them (twice
    at most); one that cannot be stops the build."""
    foreign = dropped_on_towers(ctx.view, detections.sticks, s.built, s.dropped_at)
    if not foreign:
        return s
    d = foreign[0]
    where = (f"seen at ({d.x:.3f}, {d.y:.3f}) m"
             + (f", yaw {d.yaw_deg:.0f} deg" if d.resolved else f" ({d.reason})"))
    tries = s.clear_tries
    if seen_whole(d) and tries < 2:
        attempt = plan_clear(ctx, s, d, index, q, t, detections.sticks, where)
        if isinstance(attempt, Planned):
            return Done(attempt.state)
        s = attempt.state
    s = ctx.event(s, t, EventKind.STICK_ON_BRIDGE,
                  f"placement {index + 1}: a stick lost in the carry lies on the built "
                  f"towers, {where}; it cannot be picked off"
                  + (f" ({tries} tries)" if tries else
                     " (not seen whole, or no move lifts it clear)")
                  + ": the build stops", index, stick_xy=(d.x, d.y), tries=tries)
    return Done(ctx.stop(s, t, "a dropped stick lies on the built towers"))


def plan_placement(ctx: PlanningContext, s: TaskState, detections: Detections, index: int,
                   q: np.ndarray, t: float) -> TaskState:
    """Placement `index` from its completion (re-planned on what is built): the build
    stops when everything is built, when every completion is predicted to fall, or when no
    stick plans; the re-plan's word is said once."""
    if index >= len(ctx.targets):
        return ctx.stop(s, t, "built")
    target = ctx.completion(s, index)
    if target.collapse_predicted:
        s = ctx.event(s, t, EventKind.PREDICTED_COLLAPSE,
                      f"placement {index + 1}: the analysis predicts the build falls with "
                      f"every completion searched (best margin "
                      f"{target.margin_mm:.2f} mm); the build stops", index,
                      margin_mm=target.margin_mm)
        return ctx.stop(s, t, "predicted collapse")
    if not target.robust and (ctx.cfg.loop == Loop.CLOSED or index == 0):
        s = ctx.say_once(s, t, EventKind.NO_ROBUST_COMPLETION,
                         f"placement {index + 1}: no completion keeps the required "
                         f"{target.required_margin_mm:.2f} mm margin in every stage; the best "
                         f"found keeps {target.margin_mm:.2f} mm (the design's offsets "
                         f"{target.design_margin_mm:.2f} mm); placing into it", index,
                         required_margin_mm=target.required_margin_mm,
                         margin_mm=target.margin_mm,
                         design_margin_mm=target.design_margin_mm)
    shift = target.shift_mm(ctx.design)
    moved = [round(p.y_mm - ctx.design.placements[j].y_mm, 1) for p, j in
             zip(target.placements[1:], target.indices[1:])]
    if abs(shift) > 1e-9 or any(moved):
        s = ctx.say_once(s, t, EventKind.REPLANNED,
                         f"placement {index + 1}: {shift:+.1f} mm from its design offset, "
                         f"{target.margin_mm:.2f} mm margin (design offsets: "
                         f"{target.design_margin_mm:.2f} mm); the later ones moved "
                         f"{max(map(abs, moved), default=0.0):.1f} mm at most", index,
                         shift_mm=shift, margin_mm=target.margin_mm,
                         design_margin_mm=target.design_margin_mm,
                         later_moved_mm=max(map(abs, moved), default=0.0))
    attempt = plan_next(ctx, s, detections.sticks, target, index, q, t)
    if isinstance(attempt, Planned):
        return attempt.state
    s = ctx.event(attempt.state, t, EventKind.NO_STICK,
                  f"placement {index + 1}: no detected stick can be picked and placed there",
                  index, sticks_seen=len(detections.sticks))
    return ctx.stop(s, t, f"no stick left for placement {index + 1}")


def rebuild(ctx: PlanningContext, s: TaskState, detections: Detections,
            lost: Sequence[MeasuredStick], t: float, what: str,
            fell: dict[str, Any]) -> tuple[TaskState, int]:
    """After a fall, what still stands verified (belief.unverified): every built stick the
    fall took (`lost`, belief.fallen_sticks) is forgotten, and the build goes on from the
    first of them; the sticks still standing keep their places and are skipped (the
    re-plan takes them as they stand), and a fallen one lying on the site is picked up
    like one lost in the carry. (the new state, the placement to make next)"""
    first = min(m.placement for m in lost)
    s = dataclasses.replace(s, built=tuple(m for m in s.built if m not in lost),
                            next_placement=first, rebuilds=s.rebuilds + 1)
    # A fallen stick lying on the site, where the bridge goes, is picked up from there.
    x0, x1, y0, y1 = ctx.site
    on_site = tuple((d.x, d.y) for d in detections.sticks
                    if x0 <= d.x <= x1 and y0 <= d.y <= y1
                    and not is_built(ctx.view, d, s.built))
    s = dataclasses.replace(s, dropped_at=s.dropped_at + on_site)
    s = ctx.event(s, t, EventKind.BRIDGE_FELL,
                  what + f"; built sticks {', '.join(str(m.placement + 1) for m in lost)} "
                  f"are gone, the rest stand: the build goes on from placement {first + 1}, "
                  "around the sticks that still stand", first,
                  **fell, gone=[m.placement + 1 for m in lost], from_placement=first + 1)
    return s, first


class PickMode(enum.Enum):
    """Where the sticks of a placement are picked from (PlannerConfig.regrasp)."""

    DIRECT = "direct"         # as they lie
    STAGE = "stage"           # put down at the regrasp spot first
    FROM_SPOT = "from_spot"   # from the regrasp spot, the cup turning REGRASP_TURN_DEG


def plan_next(ctx: PlanningContext, s: TaskState, sticks: Sequence[DetectedStick], target: Completion,
              index: int,
              q: np.ndarray, t: float) -> Attempt:
    """The next move for placement `index`. Regrasping (PlannerConfig.regrasp), a stick at
    the regrasp spot is placed from there (with the cup turning REGRASP_TURN_DEG); with
    none there, one is put down there first. Without a spot, or when nothing plans that
    way, a stick is placed as it lies."""
    if ctx.cfg.regrasp and ctx.cfg.loop == Loop.CLOSED and not s.regrasp_xy:
        s = choose_regrasp_spot(ctx, s, sticks, t)
    if not s.regrasp_xy:
        return plan_from(ctx, s, sticks, sticks, target, index, q, t, PickMode.DIRECT)
    gate = ctx.cfg.regrasp_gate()
    spot = s.regrasp_xy
    at_spot = sorted((d for d in sticks if math.dist((d.x, d.y), spot) < gate),
                     key=lambda d: math.dist((d.x, d.y), spot))
    # Every detection there (the report's method can see one stick as two), else stage one.
    mode, first = (PickMode.FROM_SPOT, at_spot) if at_spot else (PickMode.STAGE, sticks)
    attempt = plan_from(ctx, s, first, sticks, target, index, q, t, mode)
    if isinstance(attempt, Planned):
        return attempt
    s = attempt.state
    # A stick at the spot that no longer places from there (turned there past its turns,
    # to a yaw the +90 deg turn cannot reach) is put down there again along the x axis,
    # up to MAX_RESTAGES times a placement, before any stick is placed as it lies (the
    # lab design, seed 5: its top stick, placed as it lay, landed 17 mm off the rest).
    for d in at_spot if s.restaged.count(index) < MAX_RESTAGES else ():
        if math.isfinite(d.yaw_deg):
            attempt = plan_regrasp(ctx, s, d, index, q, t, sticks)
            if isinstance(attempt, Planned):
                planned = attempt.state
                return Planned(dataclasses.replace(planned,
                                                   restaged=planned.restaged + (index,)))
            s = attempt.state
    why = ("the stick at the regrasp spot cannot be placed from there" if at_spot else
           "no stick can be put down at the regrasp spot")
    s = ctx.say_once(s, t, EventKind.REGRASP_SKIPPED,
                     f"placement {index + 1}: {why}; one is placed as it lies", index,
                     sticks_at_spot=len(at_spot))
    return plan_from(ctx, s, [d for d in sticks if all(d is not a for a in at_spot)], sticks,
                     target, index, q, t, PickMode.DIRECT)


def carry_turned_yaw(ctx: PlanningContext, s: TaskState, detections: Detections,
                     t: float) -> tuple[TaskState, Detections]:
    """After a turn of a stick whose yaw was known (Cycle.yaw_known), the stick seen again
    where it was turned, without a yaw the method trusts, at the yaw it was turned to."""
    c = s.cycle
    if c is None or c.aborted or c.kind != CycleKind.TURN or not c.yaw_known:
        return s, detections
    sticks = list(detections.sticks)
    for k, d in enumerate(sticks):
        if not same_stick((d.x, d.y), c.stick_xy) or (
                d.resolved and yaw_trusted(d, ctx.cfg.yaw_trusted_deg)):
            continue
        if not d.resolved and d.reason != ARCSIN_NO_YAW:
            continue   # not seen whole: not read, and not to be picked as if it were
        read = f"reads {d.yaw_deg:.0f} deg" if d.resolved else "has no yaw"
        s = ctx.event(s, t, EventKind.CARRIED_YAW,
                      f"placement {c.placement + 1}: the stick turned at ({d.x:.3f}, "
                      f"{d.y:.3f}) m {read} by the perception; it is taken at the "
                      f"{c.yaw_after_deg:.0f} deg it was turned to", c.placement,
                      stick_xy=(d.x, d.y), read_yaw_deg=d.yaw_deg if d.resolved else None,
                      yaw_deg=c.yaw_after_deg)
        sticks[k] = dataclasses.replace(d, yaw_deg=c.yaw_after_deg, resolved=True,
                                        reason=CARRIED_YAW)
        return s, dataclasses.replace(detections, sticks=tuple(sticks))
    return s, detections


@dataclass(frozen=True)
class Pools:
    """A placement's candidate sticks, each list nearest the aim first: `trusted` (a yaw to
    place from), `untrusted` (read where the method's yaw is biased; closed loop), `unyawed`
    (the report's arcsin gave none; closed loop)."""

    trusted: list[DetectedStick]
    untrusted: list[DetectedStick]
    unyawed: list[DetectedStick]


@dataclass(frozen=True)
class Fallback:
    """One way to move a stick for a placement, tried in FALLBACKS' order: the sticks it is
    for, whether a stick may still be tried that way, and the plan."""

    name: str
    sticks: Callable[[Pools, PickMode], list[DetectedStick]]
    allowed: Callable[[TaskState, DetectedStick], bool]
    plan: Callable[..., Attempt]


def _place(ctx: PlanningContext, s: TaskState, d: DetectedStick, target: Completion, index: int,
           q: np.ndarray, t: float, others: Sequence[DetectedStick], mode: PickMode) -> Attempt:
    """As it lies, or (STAGE) to the regrasp spot first."""
    if mode is PickMode.STAGE:
        return plan_regrasp(ctx, s, d, index, q, t, others)
    return plan_cycle(ctx, s, d, target, index, q, t,
                      REGRASP_TURN_DEG if mode is PickMode.FROM_SPOT else None)


def _turns_left(limit: int) -> Callable[[TaskState, DetectedStick], bool]:
    return lambda s, d: times_turned(s, (d.x, d.y)) < limit


def _always(s: TaskState, d: DetectedStick) -> bool:
    return True


FALLBACKS = (
    # As it lies (a stick with a yaw to place from).
    Fallback("as_it_lies", lambda p, mode: p.trusted, _always, _place),
    # Read where the method's yaw is biased: turned to read true.
    Fallback("align", lambda p, mode: p.untrusted, _turns_left(MAX_TURNS),
             lambda ctx, s, d, target, index, q, t, others, mode:
             plan_align(ctx, s, d, index, q, t, others)),
    # None places as it lies: one turned where it lies first (not when staging).
    Fallback("turn", lambda p, mode: [] if mode is PickMode.STAGE else p.trusted + p.untrusted,
             _turns_left(MAX_TURNS),
             lambda ctx, s, d, target, index, q, t, others, mode:
             plan_turn(ctx, s, d, target, index, q, t, others)),
    # None at all: one the report's arcsin could not yaw, turned (the closed loop sees it
    # again; the open loop could not).
    Fallback("blind_turn", lambda p, mode: p.unyawed, _turns_left(len(BLIND_TURNS_DEG)),
             lambda ctx, s, d, target, index, q, t, others, mode:
             plan_blind_turn(ctx, s, d, index, q, t, others)),
    # Nothing else: used as read, the lab's way (up to 20 deg off).
    Fallback("as_read", lambda p, mode: p.untrusted, _always, _place),
)


def pools(ctx: PlanningContext, s: TaskState, sticks: Sequence[DetectedStick], target: Completion, t: float,
          mode: PickMode) -> tuple[TaskState, Pools]:
    """The sticks a placement may use, sorted nearest the aim (nearest the target; STAGE:
    nearest the regrasp spot); a stick on the bridge, avoided or unresolved is left out
    (an unresolved one reported once)."""
    trusted, unyawed, untrusted = [], [], []
    view = ctx.view
    for d in sticks:
        xy = (d.x, d.y)
        if on_bridge(view, d, s.built) and not lost_on_site(view, d, s.built, s.dropped_at):
            continue
        if any(same_stick(xy, a) for a in s.avoid):
            continue
        if not d.resolved:
            if d.reason == ARCSIN_NO_YAW and ctx.cfg.loop == Loop.CLOSED:
                s = ctx.report_once(s, t, EventKind.UNRESOLVED_STICK, xy,
                                    f"stick at ({d.x:.3f}, {d.y:.3f}) m not resolved by "
                                    f"perception ({d.reason}); turned where it lies to be "
                                    "seen again if no other stick is left",
                                    stick_xy=xy, reason=d.reason, turned=True)
                unyawed.append(d)
                continue
            s = ctx.report_once(s, t, EventKind.UNRESOLVED_STICK, xy,
                                f"stick at ({d.x:.3f}, {d.y:.3f}) m not resolved by "
                                f"perception ({d.reason}); not picked",
                                stick_xy=xy, reason=d.reason, turned=False)
            continue
        if ctx.cfg.loop == Loop.CLOSED and not yaw_trusted(d, ctx.cfg.yaw_trusted_deg):
            untrusted.append(d)
            continue
        trusted.append(d)
    x, y = s.regrasp_xy if mode is PickMode.STAGE else target_pose(ctx.design, target.next)[:2]

    def near(d: DetectedStick) -> float:
        return math.hypot(d.x - x, d.y - y)
    return s, Pools(sorted(trusted, key=near), sorted(untrusted, key=near),
                    sorted(unyawed, key=near))


def plan_from(ctx: PlanningContext, s: TaskState, sticks: Sequence[DetectedStick],
              all_sticks: Sequence[DetectedStick], target: Completion,
              index: int, q: np.ndarray, t: float, mode: PickMode) -> Attempt:
    """The first stick and way that plans, in FALLBACKS' order, each way's sticks nearest
    first: placed as it lies (DIRECT), put down at the regrasp spot (STAGE), from the spot
    (FROM_SPOT); else aligned, turned, turned blind, or placed as read."""
    s, pool = pools(ctx, s, sticks, target, t, mode)
    for fallback in FALLBACKS:
        for d in fallback.sticks(pool, mode):
            if not fallback.allowed(s, d):
                continue
            attempt = fallback.plan(ctx, s, d, target, index, q, t, all_sticks, mode)
            if isinstance(attempt, Planned):
                return attempt
            s = attempt.state
    return Declined(s, "no stick plans")
