"""Faults injected by systems in the diagram, between the planner and the station, so that
the planner meets them as it would on the real robot: through what its sensors report.

VacuumFault sits between the planner's suction command and the cup: for the cycles it is
told to spoil it holds the vacuum off over part of the cycle, and the physics does the rest
(the cup seals on nothing, or the stick falls where it is).

  no_seal          the vacuum does not come on at the pick: an empty pick (the first
                   `count` picks of the placement)
  lost_mid_carry   the vacuum goes halfway through the carry (the first carry)
  lost_over_target the vacuum goes at the waypoint 5 cm above the target, so the stick falls
                   onto what is built there (the first carry)

DetectionOffset sits between perception and the planner: from a time on, every stick it
reports is shifted by a fixed offset, as if the camera had been bumped after it was
calibrated.

Tests and the ablation use them through BuildOptions(faults=(VacuumFaultSpec(...),
DetectionOffsetSpec(...), ...)).
"""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_bridge.errors import UsageError
from drake_bridge.motion.primitives import SUCTION_DWELL
from drake_bridge.options import one_of
from drake_bridge.perception.system import Detections
from drake_bridge.task.state import CycleKind


class VacuumFaultKind(enum.StrEnum):
    """When a vacuum fault takes the vacuum away (the module docstring)."""

    NO_SEAL = "no_seal"
    LOST_MID_CARRY = "lost_mid_carry"
    LOST_OVER_TARGET = "lost_over_target"


@dataclass(frozen=True)
class VacuumFaultSpec:
    """A vacuum fault on the first `count` pick-place cycles of the placement whose index
    in the build order is `placement` (from 0: report.json's placement 1 is index 0)."""

    kind: VacuumFaultKind
    placement: int
    count: int = 1

    def __post_init__(self):
        object.__setattr__(self, "kind", one_of(VacuumFaultKind, self.kind, "fault kind"))
        if self.placement < 0 or self.count < 1:
            raise UsageError(f"fault placement must be >= 0 and count >= 1, got "
                             f"{self.placement} and {self.count}")


@dataclass(frozen=True)
class Spoiled:
    """The cycles chosen so far: (fault index, the cycle's grip-check time) pairs."""

    cycles: tuple[tuple[int, float], ...] = ()


def choose_cycle(faults, spoiled: Spoiled, cycle) -> Spoiled:
    """The faults' choice once the planner has started `cycle`: a place cycle not seen
    before is taken by the first fault of its placement with picks left."""
    if cycle is None or cycle.kind != CycleKind.PLACE or \
            any(key == cycle.grip_check_time for _, key in spoiled.cycles):
        return spoiled
    for i, f in enumerate(faults):
        taken = sum(j == i for j, _ in spoiled.cycles)
        if f.placement == cycle.placement and taken < f.count:
            return Spoiled(spoiled.cycles + ((i, cycle.grip_check_time),))
    return spoiled


def vacuum_off_from(fault: VacuumFaultSpec, status) -> float:
    """When `fault` takes the vacuum away in the planner's current cycle (s)."""
    c = status.cycle
    if fault.kind is VacuumFaultKind.NO_SEAL:
        return c.grip_check_time - SUCTION_DWELL    # when it would have come on
    if fault.kind is VacuumFaultKind.LOST_MID_CARRY:
        return 0.5 * (c.grip_check_time + c.release_time)
    # The place move of this cycle (an abort may have been sent since).
    move = next(m.move for m in reversed(status.sent) if m.kind == CycleKind.PLACE)
    return next(w.time for w in move.waypoints if w.label == "above_place")


class VacuumFault(LeafSystem):
    """The vacuum command, spoiled on the cycles of its faults.

    Input ports:
      suction_on: the planner's command (1).
      status: the planner's TaskState (abstract). Simulation only: which cycle is under
        way and when its pick, carry and release are (a real fault needs no such port).
    Output ports:
      suction_on: the command to the cup (1).
    State (abstract): the cycles each fault has spoiled (a fault takes the first `count`
    place cycles of its placement, as the planner starts them).
    """

    def __init__(self, faults, model_status, period: float):
        super().__init__()
        self._faults = tuple(faults)
        self.DeclareVectorInputPort("suction_on", 1)
        self.DeclareAbstractInputPort("status", AbstractValue.Make(model_status))
        self._state = self.DeclareAbstractState(AbstractValue.Make(Spoiled()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._choose)
        self.DeclareVectorOutputPort("suction_on", 1, self._calc,
                                     {self.all_input_ports_ticket(), self.time_ticket(),
                                      self.abstract_state_ticket(self._state)})

    def _choose(self, context, state) -> None:
        spoiled = context.get_abstract_state(self._state).get_value()
        chosen = choose_cycle(self._faults, spoiled, self.get_input_port(1).Eval(context).cycle)
        if chosen is not spoiled:
            state.get_mutable_abstract_state(self._state).set_value(chosen)

    def _calc(self, context, output: BasicVector) -> None:
        on = self.get_input_port(0).Eval(context)[0]
        status = self.get_input_port(1).Eval(context)
        c = status.cycle
        if c is not None:
            spoiled: Spoiled = context.get_abstract_state(self._state).get_value()
            for i, key in spoiled.cycles:
                if key == c.grip_check_time and context.get_time() >= \
                        vacuum_off_from(self._faults[i], status) - 1e-9:
                    on = 0.0
        output.SetAtIndex(0, on if math.isfinite(on) else 0.0)


MAX_OFFSET_MM = 100.0


@dataclass(frozen=True)
class DetectionOffsetSpec:
    """Every detection from `from_time_s` on shifted by (dx_mm, dy_mm) in the world."""

    dx_mm: float
    dy_mm: float
    from_time_s: float = 0.0

    def __post_init__(self):
        for name in ("dx_mm", "dy_mm"):
            value = getattr(self, name)
            if not (math.isfinite(value) and abs(value) <= MAX_OFFSET_MM):
                raise UsageError(f"detection offset {name} must be in [-{MAX_OFFSET_MM:g}, "
                                 f"{MAX_OFFSET_MM:g}] mm, got {value!r}")
        if not (math.isfinite(self.from_time_s) and self.from_time_s >= 0.0):
            raise UsageError(f"detection offset from_time_s must be >= 0, got "
                             f"{self.from_time_s!r}")


def offset_detections(spec: DetectionOffsetSpec, detections: Detections) -> Detections:
    """The frame as the planner gets it under `spec`."""
    if not detections.time >= spec.from_time_s:
        return detections
    dx, dy = spec.dx_mm / 1000.0, spec.dy_mm / 1000.0
    return dataclasses.replace(detections, sticks=tuple(
        dataclasses.replace(d, x=d.x + dx, y=d.y + dy) for d in detections.sticks))


class DetectionOffset(LeafSystem):
    """Perception's detections, shifted from a time on (the camera bumped).

    Input ports:
      detections: perception's frame (abstract Detections).
    Output ports:
      detections: the same frame, every stick shifted once the frame's time is at least
        the spec's from_time_s (abstract Detections).
    """

    def __init__(self, spec: DetectionOffsetSpec):
        super().__init__()
        self._spec = spec
        self.DeclareAbstractInputPort("detections", AbstractValue.Make(Detections()))
        self.DeclareAbstractOutputPort(
            "detections", lambda: AbstractValue.Make(Detections()),
            lambda context, out: out.set_value(
                offset_detections(self._spec, self.get_input_port(0).Eval(context))),
            {self.all_input_ports_ticket()})
