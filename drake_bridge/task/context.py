"""PlanningContext: what the planner's policies (measure.py, choose.py, grip.py) share."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_bridge import lab
from drake_bridge.design.bridge import BridgeDesign
from drake_bridge.motion.placement import PlacementPlanner
from drake_bridge.motion.primitives import PlannedMove, Waypoint
from drake_bridge.perception.system import Detections
from drake_bridge.scenario import Scenario
from drake_bridge.task.receding import Completion, measured_placements, reoptimize
from drake_bridge.task.state import (
    BRIDGE_SITE_MARGIN,
    BUILT_MATCH,
    BUILT_SEEN,
    DROP_SEARCH,
    FALL_ZONE,
    FOREIGN_YAW_DEG,
    Event,
    Phase,
    PlannerConfig,
    SentMove,
    TaskState,
    same_stick,
    seen_whole,
    uncovered,
)


class PlanningContext:
    """What the planner's policies know and share: the scenario, the design and its world
    targets, the bridge's site (where no stick is picked), the camera centre (to carry a
    detection along its ray to a stack's height), the placement planner, the progress
    callback; and the state helpers every policy uses (events, faults said once, sent
    trajectories, stopping) and its ways of looking at detections against what is built."""

    def __init__(self, scenario: Scenario, design: BridgeDesign, camera_centre=None,
                 config: PlannerConfig | None = None, progress=None,
                 placements: PlacementPlanner | None = None):
        self.cfg = config or PlannerConfig()
        # Plans every move (the open-loop plan's own path); made here unless given.
        self.placements = placements or PlacementPlanner(
            scenario, len(design.placements), self.cfg.limits, self.cfg.slide_in)
        self.scenario, self.design = scenario, design
        self.kin = self.placements.kin
        self.arm_plant = self.placements.arm_plant
        self.q_home = self.placements.q_home
        self.camera_centre = None if camera_centre is None else np.asarray(camera_centre, float)
        self.progress = progress
        self._completions: dict = {}
        self.targets = design.world_targets()
        ys = [t[1] for t in self.targets]
        hx = design.centre_xy[0]
        across = BRIDGE_SITE_MARGIN + lab.STICK_WIDTH / 2
        along = BRIDGE_SITE_MARGIN + lab.STICK_LENGTH / 2
        self.site = (hx - across, hx + across, min(ys) - along, max(ys) + along)

    def completion(self, s: TaskState, index: int) -> Completion:
        """The rest of the bridge from placement `index`, re-optimized on what is built
        (task/receding.py), once per measured build (a retry or a turn plans again from
        the same one). The open loop measures nothing: its completion is the design."""
        key = (index, s.built)
        if key not in self._completions:
            self._completions[key] = reoptimize(
                self.design, list(s.built), index, self.cfg.friction,
                self.cfg.required_margin_mm(), search=self.cfg.loop == "closed",
                deadband_mm=self.cfg.replan_deadband_mm())
        return self._completions[key]

    def say(self, text: str) -> None:
        if self.progress is not None:
            self.progress(text)

    def event(self, s: TaskState, t: float, kind: str, detail: str,
              placement: int | None = None) -> TaskState:
        self.say(f"t = {t:6.1f} s  {kind}: {detail}")
        return dataclasses.replace(s, events=s.events + (Event(t, kind, detail, placement),))

    def send(self, s: TaskState, t: float, kind: str, placement: int, move: PlannedMove,
             trajectory, home_end: float) -> TaskState:
        """Record a trajectory sent to the arm: `move`'s waypoints and suction, then home."""
        waypoints = list(move.waypoints) + [
            Waypoint("home", home_end, self.q_home, self.kin.fk(self.q_home))]
        sent = SentMove(t, kind, placement, PlannedMove(
            f"{kind}_{placement}", move.kind, trajectory, waypoints, list(move.suction)))
        return dataclasses.replace(s, sent=s.sent + (sent,))

    def report_once(self, s: TaskState, t, kind, xy, detail, placement=None) -> TaskState:
        if any(k == kind and same_stick(xy, where) for k, where in s.reported):
            return s
        s = dataclasses.replace(s, reported=s.reported + ((kind, tuple(xy)),))
        return self.event(s, t, kind, detail, placement)

    def stop(self, s: TaskState, t: float, reason: str) -> TaskState:
        """Into the settling window: from now (the arm home, after the last release) for
        settle_window seconds; the outcome is measured over it."""
        return dataclasses.replace(s, phase=Phase.SETTLE, settle_start=t, stop_reason=reason,
                                   done_time=t + self.cfg.settle_window, cycle=None)

    def at_height(self, d, top_z: float) -> tuple[float, float]:
        """A detection (seen on the block-top plane at table level) moved along its camera
        ray to the plane z = top_z: where a stick on a stack really is."""
        if self.camera_centre is None:
            return d.x, d.y
        c = self.camera_centre
        k = (top_z - c[2]) / (lab.STICK_HEIGHT - c[2])
        return c[0] + k * (d.x - c[0]), c[1] + k * (d.y - c[1])

    def seen_off(self, d, m) -> float:
        """How far (m) a detection is from built stick m, carried along its camera ray to
        m's top."""
        return math.dist(self.at_height(d, m.level * lab.STICK_HEIGHT), (m.x, m.y))

    def built_seen(self, d, s: TaskState) -> float:
        """How far (m) a detection is from the nearest built stick (seen_off)."""
        return min((self.seen_off(d, m) for m in s.built), default=math.inf)

    def on_bridge(self, d, s: TaskState) -> bool:
        """Whether a detection is part of what is built: inside the bridge's footprint, or,
        carried along its camera ray to a built level's height, on a built stick (a stick
        on a stack is seen off the footprint on the table-level plane)."""
        site = self.site
        if site[0] <= d.x <= site[1] and site[2] <= d.y <= site[3]:
            return True
        return self.built_seen(d, s) < BUILT_MATCH

    def is_built(self, d, s: TaskState) -> bool:
        """Whether a detection is one of the built sticks seen again: a stick seen whole
        within BUILT_SEEN of where one was measured (carried along its ray to that
        stick's level) with its axis; a stick not seen whole (a built one partly hidden
        by those above it) near one. A stick lying on top of a built one, seen whole a few
        mm off it, is not."""
        for m in s.built:
            dist = self.seen_off(d, m)
            if not seen_whole(d):
                if dist < BUILT_MATCH:
                    return True
                continue
            axis = abs((d.yaw_deg - m.yaw_deg + 90.0) % 180.0 - 90.0)
            if dist < BUILT_SEEN and axis < FOREIGN_YAW_DEG:
                return True
        return False

    def built_placements(self, s: TaskState) -> list:
        """The built sticks as the re-plan takes them (task.receding.measured_placements,
        with the pipeline's deadband): what the analysis judges and the moves keep clear of.
        (Regrasping with the lab's calibration, the raw measurements put two sticks that
        meet end to end 3-11 mm apart; a top-down descent judged clear on them struck the
        other's end and tipped it.)"""
        return measured_placements(self.design, list(s.built), self.cfg.replan_deadband_mm())

    def built_centres(self, s: TaskState) -> list:
        """The built sticks (built_placements) as world (x, y, z, yaw) centres (what a carry
        clears)."""
        return BridgeDesign(self.design.name, self.built_placements(s),
                            self.design.centre_xy).world_targets()

    def resting_level(self, d, s: TaskState) -> int:
        """The level a stick lying on the towers rests at: one above the highest built
        stick it is seen over (carried along its ray to that stick's top)."""
        under = [m.level for m in s.built if self.seen_off(d, m) < lab.STICK_LENGTH / 2]
        return max(under, default=0) + 1

    def dropped_on_towers(self, detections: Detections, s: TaskState) -> list:
        """Sticks lost in the carry that lie on the built towers: detections on the bridge,
        within DROP_SEARCH of where a stick was lost, that are not a built stick seen
        again and not lying on the table at the site (those are picked up)."""
        if not s.dropped_at or not s.built:
            return []
        return [d for d in detections.sticks
                if any(math.hypot(d.x - p[0], d.y - p[1]) < DROP_SEARCH for p in s.dropped_at)
                and self.on_bridge(d, s) and not self.lost_on_site(d, s)
                and not self.is_built(d, s)]

    def fallen_from_towers(self, detections: Detections, s: TaskState):
        """(a built stick not seen again, a stick that no built stick explains) when the
        towers have visibly lost a stick since the last frame, else None. Both must hold:
        an uncovered built stick (nothing built on it) seen nowhere near where it was
        measured (BUILT_MATCH plus the pipeline's expected error), and a stick seen within
        FALL_ZONE of the bridge's site, as far from every built stick, where none was in
        the last frame (SAME_STICK) and not near where one was lost in the carry (those
        are picked up or cleared). A detection is the uncovered stick seen only if it is
        within BUILT_SEEN of it or nearer to it than to every other built stick: the stick
        below, uncovered by the fall, is within the tolerance of the one that fell in a
        tower planned nearly vertical (lab + lab seed 12: the +y tower's levels 4 and 5 fell
        onto the table, its level 3, seen 6 mm from where level 5 was measured, passed for
        it, and the build went on placing beside the fallen sticks until the rest fell)."""
        if not s.built or not s.seen_before:
            return None
        tol = BUILT_MATCH + self.cfg.position_error
        x0, x1, y0, y1 = self.site
        stray = [d for d in detections.sticks
                 if x0 - FALL_ZONE <= d.x <= x1 + FALL_ZONE
                 and y0 - FALL_ZONE <= d.y <= y1 + FALL_ZONE and self.built_seen(d, s) > tol
                 and not any(same_stick((d.x, d.y), p) for p in s.seen_before)
                 and not any(math.hypot(d.x - p[0], d.y - p[1]) < DROP_SEARCH
                             for p in s.dropped_at)]
        if not stray:
            return None
        lost = self._not_seen(detections, s.built)
        return (lost[0], stray[0]) if lost else None

    def fallen_sticks(self, detections: Detections, s: TaskState) -> list:
        """Every built stick a fall took (after fallen_from_towers found one): an uncovered
        stick not seen, then, with those gone, every stick they uncovered not seen, and so
        on down."""
        lost: list = []
        while True:
            more = self._not_seen(detections, [m for m in s.built if m not in lost])
            if not more:
                return lost
            lost += more

    def unverified(self, detections: Detections, built) -> list:
        """The sticks of `built` with nothing of `built` on them that no detection sees
        within BUILT_SEEN of where they were measured (one seen whole is seen within
        ~0.6 mm of it): after a fall, the tolerance that keeps a fall from being claimed
        falsely cannot also tell a stick still standing from the one below it, or from
        itself moved (lab + lab seed 12: the level 3 left standing, crept 10 mm, passed
        for the fallen level 4)."""
        return [m for m in built if uncovered(m, built) and min(
            (self.seen_off(d, m) for d in detections.sticks), default=math.inf) > BUILT_SEEN]

    def _not_seen(self, detections: Detections, built) -> list:
        """The sticks of `built` with nothing of `built` on them that no detection is (see
        fallen_from_towers)."""
        if not built:
            return []
        tol = BUILT_MATCH + self.cfg.position_error
        off = self.seen_off
        nearest = {id(d): min(built, key=lambda b: off(d, b)) for d in detections.sticks}
        return [m for m in built if uncovered(m, built) and min(
            (off(d, m) for d in detections.sticks
             if off(d, m) < BUILT_SEEN or nearest[id(d)] is m), default=math.inf) > tol]

    def lost_on_site(self, d, s: TaskState) -> bool:
        """Whether a detection on the bridge's site is a stick lost from the cup there, not a
        built one: it must be picked up (it lies where the bridge goes)."""
        return d.resolved and self.built_seen(d, s) > BUILT_MATCH and any(
            math.hypot(d.x - p[0], d.y - p[1]) < DROP_SEARCH for p in s.dropped_at)

    def attempts(self, s: TaskState, xy) -> int:
        return max([n for key, n in s.attempts if same_stick(key, xy)], default=0)

    def splits(self, d, place_xyz, target_yaw_deg: float, pick_z: float = lab.STICK_HEIGHT):
        return self.placements.splits((d.x, d.y), d.yaw_deg, place_xyz, target_yaw_deg, pick_z)
