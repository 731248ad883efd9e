"""The longest placement of a tower's layer profile: positions and forces solved together.

longest.py's push places one level at a time; a profile whose levels hold several sticks
(a stick resting on two side by side, brick bond) is not reached that way: where each
stick may go depends on the sticks above it and the ones beside it at once. Here a
profile fixes, for one tower of two mirrored ones, each stick's level (bottom first, one
stick on the table; the sticks of a level listed inner first, the sticks of adjacent
levels all touching), the top stick's level and the build order. The program maximizes
the bottom stick's offset over every stick's offset and every stage's contact forces:

- each contact's pressure is its resultant, one normal force >= 0 at a point inside both
  sticks' extents shrunk by that level's margin (exact for a pressure >= 0 along the
  interval), with a friction force |t| <= mu n at the interface when mu > 0;
- every stick of every stage balances (forces and moments: bilinear in forces and points);
- the top stick rests on the innermost stick of the level under it and carries half its
  weight to each tower (the mirrored towers share it equally: the mean of an equilibrium
  and its mirror image is one).

SNOPT solves it from seeded starts; the caller checks the result with stability.py's
analysis, which is the judge (this program only proposes positions). Units: millimetres
and stick weights, as stability.py's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver

from drake_bridge.design.bridge import LEVEL_MM, STICK_MM, BridgeDesign, Placement
from drake_bridge.design.stability import MU_CAP
from drake_bridge.errors import DesignError

_HALF = STICK_MM / 2
_REACH_MM = 400.0    # no stick centre further out (keeps the program bounded)
_MAX_FORCE = 50.0    # stick weights: far above what 11 sticks can press on one contact


@dataclass(frozen=True)
class TowerProfile:
    """One tower's sticks: `levels[i]` is stick i's level (bottom first, levels[0] == 1
    and no other stick on the table; a level's sticks inner first); `top_level` the top
    stick's; `order` the tower's build order (stick indices; default: as listed)."""

    levels: tuple[int, ...]
    top_level: int
    order: tuple[int, ...] | None = None

    def build_order(self) -> list[int]:
        return list(self.order) if self.order is not None else list(range(len(self.levels)))

    def check(self) -> None:
        lv = self.levels
        if not lv or lv[0] != 1 or 1 in lv[1:]:
            raise DesignError(f"a tower profile has exactly one stick on the table, got "
                              f"levels {lv}")
        if any(b - a not in (0, 1) for a, b in zip(lv, lv[1:])):
            raise DesignError(f"a tower profile's levels go up one at a time, got {lv}")
        if not 2 <= self.top_level <= max(lv) + 1 or max(lv) > self.top_level:
            raise DesignError(f"the top stick's level must be above the sticks it rests on "
                              f"and no tower stick above it, got {self.top_level} for {lv}")
        order = self.build_order()
        if sorted(order) != list(range(len(lv))) or any(
                lv[j] > lv[i] for k, i in enumerate(order) for j in order[:k]):
            raise DesignError(f"a build order places every stick once, never one below a "
                              f"stick already placed, got {order} for levels {lv}")

    def design(self, offsets_mm, name: str = "layers") -> BridgeDesign:
        """The bridge: both towers' sticks in build order (each +y stick, then its mirror),
        the top stick last."""
        placements = []
        for i in self.build_order():
            placements += [Placement(self.levels[i], float(offsets_mm[i])),
                           Placement(self.levels[i], -float(offsets_mm[i]))]
        placements.append(Placement(self.top_level, 0.0))
        return BridgeDesign(name, placements)


def _solver():
    snopt = SnoptSolver()
    return snopt if snopt.available() and snopt.enabled() else IpoptSolver()


def longest_offsets(profile: TowerProfile, margins_mm, friction: float = 0.0,
                    stages: bool = True, starts: int = 8, seed: int = 0,
                    guess_mm=None) -> np.ndarray | None:
    """The offsets (mm from the bridge centre, per stick of `profile.levels`) with the
    bottom stick furthest out such that every stage of the build (or, stages=False, the
    finished bridge) balances with every contact under a stick of level k shrunk by
    margins_mm[k - 1] at both ends; None if the program finds none. `guess_mm` (offsets,
    e.g. the design with smaller margins) is tried first, then seeded random starts."""
    profile.check()
    lv = profile.levels
    m, top = len(lv), profile.top_level
    margins = list(np.broadcast_to(np.asarray(margins_mm, dtype=float), (top,)))
    mu = min(friction, MU_CAP)
    prog = MathematicalProgram()
    y = prog.NewContinuousVariables(m, "y")
    prog.AddBoundingBoxConstraint(_HALF, _REACH_MM, y)   # clear of the mirrored tower
    for i in range(m):
        for j in range(i + 1, m):
            if lv[i] == lv[j]:
                prog.AddLinearConstraint(y[j] - y[i] >= STICK_MM)
    pairs = [(i, j) for i in range(m) for j in range(m) if lv[i] == lv[j] + 1]
    for i, j in pairs:                                   # i rests on j
        d = margins[lv[i] - 1]
        prog.AddLinearConstraint(y[i] - y[j] <= STICK_MM - 2 * d)
        prog.AddLinearConstraint(y[j] - y[i] <= STICK_MM - 2 * d)
    under_top = [i for i in range(m) if lv[i] == top - 1]
    tip, others = under_top[0], under_top[1:]
    prog.AddLinearConstraint(y[tip] <= STICK_MM - 2 * margins[top - 1])
    for i in others + [i for i in range(m) if lv[i] == top]:
        prog.AddLinearConstraint(y[i] >= STICK_MM)       # clear of the top stick
    order = profile.build_order()
    sets = [order[: k + 1] for k in range(m)] if stages else [order]
    for members, loaded in [(s, False) for s in sets] + [(order, True)]:
        _balance(prog, y, lv, set(members), pairs, margins, mu,
                 (tip, margins[top - 1]) if loaded else None)
    prog.AddLinearCost(-y[0])
    rng = np.random.default_rng(seed)
    solver, best = _solver(), None
    for k in range(starts + (guess_mm is not None)):
        guess = rng.uniform(0.0, 1.0, prog.num_vars())
        for i in range(m):
            guess[prog.FindDecisionVariableIndex(y[i])] = (
                guess_mm[i] if guess_mm is not None and k == 0 else 60.0 + 120.0 * rng.uniform())
        result = solver.Solve(prog, guess)
        if result.is_success():
            v = result.GetSolution(y)
            if best is None or v[0] > best[0]:
                best = v
    return best


def _balance(prog, y, lv, members, pairs, margins, mu, load) -> None:
    """One stage's forces and every member stick's balance; `load` (tip, margin): half
    the top stick on the tip, anywhere on its overlap with the top stick."""
    contacts = [(i, j) for i, j in pairs if i in members and j in members] + [(0, -1)]
    n = prog.NewContinuousVariables(len(contacts), "n")
    p = prog.NewContinuousVariables(len(contacts), "p")
    prog.AddBoundingBoxConstraint(0.0, _MAX_FORCE, n)
    t = prog.NewContinuousVariables(len(contacts), "t") if mu > 0 else None
    fy = {i: 0 for i in members}
    fz = {i: 0 for i in members}
    moment = {i: 0 for i in members}
    for k, (i, j) in enumerate(contacts):
        d = margins[lv[i] - 1]
        for s in (i, j) if j >= 0 else (i,):
            prog.AddLinearConstraint(p[k] >= y[s] - _HALF + d)
            prog.AddLinearConstraint(p[k] <= y[s] + _HALF - d)
        if t is not None:
            prog.AddLinearConstraint(t[k] <= mu * n[k])
            prog.AddLinearConstraint(-t[k] <= mu * n[k])
        # On i (above) at its bottom face: +n up, +t along y; on j the opposite. The moment
        # about a stick's centre: (p - y) n - (dz) t, dz the face's height from the centre.
        for s, sign, dz in ((i, 1.0, -LEVEL_MM / 2), (j, -1.0, LEVEL_MM / 2)):
            if s < 0:
                continue
            fz[s] = fz[s] + sign * n[k]
            moment[s] = moment[s] + sign * (n[k] * p[k] - n[k] * y[s])
            if t is not None:
                fy[s] = fy[s] + sign * t[k]
                moment[s] = moment[s] - sign * dz * t[k]
    if load is not None:
        tip, d = load
        g = prog.NewContinuousVariables(1, "g")[0]
        q = prog.NewContinuousVariables(1, "q")[0]
        prog.AddBoundingBoxConstraint(0.5, 0.5, g)
        prog.AddLinearConstraint(q >= y[tip] - _HALF + d)
        prog.AddLinearConstraint(q <= _HALF - d)
        fz[tip] = fz[tip] - g
        moment[tip] = moment[tip] - (g * q - g * y[tip])
        if t is not None:   # friction under the top stick (its own pulls cancel by symmetry)
            h = prog.NewContinuousVariables(1, "h")[0]
            prog.AddLinearConstraint(h <= mu * g)
            prog.AddLinearConstraint(-h <= mu * g)
            fy[tip] = fy[tip] + h
            moment[tip] = moment[tip] - LEVEL_MM / 2 * h
    for s in members:
        prog.AddConstraint(fz[s] == 1.0)
        prog.AddConstraint(moment[s] == 0.0)
        if t is not None:
            prog.AddConstraint(fy[s] == 0.0)
