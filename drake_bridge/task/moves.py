"""One option planned: a stick placed (as it lies, or from the regrasp spot), turned where
it lies, aligned to where its yaw reads true, turned blind, put down at the regrasp spot,
or picked off the towers.

Each returns `Planned(state)` (the state that executes the move) or `Declined(state, why)`
(the state with what trying taught: events said, sticks to avoid), never a pair with None.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drake_bridge import lab
from drake_bridge.design.bridge import BridgeDesign
from drake_bridge.geometry import footprint_gap, stick_fits
from drake_bridge.motion.placement import NoPlacement, PlacementRequest, PlannedPlacement
from drake_bridge.motion.primitives import MoveKind
from drake_bridge.motion.rotation import RotationSplit
from drake_bridge.perception.detection import DetectedStick, axis_from_x_deg
from drake_bridge.robot import MIN_PICK_RADIUS, base_radius
from drake_bridge.scenario import StickPose
from drake_bridge.task.belief import at_height, resting_level, yaw_trusted
from drake_bridge.task.context import PlanningContext
from drake_bridge.task.events import EventKind
from drake_bridge.task.put_down import (
    NoPutDown,
    clear_to_turn,
    plan_put_down,
    put_down_spots,
    table_spots,
    turn_failed,
    turn_splits,
)
from drake_bridge.task.receding import Completion, target_pose
from drake_bridge.task.state import (
    BLIND_TURNS_DEG,
    REGRASP_YAW_DEG,
    TURN_CLEARANCE,
    TURN_STEPS_DEG,
    CycleKind,
    Phase,
    PlacementRecord,
    TaskState,
    make_cycle,
    same_stick,
    times_turned,
)


@dataclass(frozen=True)
class Planned:
    """A move was planned: the state that executes it (phase EXECUTE)."""

    state: TaskState


@dataclass(frozen=True)
class Declined:
    """Nothing planned this way: the state with what was learned trying, and why."""

    state: TaskState
    why: str = ""


Attempt = Planned | Declined


def plan_cycle(ctx: PlanningContext, s: TaskState, d: DetectedStick, target: Completion, index: int,
               q: np.ndarray,
               t: float, turn_deg: float | None = None) -> Attempt:
    """Stick d picked where it lies and placed at the completion's next placement: Planned,
    or Declined (the stick then avoided, or its failure reported once). With `turn_deg`,
    the moves whose cup turns by it (within 45 deg) are tried first, and the placement is
    recorded as regrasped only if one of them plans."""
    x, y, z, yaw = target_pose(ctx.design, target.next)
    top_z = z + lab.STICK_HEIGHT / 2
    stick = StickPose(d.x, d.y, d.yaw_deg)
    attempt = ctx.attempts(s, (d.x, d.y)) + 1
    r = base_radius(ctx.kin, d.x, d.y)
    if r < MIN_PICK_RADIUS:
        s = ctx.report_once(s, t, EventKind.UNREACHABLE_STICK, (d.x, d.y),
                            f"stick at ({d.x:.3f}, {d.y:.3f}) m is {r:.3f} m from the "
                            f"arm's base axis (< {MIN_PICK_RADIUS} m: a top-down pick "
                            "there folds the arm onto its base)",
                            stick_xy=(d.x, d.y), base_radius=r)
        return Declined(dataclasses.replace(s, avoid=s.avoid + ((d.x, d.y),)),
                        "too near the arm's base axis")
    splits = ctx.splits(d, (x, y, top_z), math.degrees(yaw))
    def turns_by(p: RotationSplit) -> bool:
        return turn_deg is not None and \
            abs((p.turn_deg - turn_deg + 180.0) % 360.0 - 180.0) <= 45.0
    splits.sort(key=lambda p: not turns_by(p))   # stable: the rule's order otherwise
    if not splits:
        s = ctx.report_once(s, t, EventKind.UNREACHABLE_STICK, (d.x, d.y),
                            f"stick at ({d.x:.3f}, {d.y:.3f}) m: no pick/place split "
                            "turns it onto the placement within the joint limits",
                            stick_xy=(d.x, d.y), splits=0)
        s = dataclasses.replace(s, avoid=s.avoid + ((d.x, d.y),))
        return Declined(s, "no split turns it onto the placement")
    pick = (d.x, d.y)
    built_design = BridgeDesign(ctx.design.name,
                                ctx.built_placements(s)
                                + [target.next],
                                ctx.design.centre_xy)
    found = ctx.placements.plan(PlacementRequest(
        stick=stick, pick_xy=pick, place_xyz=(x, y, top_z), built_design=built_design,
        index=index, q=q, t=t), splits)
    if isinstance(found, NoPlacement):
        s = ctx.report_once(s, t, EventKind.PLAN_FAILED, (d.x, d.y),
                            f"placement {index + 1} with the stick at ({d.x:.3f}, {d.y:.3f})"
                            f" m: {'; '.join(f.describe() for f in found.failures)}", index,
                            stick_xy=(d.x, d.y), failures=[f.to_json() for f in found.failures])
        return Declined(s, "no split plans")
    move, home, trajectory = found.move, found.home, found.trajectory
    kind, note, split = found.kind, found.note, found.split
    if found.failed_first:   # splits tried first that did not plan (TOPPRA's own log line
        #                      is kept quiet)
        s = ctx.event(s, t, EventKind.SPLIT_RETRIED,
                      f"placement {index + 1}: "
                      f"{'; '.join(f.describe() for f in found.failed_first)}; planned with "
                      f"the split turning {split.turn_deg:+.0f} deg instead", index,
                      failures=[f.to_json() for f in found.failed_first], turn_deg=split.turn_deg)
    if note:
        s = ctx.event(s, t, EventKind.SLIDE_IN if kind == MoveKind.SLIDE_IN else
                      EventKind.SLIDE_IN_FALLBACK, f"placement {index + 1}: {note}", index,
                      descent_clearance_mm=None if found.descent_clearance is None else
                      1000 * found.descent_clearance)
    cycle = make_cycle(index, (d.x, d.y), pick, move, home)
    suction = tuple(move.suction)
    dx, dy, dz, dyaw = ctx.targets[index]
    record = PlacementRecord(placement=index, level=target.next.level,
                             design_xyz_yaw_rad=(dx, dy, dz, dyaw),
                             target_xyz_yaw_rad=(x, y, z, yaw),
                             shift_mm=target.shift_mm(ctx.design),
                             predicted_margin_mm=target.margin_mm, kind=kind,
                             completion=target, regrasped=turns_by(split))
    ctx.say(f"t = {t:6.1f} s  placement {index + 1} of {len(ctx.targets)}: stick at "
              f"({d.x:.3f}, {d.y:.3f}) m, turn {split.turn_deg:+.0f} deg, {kind}"
              + (f" (attempt {attempt})" if attempt > 1 else ""))
    attempts = tuple((k, n) for k, n in s.attempts if not same_stick(k, (d.x, d.y))) + \
        (((d.x, d.y), attempt),)
    sent = ctx.send(s, t, CycleKind.PLACE, index, move, trajectory, home.end_time())
    return Planned(dataclasses.replace(sent, phase=Phase.EXECUTE, trajectory=trajectory,
                                       suction=suction, cycle=cycle,
                                       records=s.records + (record,), attempts=attempts))


def plan_turn(ctx: PlanningContext, s: TaskState, d: DetectedStick, target: Completion, index: int,
              q: np.ndarray,
              t: float, others: Sequence[DetectedStick]) -> Attempt:
    """Turn a stick no split can place where it lies (pick, turn by TURN_STEPS_DEG,
    put down), when the placement then plans from its new yaw and its turned footprint
    keeps clear of the other sticks: Planned or Declined."""
    x, y, z, yaw = target_pose(ctx.design, target.next)
    place_xyz = (x, y, z + lab.STICK_HEIGHT / 2)
    here = (d.x, d.y, lab.STICK_HEIGHT)
    built = ctx.built_centres(s)
    for delta in TURN_STEPS_DEG:
        turned = dataclasses.replace(d, yaw_deg=d.yaw_deg + delta)
        if not clear_to_turn(ctx, s, d, [StickPose(d.x, d.y, turned.yaw_deg)], others):
            continue
        placed = ctx.placements.plan(PlacementRequest(
            stick=StickPose(d.x, d.y, turned.yaw_deg), pick_xy=(d.x, d.y),
            place_xyz=place_xyz, built_design=ctx.design, index=0, q=q, t=t, slide_in=False,
            built=built), ctx.splits(turned, place_xyz, math.degrees(yaw)))
        if isinstance(placed, NoPlacement):
            continue
        found = ctx.placements.plan(PlacementRequest(
            stick=StickPose(d.x, d.y, d.yaw_deg), pick_xy=(d.x, d.y), place_xyz=here,
            built_design=ctx.design, index=0, q=q, t=t, slide_in=False, built=built),
            turn_splits(ctx, here, d.yaw_deg, turned.yaw_deg))
        if isinstance(found, NoPlacement):
            continue
        s = ctx.event(s, t, EventKind.TURNED_STICK,
                      f"placement {index + 1}: no split places the stick at ({d.x:.3f}, "
                      f"{d.y:.3f}) m from its yaw {d.yaw_deg:.0f} deg; it is turned "
                      f"{delta:+.0f} deg where it lies first", index,
                      stick_xy=(d.x, d.y), yaw_deg=d.yaw_deg, turn_deg=delta,
                      put_xy=(d.x, d.y))
        turning = start_turn(ctx, s, t, index, d, found, turned.yaw_deg,
                             yaw_known=yaw_trusted(d, ctx.cfg.yaw_trusted_deg))
        # A failed plan from the new yaw is news: report it again.
        return Planned(dataclasses.replace(turning, reported=tuple(
            (k, w) for k, w in turning.reported
            if not (k == EventKind.PLAN_FAILED and same_stick(w, (d.x, d.y))))))
    return Declined(s, "no turn where it lies makes the placement plan")


def start_turn(ctx: PlanningContext, s: TaskState, t: float, index: int, d: DetectedStick,
               found: PlannedPlacement,
               yaw_after_deg: float = math.nan, put_xy: tuple[float, float] | None = None,
               kind: CycleKind = CycleKind.TURN, yaw_known: bool = False) -> TaskState:
    """The state that executes a planned turn of stick `d` where it lies (its pick and its
    put-down both at d; or put down at put_xy), the stick remembered as turned once more
    (where it lay and where it is put). CycleKind.REGRASP: put down at the regrasp spot, a
    new stick there (nothing is remembered). `yaw_known`: d's yaw was read where the
    method is trusted, so the stick lies at yaw_after_deg (CARRIED_YAW)."""
    put_xy = (d.x, d.y) if put_xy is None else (put_xy[0], put_xy[1])
    move, home, trajectory = found.move, found.home, found.trajectory
    cycle = dataclasses.replace(
        make_cycle(index, (d.x, d.y), (d.x, d.y), move, home, kind=kind),
        yaw_after_deg=yaw_after_deg, yaw_known=yaw_known)
    s = ctx.send(s, t, kind, index, move, trajectory, home.end_time())
    turned = () if kind == CycleKind.REGRASP else \
        (((d.x, d.y),) + ((put_xy,) if put_xy != (d.x, d.y) else ()),)
    return dataclasses.replace(
        s, phase=Phase.EXECUTE, trajectory=trajectory, suction=tuple(move.suction),
        cycle=cycle, turned=s.turned + turned)


def plan_align(ctx: PlanningContext, s: TaskState, d: DetectedStick, index: int, q: np.ndarray, t: float,
               others: Sequence[DetectedStick]) -> Attempt:
    """Turn a stick whose yaw the perception method reads where it is biased (farther
    than `yaw_trusted_deg` from the x axis; the report's arcsin reads 57 deg for a stick at
    40) by minus its reading's angle from the x axis, to be seen again where the reading is
    true (a stick at 40 deg, read 57, is turned to -17 and read -18): where it lies if its
    turned footprint, over every yaw between its reading and the truth the reading allows,
    keeps clear of the others; else, once, carried to the nearest free spot on the table
    and put down turned there (placed as read instead, it would land up to 20 deg off).
    Planned or Declined."""
    delta = -axis_from_x_deg(d.yaw_deg)
    after = d.yaw_deg + delta

    def may_lie(x: float, y: float) -> list[StickPose]:
        return [StickPose(x, y, a) for a in np.linspace(after - 20.0, after + 20.0, 5)]

    spots = put_down_spots(
        ctx, s, d, clear_to_turn(ctx, s, d, may_lie(d.x, d.y), others),
        lambda x, y: clear_to_turn(ctx, s, d, may_lie(x, y), others))
    put = plan_put_down(ctx, s, d, q, t, spots, d.yaw_deg, after)
    if isinstance(put, NoPutDown):
        return Declined(turn_failed(ctx, s, t, index, d, put), "no turn plans")
    found, (sx, sy) = put.plan, put.spot
    where = ("where it lies" if (sx, sy) == (d.x, d.y) else
             f"and put down at ({sx:.3f}, {sy:.3f}) m, too near others where it lies,")
    s = ctx.event(s, t, EventKind.ALIGNED_STICK,
                  f"placement {index + 1}: the stick at ({d.x:.3f}, {d.y:.3f}) m reads "
                  f"{d.yaw_deg:.0f} deg, {abs(delta):.0f} deg from the x axis, where the "
                  f"perception's yaw is biased (trusted within "
                  f"{ctx.cfg.yaw_trusted_deg:.0f} deg); it is turned {delta:+.0f} deg "
                  f"{where} to be seen again", index,
                  stick_xy=(d.x, d.y), yaw_deg=d.yaw_deg, turn_deg=delta, put_xy=(sx, sy))
    return Planned(start_turn(ctx, s, t, index, d, found, after, put_xy=(sx, sy)))


def plan_blind_turn(ctx: PlanningContext, s: TaskState, d: DetectedStick, index: int, q: np.ndarray, t: float,
                    others: Sequence[DetectedStick]) -> Attempt:
    """Turn a stick the report's arcsin gave no yaw (its axis is within 45 deg of the world
    y axis, so turned by 90 deg it is within 45 deg of x, where the arcsin works; its n-th
    turn is BLIND_TURNS_DEG[n]): picked at its centre and put down where it lies, if every
    yaw it may have keeps the turned footprint clear of the other sticks (a stick of
    unknown yaw: the disc it may cover). Otherwise, once, carried to the nearest free spot
    on the table and put down turned there: lifted straight up it sweeps nothing, and the
    spot is clear of every footprint it may have after the turn. Planned or Declined."""
    turn_deg = BLIND_TURNS_DEG[times_turned(s, (d.x, d.y))]
    reach = math.hypot(lab.STICK_LENGTH, lab.STICK_WIDTH) / 2

    def clear_of_unyawed(x: float, y: float) -> bool:   # another of unknown yaw: the disc it may cover
        return not any(o is not d and not math.isfinite(o.yaw_deg) and
                       math.hypot(o.x - x, o.y - y) < 2 * reach + TURN_CLEARANCE
                       for o in others)

    may_lie = [StickPose(d.x, d.y, a) for a in np.linspace(45.0, 225.0, 9)]  # before, after
    spots = put_down_spots(
        ctx, s, d, clear_of_unyawed(d.x, d.y) and clear_to_turn(ctx, s, d, may_lie, others),
        lambda x, y: clear_of_unyawed(x, y) and clear_to_turn(
            ctx, s, d, [StickPose(x, y, a) for a in np.linspace(135.0, 225.0, 5)], others))
    put = plan_put_down(ctx, s, d, q, t, spots, 90.0, 90.0 + turn_deg)
    if isinstance(put, NoPutDown):
        return Declined(turn_failed(ctx, s, t, index, d, put), "no turn plans")
    found, (sx, sy) = put.plan, put.spot
    how = (f"is turned {turn_deg:.0f} deg where it lies" if (sx, sy) == (d.x, d.y) else
           f"lies too near others to be turned there: carried to ({sx:.3f}, {sy:.3f}) m "
           f"and put down turned {turn_deg:.0f} deg,")
    s = ctx.event(s, t, EventKind.TURNED_STICK,
                  f"placement {index + 1}: no stick with a yaw is left; the stick at "
                  f"({d.x:.3f}, {d.y:.3f}) m, which the report's arcsin gives no yaw, "
                  f"{how} to be seen again", index,
                  stick_xy=(d.x, d.y), yaw_deg=None, turn_deg=turn_deg, put_xy=(sx, sy))
    return Planned(start_turn(ctx, s, t, index, d, found, put_xy=(sx, sy)))


def plan_regrasp(ctx: PlanningContext, s: TaskState, d: DetectedStick, index: int, q: np.ndarray, t: float,
                 others: Sequence[DetectedStick]) -> Attempt:
    """Pick stick d where it lies and put it down at the regrasp spot along the x axis (the
    end nearer its reading's, the smaller turn): Planned or Declined. Whatever the planner
    remembered at the spot (attempts, turns) was of the sticks before it."""
    sx, sy = s.regrasp_xy
    yaw_to = REGRASP_YAW_DEG if math.cos(math.radians(d.yaw_deg - REGRASP_YAW_DEG)) >= 0 \
        else REGRASP_YAW_DEG + 180.0
    put = plan_put_down(ctx, s, d, q, t, [(sx, sy)], d.yaw_deg, yaw_to)
    if isinstance(put, NoPutDown):
        return Declined(s, "it cannot be put down at the regrasp spot")
    found = put.plan
    gate = ctx.cfg.regrasp_gate()
    def near(w: Sequence[float]) -> bool:
        return math.dist(w, (sx, sy)) < gate
    s = dataclasses.replace(
        s, attempts=tuple(a for a in s.attempts if not near(a[0])),
        turned=tuple(turn for turn in s.turned if not any(near(w) for w in turn)),
        avoid=tuple(w for w in s.avoid if not near(w)),
        reported=tuple(r for r in s.reported if not near(r[1])))
    s = ctx.event(s, t, EventKind.REGRASP,
                  f"placement {index + 1}: the stick at ({d.x:.3f}, {d.y:.3f}) m is put down "
                  f"at the regrasp spot ({sx:.3f}, {sy:.3f}) m, to be picked from there", index,
                  stick_xy=(d.x, d.y), put_xy=(sx, sy))
    return Planned(start_turn(ctx, s, t, index, d, found, yaw_to, put_xy=(sx, sy),
                              kind=CycleKind.REGRASP))


def plan_clear(ctx: PlanningContext, s: TaskState, d: DetectedStick, index: int, q: np.ndarray, t: float,
               others: Sequence[DetectedStick],
               where: str) -> Attempt:
    """Pick a stick lying on the towers off them (its top at its resting level) and put
    it down on the table at the nearest free spot, out of the bridge's site and clear
    of the other sticks: Planned or Declined."""
    level = resting_level(ctx.view, d, s.built)
    top_z = level * lab.STICK_HEIGHT
    px, py = at_height(ctx.view, d, top_z)
    built = ctx.built_centres(s)
    tried = 0
    for sx, sy in table_spots(ctx, px, py, s):
        footprint = StickPose(sx, sy, d.yaw_deg)
        if not stick_fits(footprint, ctx.scenario.markers) or any(
                footprint_gap(footprint, StickPose(o.x, o.y, o.yaw_deg)) < TURN_CLEARANCE
                for o in others if o is not d and math.isfinite(o.yaw_deg)):
            continue
        place_xyz = (float(sx), float(sy), lab.STICK_HEIGHT)
        splits = ctx.splits(d, place_xyz, d.yaw_deg, pick_z=top_z)
        found = ctx.placements.plan(PlacementRequest(
            stick=StickPose(px, py, d.yaw_deg), pick_xy=(px, py), place_xyz=place_xyz,
            built_design=ctx.design, index=0, q=q, t=t, slide_in=False, built=built,
            pick_top_z=top_z), splits)
        tried += 1
        if isinstance(found, NoPlacement):
            if tried >= 8:
                break
            continue
        move, home, trajectory = found.move, found.home, found.trajectory
        cycle = make_cycle(index, (d.x, d.y), (px, py), move, home, kind=CycleKind.CLEAR)
        s = ctx.event(s, t, EventKind.STICK_OFF_BRIDGE,
                      f"placement {index + 1}: a stick lost in the carry lies on the built "
                      f"towers ({where}, resting at level {level}); it is picked off "
                      f"and put down at ({sx:.3f}, {sy:.3f}) m", index,
                      stick_xy=(d.x, d.y), level=level, put_xy=(float(sx), float(sy)))
        s = dataclasses.replace(s, clear_tries=s.clear_tries + 1)
        s = ctx.send(s, t, CycleKind.CLEAR, index, move, trajectory, home.end_time())
        return Planned(dataclasses.replace(s, phase=Phase.EXECUTE, trajectory=trajectory,
                                           suction=tuple(move.suction), cycle=cycle))
    return Declined(s, "no free table spot plans")
