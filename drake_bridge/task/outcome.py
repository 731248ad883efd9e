"""What the physics built: measured from the plant's state, never from the plan.

`OutcomeRecorder` (in the diagram) watches every stick over the settling window the
planner opens after its last release; `measure_outcome` then matches the design's
placements to the sticks where they are and reports `stands` (every placement made, no
stick moved more than 2 mm in the window, and no stick but the bottom ones touches the
table), `placed_stand` (the same of whatever was placed), `levels` (complete levels of
what was placed, when it stands),
`span_mm` (outer end to outer end along the bridge axis), per-placement errors, and the
design's predicted margin beside the margin of the bridge as built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from drake_bridge import lab
from drake_bridge.design.bridge import BridgeDesign, Placement
from drake_bridge.design.stability import analyze, build_margin
from drake_bridge.errors import OverlapError

MOVE_LIMIT_MM = 2.0       # a standing bridge moves less than this in the settling window
MATCH_XY = 0.02           # m: a stick this close to a placement's target is that placement
#                           (its committed target: the receding horizon moves them)
MATCH_Z = 0.008           # m: ... and at its level's height
TABLE_TOUCH = 0.002       # m: a stick whose lowest point is this close to the table is on it
# m: a stick this close to where it lay at the start was never moved (a build's own picks
# and pushes move a stick by centimetres; the settling of a laid-out stick, by microns).
UNMOVED = 0.002


@dataclass(frozen=True)
class Settling:
    """Stick positions at the start of the settling window and the largest move since."""

    start_time: float = math.nan
    reference: tuple[tuple[float, float, float], ...] = ()
    max_move_m: tuple[float, ...] = ()
    last_time: float = math.nan


class OutcomeRecorder(LeafSystem):
    """Records how far each stick moves during the planner's settling window.

    Input ports:
      body_poses: the plant's body poses.
      settle_start: when the planner's settling window opens (s; NaN before) (1).
    Output ports:
      settling: Settling.
    State (abstract): the Settling record, updated every `period` seconds.
    """

    def __init__(self, stick_body_indices, period: float = 0.05):
        super().__init__()
        self._sticks = [int(i) for i in stick_body_indices]
        self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareVectorInputPort("settle_start", 1)
        self._state = self.DeclareAbstractState(AbstractValue.Make(Settling()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("settling", self._state)

    def _update(self, context, state) -> None:
        settle_start = self.get_input_port(1).Eval(context)[0]
        t = context.get_time()
        if not (math.isfinite(settle_start) and t >= settle_start - 1e-9):
            return
        poses = self.get_input_port(0).Eval(context)
        p = np.array([poses[i].translation() for i in self._sticks])
        s: Settling = context.get_abstract_state(self._state).get_value()
        if not s.reference:
            s = Settling(t, tuple(map(tuple, p)), tuple(0.0 for _ in p), t)
        else:
            moved = np.linalg.norm(p - np.array(s.reference), axis=1)
            s = Settling(s.start_time, s.reference,
                         tuple(np.maximum(np.array(s.max_move_m), moved)), t)
        state.get_mutable_abstract_state(self._state).set_value(s)


@dataclass
class PlacementOutcome:
    placement: int
    level: int
    design: tuple[float, float, float, float]        # x, y, z (m), yaw (deg)
    achieved: tuple[float, float, float, float] | None
    stick: int | None                                # plant stick index
    error_mm: float = math.nan                       # horizontal distance to its target
    height_error_mm: float = math.nan
    yaw_error_deg: float = math.nan


@dataclass
class Outcome:
    stands: bool
    levels: int
    span_mm: float
    sticks_placed: int
    sticks_total: int
    max_move_mm: float
    fallen: list[int] = field(default_factory=list)   # plant sticks on the table that should not be
    placements: list[PlacementOutcome] = field(default_factory=list)
    predicted_margin_mm: float = math.nan
    achieved_margin_mm: float = math.nan
    settle_window_s: float = math.nan
    # What was placed stands (still in the window, nothing fallen), complete or not;
    # `stands` is the bridge: every placement made and standing.
    placed_stand: bool = False


def _lowest_z(X: RigidTransform, length: float = lab.STICK_LENGTH) -> float:
    half = np.array([length, lab.STICK_WIDTH, lab.STICK_HEIGHT]) / 2
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    return float((corners @ X.rotation().matrix().T + X.translation())[:, 2].min())


def _yaw_deg(X: RigidTransform) -> float:
    R = X.rotation().matrix()
    return math.degrees(math.atan2(R[1, 0], R[0, 0]))


def measure_outcome(design: BridgeDesign, stick_poses: list[RigidTransform],
                    settling: Settling, friction: float = 0.0,
                    start_poses: list[RigidTransform] | None = None,
                    lengths: np.ndarray | list[float] | None = None,
                    targets=None) -> Outcome:
    """The outcome from the sticks' final poses and the settling record (module docstring).
    `start_poses`: where each stick lay when the build began; one still there (within
    UNMOVED) was never touched and has not fallen, even inside the bridge's site.
    `lengths`: each stick's true length in m (the scenario's; default nominal): the span is
    measured to the sticks' real ends. `targets`: each placement's committed target (x, y,
    z, yaw rad), None where it was not placed (default: the design's): the receding
    horizon moves a placement from its design offset, and the pipeline's error moves the
    whole build with it; a stick is matched to, and its error measured from, the target it
    was placed for."""
    lengths = [lab.STICK_LENGTH] * len(stick_poses) if lengths is None else list(lengths)
    designed = design.world_targets()
    targets = [c if c is not None else w for c, w in
               zip(targets if targets is not None else [None] * len(designed), designed)]
    pairs = sorted((math.hypot(X.translation()[0] - t[0], X.translation()[1] - t[1]), i, k)
                   for i, t in enumerate(targets) for k, X in enumerate(stick_poses)
                   if abs(X.translation()[2] - t[2]) < MATCH_Z)
    match: dict[int, int] = {}
    for dist, i, k in pairs:
        if dist < MATCH_XY and i not in match and k not in match.values():
            match[i] = k
    placements = []
    for i, (p, t, w) in enumerate(zip(design.placements, targets, designed)):
        d = (w[0], w[1], w[2], math.degrees(w[3]))
        found = match.get(i)
        if found is None:
            placements.append(PlacementOutcome(i, p.level, d, None, None))
            continue
        k = found
        X = stick_poses[k]
        ax, ay, az = (float(v) for v in X.translation())
        a = (ax, ay, az, _yaw_deg(X))
        # a stick is symmetric end for end here
        yaw_err = abs((a[3] - math.degrees(t[3]) + 90) % 180 - 90)
        placements.append(PlacementOutcome(i, p.level, d, a, k,
                                           1000 * math.hypot(a[0] - t[0], a[1] - t[1]),
                                           1000 * (a[2] - t[2]), yaw_err))
    placed = [po for po in placements if po.stick is not None and po.achieved is not None]
    # Sticks on the table at the bridge site that are not a bottom placement have fallen.
    bottom = {po.stick for po in placed if po.level == 1}
    ys = [t[1] for t in targets]
    site = (design.centre_xy[0] - 0.1, design.centre_xy[0] + 0.1, min(ys) - 0.1, max(ys) + 0.1)
    # (The scenario keeps the site clear of the sticks laid out for picking.)
    unmoved = {k for k, (X, X0) in enumerate(zip(stick_poses, start_poses or []))
               if np.linalg.norm(X.translation() - X0.translation()) < UNMOVED}
    fallen = [k for k, X in enumerate(stick_poses)
              if k not in bottom and k not in unmoved and _lowest_z(X, lengths[k]) < TABLE_TOUCH
              and site[0] <= X.translation()[0] <= site[1]
              and site[2] <= X.translation()[1] <= site[3]]
    moves = np.array(settling.max_move_m) if settling.max_move_m else np.zeros(0)
    placed_moves = [moves[po.stick] for po in placed] if len(moves) else []
    max_move = float(1000 * max(placed_moves, default=math.nan)) if placed_moves else math.nan
    window_ok = bool(placed_moves) and bool(max_move <= MOVE_LIMIT_MM)
    placed_stand = bool(placed) and window_ok and not fallen
    stands = placed_stand and len(placed) == len(targets)
    levels = 0
    for level in range(1, design.levels + 1):
        need = [po for po in placements if po.level == level]
        if need and all(po.stick is not None for po in need):
            levels = level
        else:
            break
    ends = []
    for po in placed:
        assert po.stick is not None   # placed: matched to a stick
        X = stick_poses[po.stick]
        axis_y = X.rotation().matrix()[1, 0]
        ends += [X.translation()[1] + s * lengths[po.stick] / 2 * abs(axis_y) for s in (-1, 1)]
    span = 1000 * (max(ends) - min(ends)) if ends else 0.0
    achieved = [Placement(po.level, 1000 * (po.achieved[1] - design.centre_xy[1]))
                for po in placed if po.achieved is not None]
    try:
        achieved_margin = analyze(achieved, friction, binding=False).margin_mm if achieved \
            else math.nan
    except OverlapError:
        achieved_margin = math.nan  # sticks that overlap in the 2-D model: not a bridge
    return Outcome(stands, levels if placed_stand else 0, span, len(placed), len(targets),
                   max_move, fallen, placements, build_margin(design, friction),
                   achieved_margin, (settling.last_time - settling.start_time)
                   if math.isfinite(settling.start_time) else math.nan, placed_stand)

