"""Choosing and planning the next stick: a lost stick on the towers first, then the
re-solved next placement with the nearest stick that plans (as it lies, or turned where it
lies first)."""

from __future__ import annotations

import dataclasses
import itertools
import math
import re

import numpy as np

from drake_bridge import lab
from drake_bridge.design.bridge import BridgeDesign
from drake_bridge.motion.primitives import PlanningError
from drake_bridge.motion.rotation import RotationError, plan_rotation
from drake_bridge.perception.detection import ARCSIN_NO_YAW, axis_from_x_deg
from drake_bridge.perception.system import Detections
from drake_bridge.robot import MIN_PICK_RADIUS, base_radius
from drake_bridge.scenario import Random, StickPose, footprint_gap, stick_fits
from drake_bridge.task.context import PlanningContext
from drake_bridge.task.measure import measure_last
from drake_bridge.task.open_loop import open_loop_view
from drake_bridge.task.receding import (
    Completion,
    target_pose,
)
from drake_bridge.task.state import (
    BLIND_TURNS_DEG,
    BUILT_SEEN,
    CARRIED_YAW,
    CLEAR_GRID,
    FALL_ZONE,
    MAX_REBUILDS,
    MAX_RESTAGES,
    MAX_TURNS,
    REGRASP_TURN_DEG,
    REGRASP_YAW_DEG,
    RELEASE_GATE,
    TURN_CLEARANCE,
    TURN_STEPS_DEG,
    Phase,
    PlacementRecord,
    TaskState,
    make_cycle,
    same_stick,
    seen_whole,
    times_turned,
)


def _say_once(ctx: PlanningContext, s: TaskState, t, kind: str, detail: str,
              placement: int | None) -> TaskState:
    """An event said once per placement (None: once per build): a retry of the same
    placement (another stick, a stick turned first) plans from the same completion and
    would repeat the re-plan's word; every frame carries the same marker check."""
    if any(e.kind == kind and e.placement == placement for e in s.events):
        return s
    return ctx.event(s, t, kind, detail, placement)


def observe_and_plan(ctx: PlanningContext, s: TaskState, detections: Detections, q,
                     t: float) -> TaskState:
    m = detections.marker_shift
    if m is not None and m.moved:
        s = _say_once(ctx, s, t, "camera_moved",
                      f"the table markers are seen {1000 * -m.shift[0]:+.1f} mm in x, "
                      f"{1000 * -m.shift[1]:+.1f} mm in y from where the calibration "
                      f"puts them ({m.markers} markers; chance: {1000 * m.noise:.1f} mm): "
                      "the camera moved after its calibration; every detection is "
                      f"corrected by the markers (residual {1000 * m.residual_rms:.1f} mm)",
                      None)
    if ctx.cfg.loop == "open":
        s, detections = open_loop_view(ctx, s, detections, t)
    elif s.cycle is not None and not s.cycle.aborted and s.cycle.kind == "place":
        s = measure_last(ctx, s, detections, t)
        if s.phase is not Phase.OBSERVE:
            return s
    else:
        s, detections = carry_turned_yaw(ctx, s, detections, t)
    s = dataclasses.replace(s, cycle=None)
    index = s.next_placement
    fallen = None
    if ctx.cfg.loop == "closed":
        fallen = ctx.fallen_from_towers(detections, s)
        s = dataclasses.replace(s, seen_before=tuple((d.x, d.y) for d in detections.sticks))
    if fallen is not None:
        m, d = fallen
        what = (f"placement {index + 1}: built stick {m.placement + 1} (level {m.level}) is "
                f"not seen where it was measured, and a stick lies beside the bridge's site, "
                f"({d.x:.3f}, {d.y:.3f}) m, {1000 * ctx.built_seen(d, s):.0f} mm from every "
                "built stick: the towers fell")
        if s.rebuilds >= MAX_REBUILDS:
            s = ctx.event(s, t, "bridge_fell", what + "; the build stops", index)
            return ctx.stop(s, t, "the towers fell")
        lost = ctx.fallen_sticks(detections, s)
        unsure = ctx.unverified(detections, [b for b in s.built if b not in lost])
        if unsure:
            s = ctx.event(s, t, "bridge_fell",
                          what + f"; built stick {unsure[0].placement + 1} is not seen within "
                          f"{1000 * BUILT_SEEN:.0f} mm of where it was measured, so what "
                          "still stands is not known; the build stops", index)
            return ctx.stop(s, t, "the towers fell")
        s, index = rebuild(ctx, s, detections, lost, t, what)
    foreign = ctx.dropped_on_towers(detections, s)
    if foreign:
        d = foreign[0]
        where = (f"seen at ({d.x:.3f}, {d.y:.3f}) m"
                 + (f", yaw {d.yaw_deg:.0f} deg" if d.resolved else f" ({d.reason})"))
        tries = s.clear_tries
        planned = None
        if seen_whole(d) and tries < 2:
            planned, s = plan_clear(ctx, s, d, index, q, t, detections.sticks, where)
        if planned is not None:
            return planned
        s = ctx.event(s, t, "stick_on_bridge",
                        f"placement {index + 1}: a stick lost in the carry lies on the built "
                        f"towers, {where}; it cannot be picked off"
                        + (f" ({tries} tries)" if tries else
                           " (not seen whole, or no move lifts it clear)")
                        + ": the build stops", index)
        return ctx.stop(s, t, "a dropped stick lies on the built towers")
    if index >= len(ctx.targets):
        return ctx.stop(s, t, "built")
    target = ctx.completion(s, index)
    if target.collapse_predicted:
        s = ctx.event(s, t, "predicted_collapse",
                        f"placement {index + 1}: the analysis predicts the build falls with "
                        f"every completion searched (best margin "
                        f"{target.margin_mm:.2f} mm); the build stops", index)
        return ctx.stop(s, t, "predicted collapse")
    if not target.robust and (ctx.cfg.loop == "closed" or index == 0):
        s = _say_once(ctx, s, t, "no_robust_completion",
                      f"placement {index + 1}: no completion keeps the required "
                      f"{target.required_margin_mm:.2f} mm margin in every stage; the best "
                      f"found keeps {target.margin_mm:.2f} mm (the design's offsets "
                      f"{target.design_margin_mm:.2f} mm); placing into it", index)
    shift = target.shift_mm(ctx.design)
    moved = [round(p.y_mm - ctx.design.placements[j].y_mm, 1) for p, j in
             zip(target.placements[1:], target.indices[1:])]
    if abs(shift) > 1e-9 or any(moved):
        s = _say_once(ctx, s, t, "replanned",
                      f"placement {index + 1}: {shift:+.1f} mm from its design offset, "
                      f"{target.margin_mm:.2f} mm margin (design offsets: "
                      f"{target.design_margin_mm:.2f} mm); the later ones moved "
                      f"{max(map(abs, moved), default=0.0):.1f} mm at most", index)
    planned, s = _plan_next(ctx, s, detections.sticks, target, index, q, t)
    if planned is not None:
        return planned
    s = ctx.event(s, t, "no_stick",
                    f"placement {index + 1}: no detected stick can be picked and placed there",
                    index)
    return ctx.stop(s, t, f"no stick left for placement {index + 1}")


def rebuild(ctx: PlanningContext, s: TaskState, detections, lost, t: float, what: str):
    """After a fall, what still stands verified (ctx.unverified): every built stick the
    fall took (`lost`, ctx.fallen_sticks) is forgotten, and the build goes on from the
    first of them; the sticks still standing keep their places and are skipped (the
    re-plan takes them as they stand), and a fallen one lying on the site is picked up
    like one lost in the carry. (the new state, the placement to make next)"""
    first = min(m.placement for m in lost)
    s = dataclasses.replace(s, built=tuple(m for m in s.built if m not in lost),
                            next_placement=first, rebuilds=s.rebuilds + 1)
    # A fallen stick lying on the site, where the bridge goes, is picked up from there.
    x0, x1, y0, y1 = ctx.site
    on_site = tuple((d.x, d.y) for d in detections.sticks
                    if x0 <= d.x <= x1 and y0 <= d.y <= y1 and not ctx.is_built(d, s))
    s = dataclasses.replace(s, dropped_at=s.dropped_at + on_site)
    s = ctx.event(s, t, "bridge_fell",
                  what + f"; built sticks {', '.join(str(m.placement + 1) for m in lost)} "
                  f"are gone, the rest stand: the build goes on from placement {first + 1}, "
                  "around the sticks that still stand", first)
    return s, first


def _plan_next(ctx: PlanningContext, s: TaskState, sticks, target: Completion, index: int,
               q, t: float):
    """The next move for placement `index`: (the new state in 'execute', s) or (None, s).
    Regrasping (PlannerConfig.regrasp), a stick at the regrasp spot is placed from there
    (with the cup turning REGRASP_TURN_DEG); with none there, one is put down there
    first. Without a spot, or when nothing plans that way, a stick is placed as it lies."""
    if ctx.cfg.regrasp and ctx.cfg.loop == "closed" and not s.regrasp_xy:
        s = choose_regrasp_spot(ctx, s, sticks, t)
    if not s.regrasp_xy:
        return _plan_from(ctx, s, sticks, sticks, target, index, q, t, "direct")
    gate = ctx.cfg.regrasp_gate()
    spot = s.regrasp_xy
    at_spot = sorted((d for d in sticks if math.dist((d.x, d.y), spot) < gate),
                     key=lambda d: math.dist((d.x, d.y), spot))
    # Every detection there (the report's method can see one stick as two), else stage one.
    mode, first = ("from_spot", at_spot) if at_spot else ("stage", sticks)
    planned, s = _plan_from(ctx, s, first, sticks, target, index, q, t, mode)
    if planned is not None:
        return planned, s
    # A stick at the spot that no longer places from there (turned there past its turns,
    # to a yaw the +90 deg turn cannot reach) is put down there again along the x axis,
    # up to MAX_RESTAGES times a placement, before any stick is placed as it lies (the
    # lab design, seed 5: its top stick, placed as it lay, landed 17 mm off the rest).
    for d in at_spot if s.restaged.count(index) < MAX_RESTAGES else ():
        if math.isfinite(d.yaw_deg):
            planned, s = plan_regrasp(ctx, s, d, index, q, t, sticks)
            if planned is not None:
                return dataclasses.replace(planned, restaged=planned.restaged + (index,)), s
    why = ("the stick at the regrasp spot cannot be placed from there" if at_spot else
           "no stick can be put down at the regrasp spot")
    s = _say_once(ctx, s, t, "regrasp_skipped",
                  f"placement {index + 1}: {why}; one is placed as it lies", index)
    return _plan_from(ctx, s, [d for d in sticks if all(d is not a for a in at_spot)], sticks,
                      target, index, q, t, "direct")


def _yaw_trusted(ctx: PlanningContext, d) -> bool:
    """Whether detection d's yaw is one to place from: read where the method is trusted
    (within yaw_trusted_deg of the x axis), or carried from a turn (CARRIED_YAW)."""
    return d.reason == CARRIED_YAW or \
        abs(axis_from_x_deg(d.yaw_deg)) <= ctx.cfg.yaw_trusted_deg + 1e-9


def carry_turned_yaw(ctx: PlanningContext, s: TaskState, detections: Detections,
                     t: float) -> tuple[TaskState, Detections]:
    """After a turn of a stick whose yaw was known (Cycle.yaw_known), the stick seen again
    where it was turned, without a yaw the method trusts, at the yaw it was turned to."""
    c = s.cycle
    if c is None or c.aborted or c.kind != "turn" or not c.yaw_known:
        return s, detections
    sticks = list(detections.sticks)
    for k, d in enumerate(sticks):
        if not same_stick((d.x, d.y), c.stick_xy) or (d.resolved and _yaw_trusted(ctx, d)):
            continue
        if not d.resolved and d.reason != ARCSIN_NO_YAW:
            continue   # not seen whole: not read, and not to be picked as if it were
        read = f"reads {d.yaw_deg:.0f} deg" if d.resolved else "has no yaw"
        s = ctx.event(s, t, "carried_yaw",
                      f"placement {c.placement + 1}: the stick turned at ({d.x:.3f}, "
                      f"{d.y:.3f}) m {read} by the perception; it is taken at the "
                      f"{c.yaw_after_deg:.0f} deg it was turned to", c.placement)
        sticks[k] = dataclasses.replace(d, yaw_deg=c.yaw_after_deg, resolved=True,
                                        reason=CARRIED_YAW)
        return s, dataclasses.replace(detections, sticks=tuple(sticks))
    return s, detections


def _plan_from(ctx: PlanningContext, s: TaskState, sticks, all_sticks, target: Completion,
               index: int, q, t: float, mode: str):
    """The first of `sticks` that plans, nearest first (nearest the target; "stage": nearest
    the regrasp spot): as it lies ("direct"), put down at the regrasp spot ("stage"), from
    the spot ("from_spot"); else one turned where it lies first (to be read true, or to be
    placed). (the new state in 'execute', s) or (None, s)."""
    candidates, unyawed, untrusted = [], [], []
    for d in sticks:
        xy = (d.x, d.y)
        if ctx.on_bridge(d, s) and not ctx.lost_on_site(d, s):
            continue
        if any(same_stick(xy, a) for a in s.avoid):
            continue
        if not d.resolved:
            if d.reason == ARCSIN_NO_YAW and ctx.cfg.loop == "closed":
                s = ctx.report_once(s, t, "unresolved_stick", xy,
                                    f"stick at ({d.x:.3f}, {d.y:.3f}) m not resolved by "
                                    f"perception ({d.reason}); turned where it lies to be "
                                    "seen again if no other stick is left")
                unyawed.append(d)
                continue
            s = ctx.report_once(s, t, "unresolved_stick", xy,
                                  f"stick at ({d.x:.3f}, {d.y:.3f}) m not resolved by "
                                  f"perception ({d.reason}); not picked")
            continue
        if ctx.cfg.loop == "closed" and not _yaw_trusted(ctx, d):
            untrusted.append(d)
            continue
        candidates.append(d)
    x, y = s.regrasp_xy if mode == "stage" else target_pose(ctx.design, target.next)[:2]
    near = lambda d: math.hypot(d.x - x, d.y - y)  # noqa: E731
    others = all_sticks
    candidates.sort(key=near)
    unyawed.sort(key=near)
    untrusted.sort(key=near)
    def place(d):   # as it lies, or (stage) to the regrasp spot first
        if mode == "stage":
            return plan_regrasp(ctx, s, d, index, q, t, others)
        return plan_cycle(ctx, s, d, target, index, q, t,
                          REGRASP_TURN_DEG if mode == "from_spot" else None)

    for d in candidates:
        planned, s = place(d)
        if planned is not None:
            return planned, s
    for d in untrusted:  # read where the method's yaw is biased: turned to read true
        if times_turned(s, (d.x, d.y)) >= MAX_TURNS:
            continue
        planned, s = plan_align(ctx, s, d, index, q, t, others)
        if planned is not None:
            return planned, s
    for d in (candidates + untrusted) if mode != "stage" else ():  # none places as it
        #                                              lies: turn one where it lies first
        if times_turned(s, (d.x, d.y)) >= MAX_TURNS:
            continue
        planned, s = plan_turn(ctx, s, d, target, index, q, t, others)
        if planned is not None:
            return planned, s
    for d in unyawed:  # none at all: turn one the report's arcsin could not yaw (the
        #                closed loop sees it again; the open loop could not)
        if times_turned(s, (d.x, d.y)) >= len(BLIND_TURNS_DEG):
            continue
        planned, s = plan_blind_turn(ctx, s, d, index, q, t, others)
        if planned is not None:
            return planned, s
    for d in untrusted:  # nothing else: used as read, the lab's way (up to 20 deg off)
        planned, s = place(d)
        if planned is not None:
            return planned, s
    return None, s


def _table_spots(ctx: PlanningContext, x: float, y: float, s: TaskState | None = None):
    """Spots on the table where random layouts put sticks to pick, nearest (x, y) first,
    FALL_ZONE and more out of the bridge's site, where a top-down pick does not fold the arm
    onto its base, and where a stick of any yaw keeps off the regrasp spot (of s)."""
    x0, x1, y0, y1 = Random().region
    spots = [(float(sx), float(sy)) for sx in np.arange(x0, x1 + 1e-9, CLEAR_GRID)
             for sy in np.arange(y0, y1 + 1e-9, CLEAR_GRID)]
    spots.sort(key=lambda p: math.hypot(p[0] - x, p[1] - y))
    site = ctx.site
    for sx, sy in spots:
        if site[0] - FALL_ZONE <= sx <= site[1] + FALL_ZONE and \
                site[2] - FALL_ZONE <= sy <= site[3] + FALL_ZONE:
            continue
        if base_radius(ctx.kin, sx, sy) < MIN_PICK_RADIUS + 0.02:
            continue
        if s is not None and s.regrasp_xy and \
                _spot_gap(ctx, s.regrasp_xy, sx, sy, math.nan) < 0.0:
            continue
        yield sx, sy


def plan_clear(ctx: PlanningContext, s: TaskState, d, index: int, q, t: float, others,
               where: str):
    """Pick a stick lying on the towers off them (its top at its resting level) and put
    it down on the table at the nearest free spot, out of the bridge's site and clear
    of the other sticks: (the new state in 'execute', s) or (None, s)."""
    level = ctx.resting_level(d, s)
    top_z = level * lab.STICK_HEIGHT
    px, py = ctx.at_height(d, top_z)
    built = ctx.built_centres(s)
    tried = 0
    for sx, sy in _table_spots(ctx, px, py, s):
        footprint = StickPose(sx, sy, d.yaw_deg)
        if not stick_fits(footprint, ctx.scenario.markers) or any(
                footprint_gap(footprint, StickPose(o.x, o.y, o.yaw_deg)) < TURN_CLEARANCE
                for o in others if o is not d and math.isfinite(o.yaw_deg)):
            continue
        place_xyz = (float(sx), float(sy), lab.STICK_HEIGHT)
        splits = ctx.splits(d, place_xyz, d.yaw_deg, pick_z=top_z)
        found, _ = ctx.placements.plan(StickPose(px, py, d.yaw_deg), (px, py), splits,
                                       place_xyz, ctx.design, 0, q, t, slide_in=False,
                                       built=built, pick_top_z=top_z)
        tried += 1
        if found is None:
            if tried >= 8:
                break
            continue
        move, home, trajectory = found.move, found.home, found.trajectory
        cycle = make_cycle(index, (d.x, d.y), (px, py), move, home, kind="clear")
        s = ctx.event(s, t, "stick_off_bridge",
                        f"placement {index + 1}: a stick lost in the carry lies on the built "
                        f"towers ({where}, resting at level {level}); it is picked off "
                        f"and put down at ({sx:.3f}, {sy:.3f}) m", index)
        s = dataclasses.replace(s, clear_tries=s.clear_tries + 1)
        s = ctx.send(s, t, "clear", index, move, trajectory, home.end_time())
        return dataclasses.replace(s, phase=Phase.EXECUTE, trajectory=trajectory,
                                   suction=tuple(move.suction), cycle=cycle), s
    return None, s


def plan_cycle(ctx: PlanningContext, s: TaskState, d, target: Completion, index: int, q,
               t: float, turn_deg: float | None = None):
    """(the new state in 'execute', s) if the stick could be planned, else (None, s).
    With `turn_deg`, the moves whose cup turns by it (within 45 deg) are tried first, and
    the placement is recorded as regrasped only if one of them plans."""
    x, y, z, yaw = target_pose(ctx.design, target.next)
    top_z = z + lab.STICK_HEIGHT / 2
    stick = StickPose(d.x, d.y, d.yaw_deg)
    attempt = ctx.attempts(s, (d.x, d.y)) + 1
    r = base_radius(ctx.kin, d.x, d.y)
    if r < MIN_PICK_RADIUS:
        s = ctx.report_once(s, t, "unreachable_stick", (d.x, d.y),
                              f"stick at ({d.x:.3f}, {d.y:.3f}) m is {r:.3f} m from the "
                              f"arm's base axis (< {MIN_PICK_RADIUS} m: a top-down pick "
                              "there folds the arm onto its base)")
        return None, dataclasses.replace(s, avoid=s.avoid + ((d.x, d.y),))
    splits = ctx.splits(d, (x, y, top_z), math.degrees(yaw))
    turns_by = lambda p: turn_deg is not None and \
        abs((p.turn_deg - turn_deg + 180.0) % 360.0 - 180.0) <= 45.0  # noqa: E731
    splits.sort(key=lambda p: not turns_by(p))   # stable: the rule's order otherwise
    if not splits:
        s = ctx.report_once(s, t, "unreachable_stick", (d.x, d.y),
                              f"stick at ({d.x:.3f}, {d.y:.3f}) m: no pick/place split "
                              "turns it onto the placement within the joint limits")
        s = dataclasses.replace(s, avoid=s.avoid + ((d.x, d.y),))
        return None, s
    pick = (d.x, d.y)
    built_design = BridgeDesign(ctx.design.name,
                                ctx.built_placements(s)
                                + [target.next],
                                ctx.design.centre_xy)
    found, errors = ctx.placements.plan(stick, pick, splits, (x, y, top_z), built_design,
                                        index, q, t)
    if found is None:
        s = ctx.report_once(s, t, "plan_failed", (d.x, d.y),
                              f"placement {index + 1} with the stick at ({d.x:.3f}, {d.y:.3f})"
                              f" m: {'; '.join(errors)}", index)
        return None, s
    move, home, trajectory = found.move, found.home, found.trajectory
    kind, note, split = found.kind, found.note, found.split
    if errors:   # splits tried first that did not plan (TOPPRA's own log line is kept quiet)
        s = ctx.event(s, t, "split_retried",
                      f"placement {index + 1}: {'; '.join(errors)}; planned with the split "
                      f"turning {split.turn_deg:+.0f} deg instead", index)
    if note:
        s = ctx.event(s, t, "slide_in" if kind == "slide_in" else "slide_in_fallback",
                        note, index)
    cycle = make_cycle(index, (d.x, d.y), pick, move, home)
    suction = tuple(move.suction)
    design_pose = ctx.targets[index]
    record = PlacementRecord(index, target.next.level, tuple(design_pose),
                             (x, y, z, yaw), target.shift_mm(ctx.design), target.margin_mm,
                             None, kind, completion=target, regrasped=turns_by(split))
    ctx.say(f"t = {t:6.1f} s  placement {index + 1} of {len(ctx.targets)}: stick at "
              f"({d.x:.3f}, {d.y:.3f}) m, turn {split.turn_deg:+.0f} deg, {kind}"
              + (f" (attempt {attempt})" if attempt > 1 else ""))
    attempts = tuple((k, n) for k, n in s.attempts if not same_stick(k, (d.x, d.y))) + \
        (((d.x, d.y), attempt),)
    sent = ctx.send(s, t, "place", index, move, trajectory, home.end_time())
    return dataclasses.replace(sent, phase=Phase.EXECUTE, trajectory=trajectory,
                               suction=suction, cycle=cycle,
                               records=s.records + (record,), attempts=attempts), s


def plan_turn(ctx: PlanningContext, s: TaskState, d, target: Completion, index: int, q,
              t: float, others):
    """Turn a stick no split can place where it lies (pick, turn by TURN_STEPS_DEG,
    put down), when the placement then plans from its new yaw and its turned footprint
    keeps clear of the other sticks: (the new state in 'execute', s) or (None, s)."""
    x, y, z, yaw = target_pose(ctx.design, target.next)
    place_xyz = (x, y, z + lab.STICK_HEIGHT / 2)
    here = (d.x, d.y, lab.STICK_HEIGHT)
    built = ctx.built_centres(s)
    for delta in TURN_STEPS_DEG:
        turned = dataclasses.replace(d, yaw_deg=d.yaw_deg + delta)
        if not _clear_to_turn(ctx, s, d, [StickPose(d.x, d.y, turned.yaw_deg)], others):
            continue
        if ctx.placements.plan(StickPose(d.x, d.y, turned.yaw_deg), (d.x, d.y),
                               ctx.splits(turned, place_xyz, math.degrees(yaw)), place_xyz,
                               ctx.design, 0, q, t, slide_in=False, built=built)[0] is None:
            continue
        found, _ = ctx.placements.plan(StickPose(d.x, d.y, d.yaw_deg), (d.x, d.y),
                                       turn_splits(ctx, here, d.yaw_deg, turned.yaw_deg),
                                       here, ctx.design, 0, q, t, slide_in=False, built=built)
        if found is None:
            continue
        s = ctx.event(s, t, "turned_stick",
                        f"placement {index + 1}: no split places the stick at ({d.x:.3f}, "
                        f"{d.y:.3f}) m from its yaw {d.yaw_deg:.0f} deg; it is turned "
                        f"{delta:+.0f} deg where it lies first", index)
        turning = start_turn(ctx, s, t, index, d, found, turned.yaw_deg,
                             yaw_known=_yaw_trusted(ctx, d))
        # A failed plan from the new yaw is news: report it again.
        here = (d.x, d.y)
        return dataclasses.replace(turning, reported=tuple(
            (k, w) for k, w in turning.reported
            if not (k == "plan_failed" and same_stick(w, here)))), s
    return None, s


def start_turn(ctx: PlanningContext, s: TaskState, t: float, index: int, d, found,
               yaw_after_deg: float = math.nan, put_xy=None, kind: str = "turn",
               yaw_known: bool = False) -> TaskState:
    """The state that executes a planned turn of stick `d` where it lies (its pick and its
    put-down both at d; or put down at put_xy), the stick remembered as turned once more
    (where it lay and where it is put). kind "regrasp": put down at the regrasp spot, a
    new stick there (nothing is remembered). `yaw_known`: d's yaw was read where the
    method is trusted, so the stick lies at yaw_after_deg (CARRIED_YAW)."""
    put_xy = (d.x, d.y) if put_xy is None else tuple(put_xy)
    move, home, trajectory = found.move, found.home, found.trajectory
    cycle = dataclasses.replace(
        make_cycle(index, (d.x, d.y), (d.x, d.y), move, home, kind=kind),
        yaw_after_deg=yaw_after_deg, yaw_known=yaw_known)
    s = ctx.send(s, t, kind, index, move, trajectory, home.end_time())
    turned = () if kind == "regrasp" else \
        (((d.x, d.y),) + ((put_xy,) if put_xy != (d.x, d.y) else ()),)
    return dataclasses.replace(
        s, phase=Phase.EXECUTE, trajectory=trajectory, suction=tuple(move.suction),
        cycle=cycle, turned=s.turned + turned)


def _spot_gap(ctx: PlanningContext, spot, x: float, y: float, yaw_deg: float) -> float:
    """How far (m) a stick at (x, y, yaw; nan: any yaw) keeps beyond what the regrasp spot
    needs clear (negative: too near): TURN_CLEARANCE around a stick put down there, which
    lands within RELEASE_GATE plus the pipeline's expected error of it (the cup held it as
    far off as the camera erred where it was picked). Anything that keeps this clear is
    also seen farther from the spot than the regrasp gate, for the pipelines measured."""
    sx, sy = spot
    room = TURN_CLEARANCE + RELEASE_GATE + ctx.cfg.position_error
    if not math.isfinite(yaw_deg):   # unknown yaw: the disc it may cover
        reach = math.hypot(lab.STICK_LENGTH, lab.STICK_WIDTH) / 2
        return math.hypot(x - sx, y - sy) - 2 * reach - room
    return footprint_gap(StickPose(sx, sy, REGRASP_YAW_DEG), StickPose(x, y, yaw_deg)) - room


def choose_regrasp_spot(ctx: PlanningContext, s: TaskState, sticks, t: float) -> TaskState:
    """The regrasp spot, chosen once, at the first frame where one is clear: the table spot
    nearest the bridge's centre on the arm's side of it (nearer the arm's base axis than
    any of the site: the carries to and from it never pass over the towers) where a stick
    put down along the x axis, anywhere within the regrasp gate, keeps TURN_CLEARANCE from
    every stick seen and fits beside the markers. None clear: sticks are placed as they
    lie (said once) until the picks clear one (measured: a layout of 11 sticks left none
    at the first frame, lab + lab seed 12, and the build stopped at its sixth)."""
    hx, hy = ctx.design.centre_xy
    x0, x1, y0, y1 = ctx.site
    edge = [(x, y) for x in np.linspace(x0, x1, 5) for y in np.linspace(y0, y1, 21)]
    site_radius = min(base_radius(ctx.kin, x, y) for x, y in edge)
    for sx, sy in _table_spots(ctx, hx, hy):
        if base_radius(ctx.kin, sx, sy) + lab.STICK_LENGTH / 2 >= site_radius:
            continue
        if not stick_fits(StickPose(sx, sy, REGRASP_YAW_DEG), ctx.scenario.markers):
            continue
        if all(_spot_gap(ctx, (sx, sy), d.x, d.y, d.yaw_deg) >= 0.0 for d in sticks):
            s = dataclasses.replace(s, regrasp_xy=(sx, sy))
            return ctx.event(s, t, "regrasp_spot",
                             f"every stick is put down at ({sx:.3f}, {sy:.3f}) m along the x "
                             "axis first and picked from there: the camera's error is the "
                             "same for every stick there, so each carries the same offset "
                             "from the cup")
    return _say_once(ctx, s, t, "regrasp_skipped",
                     "no table spot on the arm's side of the bridge is clear of every stick "
                     "by the pipeline's error: sticks are placed as they lie until one is",
                     None)


def plan_regrasp(ctx: PlanningContext, s: TaskState, d, index: int, q, t: float, others):
    """Pick stick d where it lies and put it down at the regrasp spot along the x axis (the
    end nearer its reading's, the smaller turn): (the new state in 'execute', s) or
    (None, s). Whatever the planner remembered at the spot (attempts, turns) was of the
    sticks before it."""
    sx, sy = s.regrasp_xy
    yaw_to = REGRASP_YAW_DEG if math.cos(math.radians(d.yaw_deg - REGRASP_YAW_DEG)) >= 0 \
        else REGRASP_YAW_DEG + 180.0
    found, _, _ = _plan_turn(ctx, s, d, q, t, [(sx, sy)], d.yaw_deg, yaw_to)
    if found is None:
        return None, s
    gate = ctx.cfg.regrasp_gate()
    near = lambda w: math.dist(w, (sx, sy)) < gate  # noqa: E731
    s = dataclasses.replace(
        s, attempts=tuple(a for a in s.attempts if not near(a[0])),
        turned=tuple(turn for turn in s.turned if not any(near(w) for w in turn)),
        avoid=tuple(w for w in s.avoid if not near(w)),
        reported=tuple(r for r in s.reported if not near(r[1])))
    s = ctx.event(s, t, "regrasp",
                  f"placement {index + 1}: the stick at ({d.x:.3f}, {d.y:.3f}) m is put down "
                  f"at the regrasp spot ({sx:.3f}, {sy:.3f}) m, to be picked from there", index)
    return start_turn(ctx, s, t, index, d, found, yaw_to, put_xy=(sx, sy), kind="regrasp"), s


def _clear_to_turn(ctx: PlanningContext, s: TaskState, d, may_lie, others) -> bool:
    """Whether every footprint the turned stick may cover keeps TURN_CLEARANCE from the
    other sticks seen with a yaw, fits beside the markers and (unless it lies at the regrasp
    spot) keeps off the regrasp spot."""
    if s.regrasp_xy and math.dist((d.x, d.y), s.regrasp_xy) >= ctx.cfg.regrasp_gate() and \
            any(_spot_gap(ctx, s.regrasp_xy, p.x, p.y, p.yaw_deg) < 0.0 for p in may_lie):
        return False
    for o in others:
        if o is d or not math.isfinite(o.yaw_deg):
            continue
        other = StickPose(o.x, o.y, o.yaw_deg)
        if min(footprint_gap(p, other) for p in may_lie) < TURN_CLEARANCE:
            return False
    return all(stick_fits(p, ctx.scenario.markers) for p in may_lie)


def plan_align(ctx: PlanningContext, s: TaskState, d, index: int, q, t: float, others):
    """Turn a stick whose yaw the perception method reads where it is biased (farther
    than `yaw_trusted_deg` from the x axis; the report's arcsin reads 57 deg for a stick at
    40) by minus its reading's angle from the x axis, to be seen again where the reading is
    true (a stick at 40 deg, read 57, is turned to -17 and read -18): where it lies if its
    turned footprint, over every yaw between its reading and the truth the reading allows,
    keeps clear of the others; else, once, carried to the nearest free spot on the table
    and put down turned there (placed as read instead, it would land up to 20 deg off: lab
    + lab seed 12's level-2 stick, 26 deg off, tipped the tower three placements later).
    (the new state in 'execute', s) or (None, s)."""
    delta = -axis_from_x_deg(d.yaw_deg)
    after = d.yaw_deg + delta

    def may_lie(x, y):
        return [StickPose(x, y, a) for a in np.linspace(after - 20.0, after + 20.0, 5)]

    spots = _put_down_spots(
        ctx, s, d, _clear_to_turn(ctx, s, d, may_lie(d.x, d.y), others),
        lambda x, y: _clear_to_turn(ctx, s, d, may_lie(x, y), others))
    found, (sx, sy), tried = _plan_turn(ctx, s, d, q, t, spots, d.yaw_deg, after)
    if found is None:
        return None, _turn_failed(ctx, s, t, index, d, tried)
    where = ("where it lies" if (sx, sy) == (d.x, d.y) else
             f"and put down at ({sx:.3f}, {sy:.3f}) m, too near others where it lies,")
    s = ctx.event(s, t, "aligned_stick",
                  f"placement {index + 1}: the stick at ({d.x:.3f}, {d.y:.3f}) m reads "
                  f"{d.yaw_deg:.0f} deg, {abs(delta):.0f} deg from the x axis, where the "
                  f"perception's yaw is biased (trusted within "
                  f"{ctx.cfg.yaw_trusted_deg:.0f} deg); it is turned {delta:+.0f} deg "
                  f"{where} to be seen again", index)
    return start_turn(ctx, s, t, index, d, found, after, put_xy=(sx, sy)), s


def turn_splits(ctx: PlanningContext, here, yaw_from_deg: float, yaw_to_deg: float,
                there=None) -> list:
    """The rotation splits that turn a stick lying at `here` from one yaw to another where
    it lies (or put down at `there`), one per bias: the rule's own split can turn the cup
    through a yaw out of reach."""
    there = here if there is None else there
    splits = []
    for bias in np.arange(-180.0, 180.0, 30.0):
        try:
            splits.append(plan_rotation(ctx.kin, here, there, yaw_from_deg, yaw_to_deg, bias,
                                        False, biases=[bias]))
        except (RotationError, PlanningError):
            continue
    return splits


def plan_blind_turn(ctx: PlanningContext, s: TaskState, d, index: int, q, t: float, others):
    """Turn a stick the report's arcsin gave no yaw (its axis is within 45 deg of the world
    y axis, so turned by 90 deg it is within 45 deg of x, where the arcsin works; its n-th
    turn is BLIND_TURNS_DEG[n]): picked at its centre and put down where it lies, if every
    yaw it may have keeps the turned footprint clear of the other sticks (a stick of
    unknown yaw: the disc it may cover). Otherwise, once, carried to the nearest free spot
    on the table and put down turned there: lifted straight up it sweeps nothing, and the
    spot is clear of every footprint it may have after the turn. (the new state in
    'execute', s) or (None, s)."""
    turn_deg = BLIND_TURNS_DEG[times_turned(s, (d.x, d.y))]
    reach = math.hypot(lab.STICK_LENGTH, lab.STICK_WIDTH) / 2

    def clear_of_unyawed(x, y):   # another of unknown yaw: the disc it may cover
        return not any(o is not d and not math.isfinite(o.yaw_deg) and
                       math.hypot(o.x - x, o.y - y) < 2 * reach + TURN_CLEARANCE
                       for o in others)

    may_lie = [StickPose(d.x, d.y, a) for a in np.linspace(45.0, 225.0, 9)]  # before, after
    spots = _put_down_spots(
        ctx, s, d, clear_of_unyawed(d.x, d.y) and _clear_to_turn(ctx, s, d, may_lie, others),
        lambda x, y: clear_of_unyawed(x, y) and _clear_to_turn(
            ctx, s, d, [StickPose(x, y, a) for a in np.linspace(135.0, 225.0, 5)], others))
    found, (sx, sy), tried = _plan_turn(ctx, s, d, q, t, spots, 90.0, 90.0 + turn_deg)
    if found is None:
        return None, _turn_failed(ctx, s, t, index, d, tried)
    how = (f"is turned {turn_deg:.0f} deg where it lies" if (sx, sy) == (d.x, d.y) else
           f"lies too near others to be turned there: carried to ({sx:.3f}, {sy:.3f}) m "
           f"and put down turned {turn_deg:.0f} deg,")
    s = ctx.event(s, t, "turned_stick",
                  f"placement {index + 1}: no stick with a yaw is left; the stick at "
                  f"({d.x:.3f}, {d.y:.3f}) m, which the report's arcsin gives no yaw, "
                  f"{how} to be seen again", index)
    return start_turn(ctx, s, t, index, d, found, put_xy=(sx, sy)), s


def _put_down_spots(ctx: PlanningContext, s: TaskState, d, clear_where_it_lies: bool,
                    clear_at):
    """Where stick d may be put down turned: where it lies (if its turn there is clear),
    else, if it was not turned before, up to 8 free table spots, nearest first, where
    clear_at(x, y)."""
    if clear_where_it_lies:
        yield d.x, d.y
    if times_turned(s, (d.x, d.y)):
        return   # carried or turned once already
    yield from itertools.islice((p for p in _table_spots(ctx, d.x, d.y, s) if clear_at(*p)), 8)


def _plan_turn(ctx: PlanningContext, s: TaskState, d, q, t: float, spots,
               yaw_from_deg: float, yaw_to_deg: float):
    """Stick d picked at yaw_from_deg and put down at yaw_to_deg at the first of `spots`
    where that plans: (the plan, its spot, [(spot, errors)] of those tried before), the
    plan and spot None when none does."""
    here = (d.x, d.y, lab.STICK_HEIGHT)
    built = ctx.built_centres(s)   # the same for every spot
    tried = []
    for sx, sy in spots:
        there = (sx, sy, lab.STICK_HEIGHT)
        found, errors = ctx.placements.plan(StickPose(d.x, d.y, yaw_from_deg), (d.x, d.y),
                                            turn_splits(ctx, here, yaw_from_deg, yaw_to_deg,
                                                        there),
                                            there, ctx.design, 0, q, t, slide_in=False,
                                            built=built)
        if found is not None:
            return found, (sx, sy), tried
        tried.append(((sx, sy), errors))
    return None, (None, None), tried


def _turn_failed(ctx: PlanningContext, s: TaskState, t: float, index: int, d, tried):
    """The event (once per stick) that says why no turn of stick d plans: how many
    put-downs and splits were tried, and one split of each kind of failure over them all."""
    if not tried:
        return s
    kinds = {}   # one split per kind of failure (the text after the split, digits aside)
    for (x, y), errors in tried:
        where = "where it lies" if (x, y) == (d.x, d.y) else f"at ({x:.3f}, {y:.3f}) m"
        for e in errors:
            kinds.setdefault(re.sub(r"[-+]?\d[\d.]*", "#", e.partition("): ")[2]),
                             f"{where}: {e}")
    splits = sum(len(errors) for _, errors in tried)
    return ctx.report_once(s, t, "turn_failed", (d.x, d.y),
                           f"placement {index + 1}: no turn of the stick at ({d.x:.3f}, "
                           f"{d.y:.3f}) m plans at {len(tried)} put-down spot(s), "
                           f"{splits} splits; {len(kinds)} kind(s) of failure: "
                           f"{'; '.join(list(kinds.values())[:3]) or 'none'}", index)
