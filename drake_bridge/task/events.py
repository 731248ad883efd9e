"""What a build says happened: every kind of event once, with whether it is a fault, and the
event itself (its text for people, its fields for programs).

A fault is something that went wrong in the world or in a plan (a stick lost, a placement
not seen, no stick left); the other kinds say what the planner did about it or chose to do
(a re-plan, a turn, a slide-in). A campaign names a failed build by its last fault.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any


class EventKind(enum.StrEnum):
    """Every kind of event a build reports: its name in report.json, whether it is a
    fault, and what it means."""

    fault: bool
    meaning: str

    def __new__(cls, value: str, fault: bool, meaning: str) -> EventKind:
        member = str.__new__(cls, value)
        member._value_ = value
        member.fault = fault
        member.meaning = meaning
        return member

    # The camera and what it sees
    CAMERA_MOVED = ("camera_moved", True,
                    "the table markers are seen off where the calibration puts them; every "
                    "detection is shifted back")
    UNRESOLVED_STICK = ("unresolved_stick", True,
                        "perception found a stick but gave it no yaw or no position")
    PLACEMENT_NOT_SEEN = ("placement_not_seen", True,
                          "no stick seen near where a placement was released")
    PLACEMENT_FELL = ("placement_fell", True,
                      "a placed stick is gone and the one below it stands: it fell off")
    BRIDGE_FELL = ("bridge_fell", True, "built sticks are not seen where they were measured")
    # Picking and carrying
    UNREACHABLE_STICK = ("unreachable_stick", True,
                         "a stick the arm cannot pick top-down, or turn onto the placement")
    EMPTY_PICK = ("empty_pick", True, "the cup holds nothing after a pick")
    OFF_CENTRE_GRIP = ("off_centre_grip", True,
                       "the cup sealed too far from where it was sent; released where it lies")
    DROPPED = ("dropped", True, "the stick was lost during the carry")
    SKIPPED_STICK = ("skipped_stick", True, "a stick given up after failed picks")
    STICK_ON_BRIDGE = ("stick_on_bridge", True,
                       "a stick lost in the carry lies on the towers and cannot be picked off")
    STICK_OFF_BRIDGE = ("stick_off_bridge", False,
                        "a stick lost in the carry is picked off the towers and put down")
    # Planning one placement
    PLAN_FAILED = ("plan_failed", True, "no rotation split of a stick plans to the placement")
    SPLIT_RETRIED = ("split_retried", False, "the first split failed; another one planned")
    SLIDE_IN = ("slide_in", False, "the placement slides in beside a neighbour of its level")
    SLIDE_IN_FALLBACK = ("slide_in_fallback", False,
                         "the slide-in did not plan; the placement descends top-down")
    TURNED_STICK = ("turned_stick", False,
                    "a stick turned where it lies (or at a free spot) before it is placed")
    ALIGNED_STICK = ("aligned_stick", False,
                     "a stick whose read yaw is not trusted turned onto the x axis first")
    CARRIED_YAW = ("carried_yaw", False,
                   "a turned stick taken at the yaw it was turned to, not the one read")
    TURN_FAILED = ("turn_failed", True, "no turn of a stick plans at any put-down spot")
    REGRASP_SPOT = ("regrasp_spot", False,
                    "every stick is put down at one spot first and picked from there")
    REGRASP = ("regrasp", False, "a stick put down at the regrasp spot")
    REGRASP_SKIPPED = ("regrasp_skipped", True,
                       "no regrasp spot is clear: sticks are placed as they lie")
    # The design and the re-plan
    REPLANNED = ("replanned", False, "the rest re-planned on what was measured")
    NO_ROBUST_COMPLETION = ("no_robust_completion", False,
                            "no completion keeps the required margin; the best found is used")
    PREDICTED_COLLAPSE = ("predicted_collapse", True,
                          "the analysis predicts a fall with every completion searched")
    NO_STICK = ("no_stick", True, "no detected stick can be picked and placed")
    # The run
    SIMULATION_FAILED = ("simulation_failed", True, "the physics failed; what was built is kept")
    TIME_LIMIT = ("time_limit", True, "the simulated time ran out before the build ended")


# The kinds that are faults, by name (report.json's events carry the name).
FAULTS = frozenset(k.value for k in EventKind if k.fault)


@dataclass(frozen=True)
class Event:
    """One event: when (s), what kind, its text, the placement (an index; report.json
    numbers placements from 1) and its fields (`data`: numbers in the units their names
    say, positions in m, placements numbered from 1 as in the text)."""

    time: float
    kind: EventKind
    detail: str
    placement: int | None = None
    data: dict[str, Any] = field(default_factory=dict)
