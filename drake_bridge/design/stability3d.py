"""Static stability of placed sticks in 3-D: each stick a box at its pose (across the axis,
along it, its level, its yaw), not only a block in the bridge's vertical plane.

Contacts are polygons: where the footprints of a stick and one on the level below (or the
table) overlap, and the shared end face of two parallel sticks of one level touching end to
end. A contact's pressure is represented exactly by forces at its polygon's vertices, each
with a non-negative normal and, with friction, a tangential part inside the linearized
cone |t1| + |t2| <= mu n (inside Coulomb's, so a verdict of "stands" holds under Coulomb
too). The sticks stand iff forces exist that balance every stick, force and moment, in
3-D: a linear feasibility program (Drake's MathematicalProgram, CLP).

A stage's margin is the largest distance delta by which every contact polygon can be
offset inward (each edge moved in by delta) with the sticks still balanced; negative: how
far the polygons would have to grow. For sticks along the axis this is the 2-D analysis'
margin (stability.py) wherever that is below half a stick's width: a stick can also tip
sideways, over its 25 mm width, which the 2-D model cannot see.

Units: millimetres and stick weights (a stick weighs 1), as in stability.py.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import ClpSolver, MathematicalProgram

from drake_bridge import lab
from drake_bridge.design.bridge import LEVEL_MM, STICK_MM, BridgeDesign, Placement
from drake_bridge.design.stability import bisect_margin
from drake_bridge.errors import DesignError, OverlapError

WIDTH_MM = round(lab.STICK_WIDTH * 1000, 9)   # 25 mm
TOUCH_TOL_MM = 1e-6     # end faces this close count as touching
PARALLEL_TOL_DEG = 1e-6  # end faces meet only between parallel sticks
MU_CAP = 2.0            # as in stability.py: more friction is analysed at this
# A solution must balance to this (stick weights, weight x mm): with friction's two
# tangential columns per point CLP's residuals reach 1e-8; a moment off by 1e-7 weight x mm
# moves a margin by 1e-7 mm.
_EXACT = 1e-7
_SOLVER = ClpSolver()


@dataclass(frozen=True)
class Block:
    """A placed stick: its level (1 on the table), its centre across the bridge axis
    (`x_mm`, world x from the bridge centre) and along it (`y_mm`), and its yaw (deg from
    world x; 90 along the axis)."""

    level: int
    x_mm: float
    y_mm: float
    yaw_deg: float = 90.0

    @property
    def centre(self) -> np.ndarray:
        return np.array([self.x_mm, self.y_mm, (self.level - 0.5) * LEVEL_MM])

    @property
    def axis(self) -> np.ndarray:
        a = math.radians(self.yaw_deg)
        return np.array([math.cos(a), math.sin(a)])

    def footprint(self) -> np.ndarray:
        """The four corners (4 x 2, counter-clockwise) of its footprint, x and y in mm."""
        u = self.axis
        v = np.array([-u[1], u[0]])
        c = np.array([self.x_mm, self.y_mm])
        h, w = STICK_MM / 2, WIDTH_MM / 2
        return np.array([c + h * u + w * v, c - h * u + w * v, c - h * u - w * v,
                         c + h * u - w * v])


def blocks_of(placements: Sequence[Placement]) -> list[Block]:
    """A design's placements as blocks."""
    return [Block(p.level, p.x_mm, p.y_mm, p.yaw_deg) for p in placements]


@dataclass(frozen=True)
class Contact3D:
    """A contact polygon: `above` rests on `below` (-1: the table) at height `z` (kind
    'table' or 'stack', `polygon` in world x, y), or the end faces of `below` and `above`
    meet in the vertical plane through `origin` with in-plane axes `across` (horizontal)
    and z (kind 'end', `polygon` in (across, z), `normal` from `below` to `above`)."""

    kind: str
    below: int
    above: int
    polygon: np.ndarray       # k x 2, counter-clockwise
    z: float = 0.0
    origin: np.ndarray | None = None
    across: np.ndarray | None = None
    normal: np.ndarray | None = None

    def points(self, delta: float) -> np.ndarray:
        """The force points (world, k x 3) of the polygon offset inward by delta (none if
        it vanishes)."""
        poly = offset_polygon(self.polygon, delta)
        if self.kind != "end":
            return np.column_stack([poly, np.full(len(poly), self.z)]) if len(poly) else \
                np.zeros((0, 3))
        assert self.origin is not None and self.across is not None
        a = np.array([self.across[0], self.across[1], 0.0])
        points: np.ndarray = self.origin + poly[:, :1] * a + poly[:, 1:2] * np.array([0, 0, 1.0])
        return points

    def describe(self) -> str:
        if self.kind == "table":
            return f"stick {self.above + 1} on the table"
        if self.kind == "stack":
            return f"stick {self.above + 1} on stick {self.below + 1}"
        return f"end faces of sticks {self.below + 1} and {self.above + 1}"


def _area2(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def clip(poly: np.ndarray, normal: np.ndarray, c: float) -> np.ndarray:
    """The part of a convex polygon where normal . p <= c (Sutherland-Hodgman, one edge)."""
    out = []
    n = len(poly)
    for k in range(n):
        p, q = poly[k], poly[(k + 1) % n]
        dp, dq = normal @ p - c, normal @ q - c
        if dp <= 0:
            out.append(p)
        if dp * dq < 0:
            out.append(p + (q - p) * (dp / (dp - dq)))
    return np.array(out) if out else np.zeros((0, 2))


def intersect(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The intersection of two convex counter-clockwise polygons."""
    out = a
    for normal, c in _half_planes(b):
        out = clip(out, normal, c)
        if len(out) == 0:
            break
    return out


def _half_planes(poly: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """A convex counter-clockwise polygon as half-planes normal . p <= c (unit normals)."""
    planes = []
    n = len(poly)
    for k in range(n):
        p, q = poly[k], poly[(k + 1) % n]
        e = q - p
        length = float(np.hypot(*e))
        if length < 1e-12:
            continue
        normal = np.array([e[1], -e[0]]) / length   # outward for counter-clockwise
        planes.append((normal, float(normal @ p)))
    return planes


def offset_polygon(poly: np.ndarray, delta: float) -> np.ndarray:
    """A convex polygon with every edge moved inward by delta (outward where delta < 0);
    empty where nothing is left."""
    if len(poly) < 3 or abs(_area2(poly)) < 1e-12:
        return np.zeros((0, 2))
    if delta == 0.0:
        return poly
    reach = float(np.abs(poly).max()) + abs(delta) + 1.0
    out = np.array([[-reach, -reach], [reach, -reach], [reach, reach], [-reach, reach]],
                   dtype=float)
    for normal, c in _half_planes(poly):
        out = clip(out, normal, c - delta)
        if len(out) == 0:
            return out
    return out if abs(_area2(out)) > 1e-12 else np.zeros((0, 2))


def find_contacts(blocks: Sequence[Block], table: np.ndarray | None = None) -> list[Contact3D]:
    """Every contact polygon among the blocks (and the table under level 1: the table's
    polygon, default unbounded); OverlapError where two blocks of one level overlap."""
    contacts = []
    feet = [b.footprint() for b in blocks]
    for i, s in enumerate(blocks):
        if s.level == 1:
            poly = feet[i] if table is None else intersect(feet[i], table)
            if len(poly) >= 3:
                contacts.append(Contact3D("table", -1, i, poly, 0.0))
        for j, t in enumerate(blocks):
            if t.level == s.level - 1:
                poly = intersect(feet[i], feet[j])
                if len(poly) >= 3 and abs(_area2(poly)) > 1e-9:
                    contacts.append(Contact3D("stack", j, i, poly, (s.level - 1) * LEVEL_MM))
            elif t.level == s.level and j < i:
                contacts.extend(_end_contact(blocks, j, i, feet))
    return contacts


def _end_contact(blocks: Sequence[Block], j: int, i: int,
                 feet: Sequence[np.ndarray]) -> list[Contact3D]:
    """The end faces of two blocks of one level, if they touch; OverlapError if the
    blocks overlap."""
    s, t = blocks[i], blocks[j]
    overlap = intersect(feet[i], feet[j])
    parallel = abs((s.yaw_deg - t.yaw_deg + 90.0) % 180.0 - 90.0) < PARALLEL_TOL_DEG
    if len(overlap) >= 3 and abs(_area2(overlap)) > 1e-6:
        u = s.axis
        gap_along = abs(float(u @ (np.array([s.x_mm - t.x_mm, s.y_mm - t.y_mm])))) - STICK_MM
        if not (parallel and gap_along >= -TOUCH_TOL_MM):
            raise OverlapError(f"sticks {j} and {i} overlap on level {s.level}")
    if not parallel:
        return []
    u = s.axis
    d = np.array([s.x_mm - t.x_mm, s.y_mm - t.y_mm])
    along = float(u @ d)
    if abs(abs(along) - STICK_MM) > TOUCH_TOL_MM:
        return []
    v = np.array([-u[1], u[0]])
    lo = max(-WIDTH_MM / 2, float(v @ d) - WIDTH_MM / 2)
    hi = min(WIDTH_MM / 2, float(v @ d) + WIDTH_MM / 2)
    if hi - lo <= 1e-9:
        return []
    left, right = (j, i) if along > 0 else (i, j)   # the face's normal from left to right
    base = blocks[left]
    face_xy = np.array([base.x_mm, base.y_mm]) + u * STICK_MM / 2
    z0 = (s.level - 1) * LEVEL_MM
    poly = np.array([[lo, 0.0], [hi, 0.0], [hi, LEVEL_MM], [lo, LEVEL_MM]])
    origin = np.array([face_xy[0], face_xy[1], z0])
    return [Contact3D("end", left, right, poly, origin=origin, across=v,
                      normal=np.array([u[0], u[1], 0.0]))]


def _equilibrium(blocks: Sequence[Block], contacts: Sequence[Contact3D],
                 deltas: np.ndarray, mu: float) -> np.ndarray:
    """The balance equations' matrix with every contact offset inward by its delta: six
    rows per stick (force, then moment about its centre) and, per force point, one column
    for its normal force and, with friction, two for its tangential ones."""
    x_axis, y_axis, up = np.eye(3)
    points, directions, above, below = [], [], [], []
    for c, delta in zip(contacts, deltas):
        pts = c.points(float(delta))
        if not len(pts):
            continue
        if c.kind == "end":
            assert c.normal is not None and c.across is not None
            dirs = [c.normal, np.array([c.across[0], c.across[1], 0.0]), up]
        else:
            dirs = [up, x_axis, y_axis]
        dirs = dirs[:1 if mu == 0 else 3]
        points.append(np.repeat(pts, len(dirs), axis=0))
        directions.append(np.tile(dirs, (len(pts), 1)))
        above += [c.above] * (len(pts) * len(dirs))
        below += [c.below] * (len(pts) * len(dirs))
    A = np.zeros((6 * len(blocks), sum(len(p) for p in points)))
    if not points:
        return A
    P, D = np.concatenate(points), np.concatenate(directions)
    centres = np.array([b.centre for b in blocks])
    cols = np.arange(len(P))
    for body, sign in ((np.array(above), 1.0), (np.array(below), -1.0)):
        ok = body >= 0
        f = sign * D[ok]
        m = np.cross(P[ok] - centres[body[ok]], f)
        for k in range(3):
            np.add.at(A, (6 * body[ok] + k, cols[ok]), f[:, k])
            np.add.at(A, (6 * body[ok] + 3 + k, cols[ok]), m[:, k])
    return A


def balanced(blocks: Sequence[Block], contacts: Sequence[Contact3D],
              delta: float | np.ndarray, mu: float) -> bool:
    """Whether forces exist that balance every block with the contacts offset by delta."""
    mu = min(mu, MU_CAP)
    deltas = np.broadcast_to(np.asarray(delta, dtype=float), (len(contacts),))
    A = _equilibrium(blocks, contacts, deltas, mu)
    b = np.zeros(6 * len(blocks))
    b[2::6] = 1.0   # each stick's weight (1), carried by its contacts' forces
    if A.shape[1] == 0:
        return False
    per_point = 1 if mu == 0 else 3
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(A.shape[1], "f")
    prog.AddLinearEqualityConstraint(A, b, x)
    normals = np.arange(0, A.shape[1], per_point)
    lb = np.full(A.shape[1], -np.inf)
    lb[normals] = 0.0
    prog.AddBoundingBoxConstraint(lb, np.full(A.shape[1], np.inf), x)
    if mu > 0:   # |t1| + |t2| <= mu n at every point: four half-spaces
        signs = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])
        C = np.zeros((4 * len(normals), A.shape[1]))
        rows = np.arange(len(C))
        points = np.repeat(normals, 4)
        C[rows, points] = -mu
        C[rows, points + 1] = np.tile(signs[:, 0], len(normals))
        C[rows, points + 2] = np.tile(signs[:, 1], len(normals))
        prog.AddLinearConstraint(C, np.full(len(C), -np.inf), np.zeros(len(C)), x)
    result = _SOLVER.Solve(prog)
    if not result.is_success():
        return False
    values = result.GetSolution(x)
    # As in stability.py: only a solution that really balances counts (CLP's own tolerance
    # would read as a margin of micrometres at a tipping point).
    ok = np.abs(A @ values - b).max(initial=0.0) <= _EXACT and \
        values[normals].min(initial=0.0) >= -_EXACT
    if ok and mu > 0:
        ok = bool((C @ values).max(initial=0.0) <= _EXACT)
    return bool(ok)


@dataclass(frozen=True)
class Stability3D:
    """One set of placed sticks: whether they balance, their margin (mm), the contacts."""

    balanced: bool
    margin_mm: float
    contacts: tuple[Contact3D, ...]


def stage_margin(blocks: Sequence[Block], friction: float = 0.0, tol: float = 1e-5,
                 hi: float = WIDTH_MM / 2, table: np.ndarray | None = None) -> float:
    """The largest inward offset delta <= hi (mm, bisection to `tol`) of every contact
    polygon at which the blocks balance; -inf if they do not balance even with every
    polygon grown by half a stick's length (as the 2-D analysis' floor). `table`: the table
    top's polygon (x, y in mm, counter-clockwise; default unbounded)."""
    _check(blocks, friction)
    contacts = find_contacts(blocks, table)
    return bisect_margin(lambda delta: balanced(blocks, contacts, delta, friction), tol, hi)


def analyze3d(blocks: Sequence[Block], friction: float = 0.0, tol: float = 1e-5,
              table: np.ndarray | None = None) -> Stability3D:
    """Balance and margin (mm, to `tol`) of one set of placed sticks."""
    margin = stage_margin(blocks, friction, tol, table=table)
    return Stability3D(margin >= 0.0, margin, tuple(find_contacts(blocks, table)))


def stage_margins(design: BridgeDesign, friction: float = 0.0,
                  tol: float = 1e-5) -> list[float]:
    """Every stage's margin (mm) in the build order of a design."""
    blocks = blocks_of(design.placements)
    return [stage_margin(blocks[:k + 1], friction, tol) for k in range(len(blocks))]


def _check(blocks: Sequence[Block], friction: float) -> None:
    if friction < 0 or not math.isfinite(friction):
        raise DesignError(f"friction must be >= 0, got {friction:g}")
    if not blocks:
        raise DesignError("no sticks to analyse")
    for i, b in enumerate(blocks):
        if b.level < 1:
            raise DesignError(f"stick {i}: level must be >= 1, got {b.level}")
        for name in ("x_mm", "y_mm", "yaw_deg"):
            value = getattr(b, name)
            if not (math.isfinite(value) and abs(value) <= 1000.0):
                raise DesignError(f"stick {i}: {name} must be finite and within +-1000, "
                                  f"got {value!r}")
