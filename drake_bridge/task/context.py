"""PlanningContext: what the planner's policies (choose, moves, put_down, measure, grip)
share: the scenario, the design, the placement planner, the completions, the events."""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from collections.abc import Callable, Sequence

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from drake_bridge import lab
from drake_bridge.design.bridge import BridgeDesign, Placement
from drake_bridge.jsonio import json_ready
from drake_bridge.motion.placement import PlacementPlanner
from drake_bridge.motion.primitives import PlannedMove, Waypoint
from drake_bridge.motion.rotation import RotationSplit
from drake_bridge.options import Loop
from drake_bridge.perception.detection import DetectedStick
from drake_bridge.scenario import Scenario
from drake_bridge.task.belief import BeliefView, bridge_site
from drake_bridge.task.events import Event, EventKind
from drake_bridge.task.receding import (
    Completion,
    MeasuredStick,
    measured_placements,
    reoptimize,
)
from drake_bridge.task.state import (
    CycleKind,
    Phase,
    PlannerConfig,
    SentMove,
    TaskState,
    same_stick,
)

COMPLETIONS_KEPT = 32


class PlanningContext:
    """What the planner's policies know and share: the scenario, the design and its world
    targets, the bridge's site (where no stick is picked), the belief view (belief.py:
    the site, the camera centre, the pipeline's error), the placement planner, the
    progress callback; and the state helpers every policy uses (events, faults said once,
    sent trajectories, stopping)."""

    def __init__(self, scenario: Scenario, design: BridgeDesign, camera_centre: np.ndarray | None = None,
                 config: PlannerConfig | None = None, progress: Callable[[str], None] | None = None,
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
        # Completions by (placement, what is built): a retry or a turn plans again from the
        # same one. Bounded: only the current build's latest few are ever asked again.
        self._completions: OrderedDict[tuple[int, tuple[MeasuredStick, ...]], Completion] = \
            OrderedDict()
        self.targets = design.world_targets()
        self.site = bridge_site(design)

    @property
    def view(self) -> BeliefView:
        """What the belief queries (belief.py) judge detections against."""
        return BeliefView(self.site, self.camera_centre, self.cfg.position_error)

    def completion(self, s: TaskState, index: int) -> Completion:
        """The rest of the bridge from placement `index`, re-optimized on what is built
        (task/receding.py), once per measured build (a retry or a turn plans again from
        the same one). The open loop measures nothing: its completion is the design."""
        key = (index, s.built)
        if key not in self._completions:
            self._completions[key] = reoptimize(
                self.design, list(s.built), index, self.cfg.friction,
                self.cfg.required_margin_mm(), search=self.cfg.loop == Loop.CLOSED and self.cfg.replan,
                deadband_mm=self.cfg.replan_deadband_mm())
            while len(self._completions) > COMPLETIONS_KEPT:
                self._completions.popitem(last=False)
        self._completions.move_to_end(key)
        return self._completions[key]

    def say(self, text: str) -> None:
        if self.progress is not None:
            self.progress(text)

    def event(self, s: TaskState, t: float, kind: EventKind, detail: str,
              placement: int | None = None, **data: object) -> TaskState:
        """`s` with the event added (and said): its text for people, its fields (`data`,
        events.Event) for programs."""
        self.say(f"t = {t:6.1f} s  {kind}: {detail}")
        return dataclasses.replace(s, events=s.events + (
            Event(t, kind, detail, placement, json_ready(data)),))

    def send(self, s: TaskState, t: float, kind: CycleKind, placement: int, move: PlannedMove,
             trajectory: PiecewisePolynomial, home_end: float) -> TaskState:
        """Record a trajectory sent to the arm: `move`'s waypoints and suction, then home."""
        waypoints = list(move.waypoints) + [
            Waypoint("home", home_end, self.q_home, self.kin.fk(self.q_home))]
        sent = SentMove(t, kind, placement, PlannedMove(
            f"{kind}_{placement}", move.kind, trajectory, waypoints, list(move.suction)))
        return dataclasses.replace(s, sent=s.sent + (sent,))

    def say_once(self, s: TaskState, t: float, kind: EventKind, detail: str,
                 placement: int | None, **data: object) -> TaskState:
        """An event said once per placement (None: once per build): a retry of the same
        placement (another stick, a stick turned first) plans from the same completion and
        would repeat the re-plan's word; every frame carries the same marker check."""
        if any(e.kind == kind and e.placement == placement for e in s.events):
            return s
        return self.event(s, t, kind, detail, placement, **data)

    def report_once(self, s: TaskState, t: float, kind: EventKind, xy: tuple[float, float],
                    detail: str, placement: int | None = None, **data: object) -> TaskState:
        """An event said once per stick (where it was seen) and kind."""
        if any(k == kind and same_stick(xy, where) for k, where in s.reported):
            return s
        s = dataclasses.replace(s, reported=s.reported + ((str(kind), (xy[0], xy[1])),))
        return self.event(s, t, kind, detail, placement, **data)

    def stop(self, s: TaskState, t: float, reason: str) -> TaskState:
        """Into the settling window: from now (the arm home, after the last release) for
        settle_window seconds; the outcome is measured over it."""
        return dataclasses.replace(s, phase=Phase.SETTLE, settle_start=t, stop_reason=reason,
                                   done_time=t + self.cfg.settle_window, cycle=None)

    def built_placements(self, s: TaskState) -> list[Placement]:
        """The built sticks as the re-plan takes them (task.receding.measured_placements,
        with the pipeline's deadband): what the analysis judges and the moves keep clear of.
        (Regrasping with the lab's calibration, the raw measurements put two sticks that
        meet end to end 3-11 mm apart; a top-down descent judged clear on them struck the
        other's end and tipped it.)"""
        return measured_placements(self.design, list(s.built), self.cfg.replan_deadband_mm())

    def built_centres(self, s: TaskState) -> list[tuple[float, float, float, float]]:
        """The built sticks (built_placements) as world (x, y, z, yaw) centres (what a carry
        clears)."""
        return BridgeDesign(self.design.name, self.built_placements(s),
                            self.design.centre_xy).world_targets()

    def attempts(self, s: TaskState, xy: tuple[float, float]) -> int:
        return max([n for key, n in s.attempts if same_stick(key, xy)], default=0)

    def splits(self, d: DetectedStick, place_xyz: Sequence[float], target_yaw_deg: float,
               pick_z: float = lab.STICK_HEIGHT) -> list[RotationSplit]:
        return self.placements.splits((d.x, d.y), d.yaw_deg, place_xyz, target_yaw_deg, pick_z)
