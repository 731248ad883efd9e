"""Where a stick may go down, and the move there: the table spots out of the bridge's way,
the regrasp spot, the clearance a turned stick keeps, and the pick-turn-put-down plans
(a turn where a stick lies, or carried to a free spot).

`plan_put_down` answers with a typed result: `PutDown` (the plan and its spot) or
`NoPutDown` (every spot tried and its splits' failures, for `turn_failed` to say why).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from drake_bridge import lab
from drake_bridge.geometry import footprint_gap, stick_fits
from drake_bridge.motion.placement import (
    FailureKind,
    PlacementRequest,
    PlannedPlacement,
    SplitFailure,
)
from drake_bridge.motion.primitives import PlanningError
from drake_bridge.motion.rotation import RotationError, RotationSplit, plan_rotation
from drake_bridge.perception.detection import DetectedStick
from drake_bridge.robot import MIN_PICK_RADIUS, base_radius
from drake_bridge.scenario import Random, StickPose
from drake_bridge.task.context import PlanningContext
from drake_bridge.task.events import EventKind
from drake_bridge.task.state import (
    CLEAR_GRID,
    FALL_ZONE,
    REGRASP_YAW_DEG,
    RELEASE_GATE,
    TURN_CLEARANCE,
    TaskState,
    times_turned,
)


@dataclass(frozen=True)
class PutDownFailure:
    """A put-down spot whose every split failed, with each one's failure."""

    spot: tuple[float, float]
    failures: tuple[SplitFailure, ...]


@dataclass(frozen=True)
class PutDown:
    """A pick, turn and put-down that plans: the placement planner's plan and its spot."""

    plan: PlannedPlacement
    spot: tuple[float, float]


@dataclass(frozen=True)
class NoPutDown:
    """No spot plans: every one tried, with its failures."""

    tried: tuple[PutDownFailure, ...]


def table_spots(ctx: PlanningContext, x: float, y: float,
                s: TaskState | None = None) -> Iterator[tuple[float, float]]:
    """Spots on the table where random layouts put sticks to pick, nearest (x, y) first,
    FALL_ZONE and more out of the bridge's site, where a top-down pick does not fold the arm
    onto its base, and where a stick of any yaw keeps off the regrasp spot (of s)."""
    # The scenario's own region where its layout is random (a stick put down there lies
    # where sticks to pick lie), else the random layout's default one.
    layout = ctx.scenario.sticks
    x0, x1, y0, y1 = layout.region if isinstance(layout, Random) else Random().region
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
                spot_gap(ctx, s.regrasp_xy, sx, sy, math.nan) < 0.0:
            continue
        yield sx, sy


def spot_gap(ctx: PlanningContext, spot: Sequence[float], x: float, y: float,
             yaw_deg: float) -> float:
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


def choose_regrasp_spot(ctx: PlanningContext, s: TaskState, sticks: Sequence[DetectedStick],
                        t: float) -> TaskState:
    """The regrasp spot, chosen once, at the first frame where one is clear: the table spot
    nearest the bridge's centre on the arm's side of it (nearer the arm's base axis than
    any of the site: the carries to and from it never pass over the towers) where a stick
    put down along the x axis, anywhere within the regrasp gate, keeps TURN_CLEARANCE from
    every stick seen and fits beside the markers. None clear: sticks are placed as they
    lie (said once) until the picks clear one."""
    hx, hy = ctx.design.centre_xy
    x0, x1, y0, y1 = ctx.site
    edge = [(x, y) for x in np.linspace(x0, x1, 5) for y in np.linspace(y0, y1, 21)]
    site_radius = min(base_radius(ctx.kin, x, y) for x, y in edge)
    for sx, sy in table_spots(ctx, hx, hy):
        if base_radius(ctx.kin, sx, sy) + lab.STICK_LENGTH / 2 >= site_radius:
            continue
        if not stick_fits(StickPose(sx, sy, REGRASP_YAW_DEG), ctx.scenario.markers):
            continue
        if all(spot_gap(ctx, (sx, sy), d.x, d.y, d.yaw_deg) >= 0.0 for d in sticks):
            s = dataclasses.replace(s, regrasp_xy=(sx, sy))
            return ctx.event(s, t, EventKind.REGRASP_SPOT,
                             f"every stick is put down at ({sx:.3f}, {sy:.3f}) m along the x "
                             "axis first and picked from there: the camera's error is the "
                             "same for every stick there, so each carries the same offset "
                             "from the cup", regrasp_xy=(float(sx), float(sy)))
    return ctx.say_once(s, t, EventKind.REGRASP_SKIPPED,
                     "no table spot on the arm's side of the bridge is clear of every stick "
                     "by the pipeline's error: sticks are placed as they lie until one is",
                     None)


def clear_to_turn(ctx: PlanningContext, s: TaskState, d: DetectedStick, may_lie: Sequence[StickPose],
                  others: Sequence[DetectedStick]) -> bool:
    """Whether every footprint the turned stick may cover keeps TURN_CLEARANCE from the
    other sticks seen with a yaw, fits beside the markers and (unless it lies at the regrasp
    spot) keeps off the regrasp spot."""
    if s.regrasp_xy and math.dist((d.x, d.y), s.regrasp_xy) >= ctx.cfg.regrasp_gate() and \
            any(spot_gap(ctx, s.regrasp_xy, p.x, p.y, p.yaw_deg) < 0.0 for p in may_lie):
        return False
    for o in others:
        if o is d or not math.isfinite(o.yaw_deg):
            continue
        other = StickPose(o.x, o.y, o.yaw_deg)
        if min(footprint_gap(p, other) for p in may_lie) < TURN_CLEARANCE:
            return False
    return all(stick_fits(p, ctx.scenario.markers) for p in may_lie)


def turn_splits(ctx: PlanningContext, here: tuple[float, float, float], yaw_from_deg: float,
                yaw_to_deg: float,
                there: tuple[float, float, float] | None = None) -> list[RotationSplit]:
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


def put_down_spots(ctx: PlanningContext, s: TaskState, d: DetectedStick, clear_where_it_lies: bool,
                   clear_at: Callable[[float, float], bool]) -> Iterator[tuple[float, float]]:
    """Where stick d may be put down turned: where it lies (if its turn there is clear),
    else, if it was not turned before, up to 8 free table spots, nearest first, where
    clear_at(x, y)."""
    if clear_where_it_lies:
        yield d.x, d.y
    if times_turned(s, (d.x, d.y)):
        return   # carried or turned once already
    yield from itertools.islice((p for p in table_spots(ctx, d.x, d.y, s) if clear_at(*p)), 8)


def plan_put_down(ctx: PlanningContext, s: TaskState, d: DetectedStick, q: np.ndarray, t: float,
                  spots: Iterable[tuple[float, float]],
                  yaw_from_deg: float, yaw_to_deg: float) -> PutDown | NoPutDown:
    """Stick d picked at yaw_from_deg and put down at yaw_to_deg at the first of `spots`
    where that plans (PutDown), else NoPutDown with every spot tried and its failures."""
    here = (d.x, d.y, lab.STICK_HEIGHT)
    built = ctx.built_centres(s)   # the same for every spot
    tried = []
    for sx, sy in spots:
        there = (sx, sy, lab.STICK_HEIGHT)
        found = ctx.placements.plan(PlacementRequest(
            stick=StickPose(d.x, d.y, yaw_from_deg), pick_xy=(d.x, d.y), place_xyz=there,
            built_design=ctx.design, index=0, q=q, t=t, slide_in=False, built=built),
            turn_splits(ctx, here, yaw_from_deg, yaw_to_deg, there))
        if isinstance(found, PlannedPlacement):
            return PutDown(found, (sx, sy))
        tried.append(PutDownFailure((sx, sy), found.failures))
    return NoPutDown(tuple(tried))


def turn_failed(ctx: PlanningContext, s: TaskState, t: float, index: int, d: DetectedStick,
                failed: NoPutDown) -> TaskState:
    """The event (once per stick) that says why no turn of stick d plans: how many
    put-downs and splits were tried, and one split of each kind of failure over them all."""
    tried = failed.tried
    if not tried:
        return s
    kinds: dict[FailureKind, str] = {}   # the first split of each kind of failure
    for (x, y), failures in ((f.spot, f.failures) for f in tried):
        where = "where it lies" if (x, y) == (d.x, d.y) else f"at ({x:.3f}, {y:.3f}) m"
        for f in failures:
            kinds.setdefault(f.kind, f"{where}: {f.describe()}")
    splits = sum(len(f.failures) for f in tried)
    return ctx.report_once(s, t, EventKind.TURN_FAILED, (d.x, d.y),
                           f"placement {index + 1}: no turn of the stick at ({d.x:.3f}, "
                           f"{d.y:.3f}) m plans at {len(tried)} put-down spot(s), "
                           f"{splits} splits; {len(kinds)} kind(s) of failure: "
                           f"{'; '.join(list(kinds.values())[:3]) or 'none'}", index,
                           stick_xy=(d.x, d.y), spots=len(tried), splits=splits,
                           failure_kinds=[str(k) for k in kinds])
