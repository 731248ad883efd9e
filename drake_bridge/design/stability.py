"""Static stability of placed sticks: rigid blocks in the bridge's vertical plane.

Every contact is an interval (the overlap of a stick with the one below or the table, or the
shared end face of two touching sticks of one level); its pressure is represented exactly
by two forces at the interval's ends, each with a non-negative normal and Coulomb friction
(|t| <= mu n). The sticks stand iff forces exist that balance every stick (force and moment):
a linear feasibility program, solved with Drake's MathematicalProgram (CLP).

The stability margin is the largest distance delta by which every contact interval can
shrink at both ends with the sticks still balanced (negative: how far the intervals would
have to grow for an unbalanced stack to stand). It is found by bisection on delta.

Units: millimetres and stick weights (a stick weighs 1), so the program is well scaled.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydrake.solvers import ClpSolver, MathematicalProgram

from drake_bridge.design.bridge import LEVEL_MM, STICK_MM, BridgeDesign, Placement
from drake_bridge.errors import DesignError, OverlapError

TOUCH_TOL_MM = 1e-6   # end faces this close count as touching
_HALF = STICK_MM / 2


@dataclass(frozen=True)
class Contact:
    """A contact interval. kind: 'table' | 'stack' (horizontal interfaces, interval along y
    at height `at`) or 'end' (a shared end face, interval along z at y = `at`).
    `below` supports `above` (table: below = -1); for 'end', `below` is the -y stick."""

    kind: str
    below: int
    above: int
    lo: float
    hi: float
    at: float

    def width(self) -> float:
        return self.hi - self.lo

    def points(self, delta: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """The two force points (y, z) of the interval shrunk by delta at both ends."""
        a, b = self.lo + delta, self.hi - delta
        if self.kind == "end":
            return (self.at, a), (self.at, b)
        return (a, self.at), (b, self.at)

    def describe(self) -> str:
        """In words, the sticks numbered from 1 in the build order (as the plots number them)."""
        if self.kind == "table":
            return f"stick {self.above + 1} on the table, y in [{self.lo:.2f}, {self.hi:.2f}] mm"
        if self.kind == "stack":
            return (f"stick {self.above + 1} on stick {self.below + 1}, "
                    f"y in [{self.lo:.2f}, {self.hi:.2f}] mm")
        return (f"end faces of sticks {self.below + 1} and {self.above + 1} at "
                f"y = {self.at:.2f} mm")


def find_contacts(sticks: list[Placement], table=(-math.inf, math.inf)) -> list[Contact]:
    """All contact intervals among placed sticks (and the table under level 1)."""
    contacts = []
    for i, s in enumerate(sticks):
        lo, hi = s.y_mm - _HALF, s.y_mm + _HALF
        if s.level == 1:
            a, b = max(lo, table[0]), min(hi, table[1])
            if b > a:
                contacts.append(Contact("table", -1, i, a, b, 0.0))
        for j, t in enumerate(sticks):
            if t.level == s.level - 1:
                a, b = max(lo, t.y_mm - _HALF), min(hi, t.y_mm + _HALF)
                if b > a:
                    contacts.append(Contact("stack", j, i, a, b, (s.level - 1) * LEVEL_MM))
            elif t.level == s.level and j < i:
                gap = abs(s.y_mm - t.y_mm) - STICK_MM
                if gap < -TOUCH_TOL_MM:
                    raise OverlapError(f"sticks {j} and {i} overlap on level {s.level} "
                                       f"({-gap:.3f} mm)")
                if gap <= TOUCH_TOL_MM:
                    left, right = (j, i) if t.y_mm < s.y_mm else (i, j)
                    face = (sticks[left].y_mm + sticks[right].y_mm) / 2
                    contacts.append(Contact("end", left, right, (s.level - 1) * LEVEL_MM,
                                            s.level * LEVEL_MM, face))
    return contacts


# Friction coefficients above this are analysed at it. More friction never makes a stack
# less stable (the set of balancing forces only grows), so the cap is conservative; and
# beyond it the program is badly scaled (measured before the cap: the lab design's margin
# is 12.83 mm from mu = 0.5 to 1e3, then falls to -1.44 mm at mu = 1e6).
MU_CAP = 2.0


def _equilibrium(sticks, contacts, delta, mu, residual=False):
    """(A, b, lb, ub, C, active) of the balance equations A x = b, lb <= x <= ub, C x <= 0,
    with every contact shrunk by `delta` (one number, or one per contact).

    x holds, per active contact, [n_a, t_a, n_b, t_b]; with residual=True it ends with
    per-stick residual moments (r+, r-) >= 0. `active` lists the contacts used.
    """
    mu = min(mu, MU_CAP)
    deltas = np.broadcast_to(np.asarray(delta, dtype=float), (len(contacts),))
    keep = [k for k, c in enumerate(contacts)
            if deltas[k] <= 0 or c.width() > 2 * deltas[k] + 1e-12]
    active = [contacts[k] for k in keep]
    n_sticks, n_active = len(sticks), len(active)
    n_force = 4 * n_active
    n = n_force + (2 * n_sticks if residual else 0)
    A = np.zeros((3 * n_sticks, n))
    b = np.zeros(3 * n_sticks)
    b[1::3] = 1.0  # each stick's weight
    lb, ub = np.zeros(n), np.full(n, np.inf)
    C = np.zeros((4 * n_active, n))
    if n_active:
        centres = np.array([(s.y_mm, (s.level - 0.5) * LEVEL_MM) for s in sticks])
        d = deltas[keep]
        lo = np.array([c.lo for c in active]) + d
        hi = np.array([c.hi for c in active]) - d
        at = np.array([c.at for c in active])
        end = np.array([c.kind == "end" for c in active])
        # Force points (2 per contact, in column order) and the unit normal / tangent there.
        along = np.stack([lo, hi], axis=1).ravel()
        across = np.repeat(at, 2)
        is_end = np.repeat(end, 2)
        py = np.where(is_end, across, along)
        pz = np.where(is_end, along, across)
        normal = np.where(is_end[:, None], [1.0, 0.0], [0.0, 1.0])
        tangent = normal[:, ::-1]
        cols_n = np.arange(0, n_force, 2)
        above = np.repeat([c.above for c in active], 2)
        below = np.repeat([c.below for c in active], 2)
        for body, sign in ((above, 1.0), (below, -1.0)):
            ok = body >= 0
            bi = body[ok]
            rel_y, rel_z = py[ok] - centres[bi, 0], pz[ok] - centres[bi, 1]
            for cols, f in ((cols_n[ok], normal[ok]), (cols_n[ok] + 1, tangent[ok])):
                fy, fz = sign * f[:, 0], sign * f[:, 1]
                np.add.at(A, (3 * bi, cols), fy)
                np.add.at(A, (3 * bi + 1, cols), fz)
                np.add.at(A, (3 * bi + 2, cols), rel_y * fz - rel_z * fy)
        cols_t = cols_n + 1
        if mu > 0:
            lb[cols_t] = -np.inf
            rows = np.arange(0, 4 * n_active, 2)
            C[rows, cols_t], C[rows, cols_n] = 1.0, -mu
            C[rows + 1, cols_t], C[rows + 1, cols_n] = -1.0, -mu
        else:
            ub[cols_t] = 0.0
    if residual:
        r = np.arange(n_sticks)
        A[3 * r + 2, n_force + 2 * r] = 1.0
        A[3 * r + 2, n_force + 2 * r + 1] = -1.0
    return A, b, lb, ub, C, active


_SOLVER = ClpSolver()
_EXACT = 1e-9  # stick weights, and stick weights x mm


def _solve(blocks, residual=False):
    """Solve the block-diagonal program of several independent stages.

    Returns (feasible, x per block)."""
    sizes = [blk[0].shape[1] for blk in blocks]
    rows = [blk[0].shape[0] for blk in blocks]
    crow = [blk[4].shape[0] for blk in blocks]
    n, m, mc = sum(sizes), sum(rows), sum(crow)
    A = np.zeros((m, n))
    b = np.zeros(m)
    C = np.zeros((mc, n))
    lb, ub = np.zeros(n), np.zeros(n)
    r0 = c0 = k0 = 0
    for (Ai, bi, lbi, ubi, Ci, _), ni, mi, mci in zip(blocks, sizes, rows, crow):
        A[r0:r0 + mi, k0:k0 + ni] = Ai
        b[r0:r0 + mi] = bi
        C[c0:c0 + mci, k0:k0 + ni] = Ci
        lb[k0:k0 + ni], ub[k0:k0 + ni] = lbi, ubi
        r0, c0, k0 = r0 + mi, c0 + mci, k0 + ni
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(n, "f")
    prog.AddLinearEqualityConstraint(A, b, x)
    prog.AddBoundingBoxConstraint(lb, ub, x)
    if mc and np.any(C):
        prog.AddLinearConstraint(C, np.full(mc, -np.inf), np.zeros(mc), x)
    if residual:
        weights = np.zeros(n)
        k0 = 0
        for blk, ni in zip(blocks, sizes):
            n_force = 4 * len(blk[5])
            weights[k0 + n_force:k0 + ni] = 1.0
            k0 += ni
        prog.AddLinearCost(weights, x)
    result = _SOLVER.Solve(prog)
    if not result.is_success():
        return False, None
    values = result.GetSolution(x)
    # CLP accepts bound violations up to its own tolerance (~1e-5 here): at a tipping point
    # that would read as a margin of a few micrometres. Accept only a solution that really
    # balances, so that an exactly balanced stack has margin 0.
    if (np.any(values < lb - _EXACT) or np.any(values > ub + _EXACT)
            or np.abs(A @ values - b).max(initial=0.0) > _EXACT
            or (mc and (C @ values).max() > _EXACT)):
        return False, None
    out, k0 = [], 0
    for ni in sizes:
        out.append(values[k0:k0 + ni])
        k0 += ni
    return True, out


@dataclass
class StabilityResult:
    """Balance of one set of placed sticks.

    forces: per contact in `contacts`, [n_a, t_a, n_b, t_b] (stick weights) at the interval
    ends, from a balancing solution with the full (unshrunk) intervals; None if unbalanced.
    """

    balanced: bool
    margin_mm: float
    contacts: list[Contact]
    forces: np.ndarray | None
    binding: list[Contact] = field(default_factory=list)  # contacts with no room left
    sticks: list[Placement] = field(default_factory=list)


def stage_feasible(stage_sticks, stage_contacts, delta, mu) -> bool:
    blocks = [_equilibrium(s, c, delta, mu) for s, c in zip(stage_sticks, stage_contacts)]
    return _solve(blocks)[0]


def bisect_margin(balances: Callable[[float], bool], tol: float, hi: float = _HALF) -> float:
    """Largest delta <= hi (bisection to `tol` mm) with balances(delta); the lower end of the
    final bracket, so a reported margin is always one that balances; -inf if not even
    delta = -half a stick's length balances. (The 2-D and the 3-D analysis both use it.)"""
    if balances(0.0):
        lo = 0.0
    else:
        lo, hi = -_HALF, min(hi, 0.0)
        if not balances(lo):
            return -math.inf
    if balances(hi):
        return hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if balances(mid):
            lo = mid
        else:
            hi = mid
    return lo


def _margin(sticks, contacts, mu, tol, hi=_HALF) -> float:
    """Largest delta <= hi (bisection to `tol` mm) at which the sticks balance."""
    return bisect_margin(lambda delta: stage_feasible([sticks], [contacts], delta, mu), tol, hi)


def _binding_contacts(sticks, contacts, margin, mu, tol) -> list[Contact]:
    """The contacts that have no room left at the margin: with every other contact shrunk
    by the margin, shrinking just this one a little further unbalances the sticks."""
    base = np.full(len(contacts), margin - tol)
    binding = []
    for k in range(len(contacts)):
        deltas = base.copy()
        deltas[k] = margin + max(10 * tol, 1e-4)
        if not _solve([_equilibrium(sticks, contacts, deltas, mu)])[0]:
            binding.append(contacts[k])
    return binding


def analyze(sticks: list[Placement], friction: float = 0.0, table=(-math.inf, math.inf),
            tol: float = 1e-5, binding: bool = True) -> StabilityResult:
    """Balance, margin (mm, to `tol`), contacts and forces of one set of placed sticks."""
    _check_inputs(sticks, friction)
    contacts = find_contacts(sticks, table)
    margin = _margin(sticks, contacts, friction, tol)
    balanced = margin >= 0.0
    forces = None
    block = _equilibrium(sticks, contacts, 0.0, friction)
    ok, x = _solve([block])
    if ok:
        forces = x[0].reshape(-1, 4)
    bind = []
    if binding and math.isfinite(margin) and margin < _HALF:
        bind = _binding_contacts(sticks, contacts, margin, friction, tol)
    return StabilityResult(balanced, margin, contacts, forces, bind, list(sticks))


@dataclass
class BuildAnalysis:
    """Every stage of a design's build order."""

    design: BridgeDesign
    friction: float
    stages: list[StabilityResult]

    @property
    def buildable(self) -> bool:
        return all(s.balanced for s in self.stages)

    @property
    def margin_mm(self) -> float:
        return min(s.margin_mm for s in self.stages)

    @property
    def final(self) -> StabilityResult:
        return self.stages[-1]


def analyze_build(design: BridgeDesign, friction: float = 0.0, tol: float = 1e-5,
                  binding: bool = True) -> BuildAnalysis:
    """Analyse each stage of the build (a design is buildable iff every stage balances)."""
    return BuildAnalysis(design, friction,
                         [analyze(stage, friction, tol=tol, binding=binding)
                          for stage in design.stages()])


def build_margin(design_or_stages, friction: float = 0.0, tol: float = 1e-4) -> float:
    """The smallest stage margin of a build (what the optimizer and the robustness estimate
    call): the finished bridge's margin by bisection, then each earlier stage only checked
    at the running minimum and bisected below it when it cannot reach it."""
    stages = design_or_stages.stages() if isinstance(design_or_stages, BridgeDesign) \
        else design_or_stages
    for stage in stages:
        _check_inputs(stage, friction)
    contacts = [find_contacts(stage) for stage in stages]
    margin = _margin(stages[-1], contacts[-1], friction, tol)
    for stage, stage_contacts in zip(stages[-2::-1], contacts[-2::-1]):
        if not math.isfinite(margin):
            break
        if not stage_feasible([stage], [stage_contacts], margin, friction):
            margin = _margin(stage, stage_contacts, friction, tol, hi=margin)
    return margin


def build_stands(stages, friction: float = 0.0, inset_mm: float = 0.0) -> bool:
    """Whether every stage balances (one program over all stages), every contact interval
    shrunk by inset_mm at both ends (a model whose contact points sit inside the edges)."""
    contacts = [find_contacts(stage) for stage in stages]
    return stage_feasible(stages, contacts, inset_mm, friction)


def _check_inputs(sticks, friction) -> None:
    if friction < 0 or not math.isfinite(friction):
        raise DesignError(f"friction must be >= 0, got {friction:g}")
    if not sticks:
        raise DesignError("no sticks to analyse")
    for i, s in enumerate(sticks):
        if s.level < 1:
            raise DesignError(f"stick {i}: level must be >= 1, got {s.level}")
        if not (math.isfinite(s.y_mm) and abs(s.y_mm) <= 1000.0):
            raise DesignError(f"stick {i}: y offset must be finite and within +-1000 mm, "
                              f"got {s.y_mm!r}")
