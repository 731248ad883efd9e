"""Closed-form UR3 kinematics for the suction-cup tip, and the lab's geometric IK.

Frames (monogram notation):
  W  world (the lab's frame, z = 0 on the table top),
  B  the robot's DH / controller base frame (`base` in models/ur3.urdf),
  F  the tool flange (`tool0`, which is DH frame 6),
  T  the suction-cup tip (`cup_tip` in models/suction_cup.sdf).

Joint angles are the UR controller's (and the URDF's), in radians.

`UR3Kinematics.ik` is exact for the product's own model: FK(IK(X)) = X to round-off.
`lab_ik` is the lab's pencil-and-paper IK with its rounded link lengths, kept for comparison.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_bridge.errors import InputError

# UR3 (CB3) DH parameters (m, rad).
D1, A2, A3, D4, D5, D6 = 0.1519, -0.24365, -0.21325, 0.11235, 0.08535, 0.0819
DH_A = np.array([0.0, A2, A3, 0.0, 0.0, 0.0])
DH_D = np.array([D1, 0.0, 0.0, D4, D5, D6])
DH_ALPHA = np.array([math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0])

# Suction cup on the flange: 53.5 mm to the side (L9), 59 mm out (L10). The tip frame's x
# points from the flange axis to the cup, z out of the cup (see models/suction_cup.sdf).
CUP_LATERAL = 0.0535
CUP_AXIAL = 0.059

JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)

TWO_PI = 2.0 * math.pi


def _rot_z(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _homogeneous(R: np.ndarray, p) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = p
    return X


def X_FT_default() -> np.ndarray:
    """Pose of the cup tip T in the flange frame F (4 x 4)."""
    return _homogeneous(_rot_z(math.pi), [-CUP_LATERAL, 0.0, CUP_AXIAL])


def top_down_pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """X_WT (4 x 4) for the cup tip at world (x, y, z) pointing straight down.

    `yaw` (rad) is the world angle of the tip frame's x axis, i.e. the direction from the
    flange axis to the cup, as in the lab's IK.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    # RotZ(yaw) * RotX(pi): z down, x at the yaw angle.
    R = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])
    return _homogeneous(R, [x, y, z])


def _dh_rotation(theta: np.ndarray, alpha: float) -> np.ndarray:
    """Rz(theta) Rx(alpha) for an array of theta -> (..., 3, 3)."""
    c, s = np.cos(theta), np.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    R = np.empty(theta.shape + (3, 3))
    R[..., 0, 0] = c
    R[..., 0, 1] = -s * ca
    R[..., 0, 2] = s * sa
    R[..., 1, 0] = s
    R[..., 1, 1] = c * ca
    R[..., 1, 2] = -c * sa
    R[..., 2, 0] = 0.0
    R[..., 2, 1] = sa
    R[..., 2, 2] = ca
    return R


def _dh_transforms(Q: np.ndarray) -> list[np.ndarray]:
    """The six DH link transforms for a batch of configurations Q (N x 6): list of N x 4 x 4."""
    out = []
    for i in range(6):
        T = np.zeros(Q.shape[:1] + (4, 4))
        T[:, :3, :3] = _dh_rotation(Q[:, i], DH_ALPHA[i])
        T[:, 0, 3] = DH_A[i] * np.cos(Q[:, i])
        T[:, 1, 3] = DH_A[i] * np.sin(Q[:, i])
        T[:, 2, 3] = DH_D[i]
        T[:, 3, 3] = 1.0
        out.append(T)
    return out


def flange_fk_batch(Q: np.ndarray) -> np.ndarray:
    """X_BF for a batch of configurations Q (N x 6) -> N x 4 x 4."""
    Ts = _dh_transforms(np.atleast_2d(np.asarray(Q, dtype=float)))
    X = Ts[0]
    for T in Ts[1:]:
        X = X @ T
    return X


# Branch signs. Solution index b = 4 * shoulder + 2 * wrist + elbow: q1 has 2 values per
# pose, (q5, q6) 2 per q1, and (q2, q3, q4) 2 per (q1, q5, q6).
_SIGNS = np.array([1.0, -1.0])


def _branch(a: np.ndarray) -> np.ndarray:
    """(N, k) -> (N, 2k): each column followed by its +/- branch (sign times a)."""
    return (a[:, :, None] * _SIGNS).reshape(a.shape[0], -1)


def _twice(a: np.ndarray) -> np.ndarray:
    """(N, k) -> (N, 2k): each column repeated for the two sub-branches below it."""
    return np.repeat(a, 2, axis=1)



def _flange_ik_batch(X_BF: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All eight analytic IK branches for flange poses X_BF (N x 4 x 4).

    Hawkins' closed form for UR arms, written out element by element and vectorised over
    poses, each angle computed once per distinct branch. Returns (Q, valid): Q is N x 8 x 6
    (angles not wrapped), valid N x 8.
    """
    r = X_BF[:, :3, :3]
    px6, py6, pz6 = X_BF[:, 0, 3:4], X_BF[:, 1, 3:4], X_BF[:, 2, 3:4]

    def R(i, j, k=1):  # entry (i, j) of R_BF, repeated for k branches
        return np.repeat(r[:, i, j:j + 1], k, axis=1)

    p05x = px6 - D6 * R(0, 2)
    p05y = py6 - D6 * R(1, 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio1 = D4 / np.hypot(p05x, p05y)
        ok1 = np.abs(ratio1) <= 1.0                                      # N x 1
        q1 = np.arctan2(p05y, p05x) + _branch(np.arccos(np.clip(ratio1, -1, 1))) + math.pi / 2
        s1, c1 = np.sin(q1), np.cos(q1)                                  # N x 2
        arg5 = (px6 * s1 - py6 * c1 - D4) / D6
        ok5 = _twice(np.abs(arg5) <= 1.0 + 1e-12) & ok1                  # N x 4
        q5 = _branch(np.arccos(np.clip(arg5, -1.0, 1.0)))
        s1, c1 = _twice(s1), _twice(c1)
        s5, c5 = np.sin(q5), np.cos(q5)
        singular = np.abs(s5) < 1e-10  # wrist singularity: q6 is free, take 0
        s5_safe = np.where(singular, 1.0, s5)
        # The base's x and y axes seen from the flange are the rows of R_BF.
        q6 = np.where(singular, 0.0, np.arctan2(
            (-R(0, 1, 4) * s1 + R(1, 1, 4) * c1) / s5_safe,
            (R(0, 0, 4) * s1 - R(1, 0, 4) * c1) / s5_safe))
        s6, c6 = np.sin(q6), np.cos(q6)
        # Origin of frame 4 (wrist-1 centre): p04 = p06 + d5 (s6 x6 + c6 y6) - d6 z6, then in
        # frame 1, where the shoulder and elbow form a planar 2R chain.
        p04 = [p + D5 * (s6 * R(i, 0, 4) + c6 * R(i, 1, 4)) - D6 * R(i, 2, 4)
               for i, p in enumerate((px6, py6, pz6))]
        px = c1 * p04[0] + s1 * p04[1]
        pz = p04[2] - D1
        dist2 = px * px + pz * pz
        arg3 = (dist2 - A2 * A2 - A3 * A3) / (2.0 * A2 * A3)
        valid = _twice(ok5 & (np.abs(arg3) <= 1.0 + 1e-12))              # N x 8
        q3 = _branch(np.arccos(np.clip(arg3, -1.0, 1.0)))
        q2 = _twice(np.arctan2(-pz, -px)) - np.arcsin(
            np.clip(-A3 * np.sin(q3) / _twice(np.sqrt(dist2)), -1.0, 1.0))
        # The first column of R14 = R10 R06 R64 is Rz(q2 + q3 + q4) in frame 1.
        w = [c5 * c6 * R(i, 0, 4) - c5 * s6 * R(i, 1, 4) - s5 * R(i, 2, 4) for i in range(3)]
        q4 = _twice(np.arctan2(w[2], c1 * w[0] + s1 * w[1])) - q2 - q3
    Q = np.stack([_twice(_twice(q1)), q2, q3, q4, _twice(q5), _twice(q6)], axis=-1)
    return Q, valid


def _flange_ik_one(X_BF: np.ndarray) -> list[tuple[int, list[float]]]:
    """The same closed form as `_flange_ik_batch` for one pose, in scalar math.

    A single pose is the planner's common case; scalar math is ~5x faster there than numpy's
    per-call overhead on tiny arrays. Returns [(branch index, q)] for the branches that exist.
    """
    (r00, r01, r02, px6), (r10, r11, r12, py6), (r20, r21, r22, pz6) = X_BF[:3].tolist()
    p05x, p05y = px6 - D6 * r02, py6 - D6 * r12
    ratio1 = D4 / math.hypot(p05x, p05y)
    if abs(ratio1) > 1.0:
        return []
    out = []
    for i_s, sign_s in enumerate((1.0, -1.0)):
        q1 = math.atan2(p05y, p05x) + sign_s * math.acos(ratio1) + math.pi / 2
        s1, c1 = math.sin(q1), math.cos(q1)
        arg5 = (px6 * s1 - py6 * c1 - D4) / D6
        if abs(arg5) > 1.0 + 1e-12:
            continue
        for i_w, sign_w in enumerate((1.0, -1.0)):
            q5 = sign_w * math.acos(max(-1.0, min(1.0, arg5)))
            s5, c5 = math.sin(q5), math.cos(q5)
            if abs(s5) < 1e-10:
                q6 = 0.0
            else:
                q6 = math.atan2((-r01 * s1 + r11 * c1) / s5, (r00 * s1 - r10 * c1) / s5)
            s6, c6 = math.sin(q6), math.cos(q6)
            p04x = px6 + D5 * (s6 * r00 + c6 * r01) - D6 * r02
            p04y = py6 + D5 * (s6 * r10 + c6 * r11) - D6 * r12
            p04z = pz6 + D5 * (s6 * r20 + c6 * r21) - D6 * r22
            px, pz = c1 * p04x + s1 * p04y, p04z - D1
            dist2 = px * px + pz * pz
            arg3 = (dist2 - A2 * A2 - A3 * A3) / (2.0 * A2 * A3)
            if abs(arg3) > 1.0 + 1e-12:
                continue
            wx = c5 * c6 * r00 - c5 * s6 * r01 - s5 * r02
            wy = c5 * c6 * r10 - c5 * s6 * r11 - s5 * r12
            wz = c5 * c6 * r20 - c5 * s6 * r21 - s5 * r22
            q234 = math.atan2(wz, c1 * wx + s1 * wy)
            for i_e, sign_e in enumerate((1.0, -1.0)):
                q3 = sign_e * math.acos(max(-1.0, min(1.0, arg3)))
                q2 = math.atan2(-pz, -px) - math.asin(
                    max(-1.0, min(1.0, -A3 * math.sin(q3) / math.sqrt(dist2))))
                out.append((4 * i_s + 2 * i_w + i_e, [q1, q2, q3, q234 - q2 - q3, q5, q6]))
    return out


@dataclass(frozen=True)
class JointLimits:
    """Position limits (rad) per joint. The joint-6 window is the last entry."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    @staticmethod
    def lab_default() -> JointLimits:
        d = math.radians
        return JointLimits(
            lower=(d(-360), d(-360), d(-180), d(-360), d(-360), d(-170)),
            upper=(d(360), d(360), d(180), d(360), d(360), d(170)),
        )


class UR3Kinematics:
    """Exact closed-form kinematics of the cup tip for a UR3 placed at X_WB.

    `ik` returns every branch (up to 8) that fits the joint limits, each angle taken as the
    2*pi-equivalent nearest the reference configuration, sorted by distance from it.
    """

    def __init__(self, X_WB: np.ndarray | None = None, X_FT: np.ndarray | None = None,
                 limits: JointLimits | None = None):
        self.X_WB = np.array(X_WB if X_WB is not None else
                             _homogeneous(np.eye(3), [-0.15, 0.15, 0.01]), dtype=float)
        self.X_FT = np.array(X_FT if X_FT is not None else X_FT_default(), dtype=float)
        self.limits = limits or JointLimits.lab_default()
        self._lower = np.array(self.limits.lower)
        self._upper = np.array(self.limits.upper)
        self._X_BW = np.linalg.inv(self.X_WB)
        self._X_TF = np.linalg.inv(self.X_FT)

    # Forward kinematics.
    def fk(self, q) -> np.ndarray:
        """X_WT (4 x 4) for one configuration."""
        return self.fk_batch(np.asarray(q, dtype=float)[None, :])[0]

    def fk_batch(self, Q) -> np.ndarray:
        """X_WT (N x 4 x 4) for N configurations (N x 6)."""
        return self.X_WB @ flange_fk_batch(Q) @ self.X_FT

    # Inverse kinematics.
    def ik(self, X_WT: np.ndarray, q_ref=None) -> list[np.ndarray]:
        """All solutions for one tip pose, nearest q_ref first (empty if unreachable)."""
        X_BF = self._X_BW @ np.asarray(X_WT, dtype=float) @ self._X_TF
        ref = [0.0] * 6 if q_ref is None else [float(v) for v in q_ref]
        lower, upper = self.limits.lower, self.limits.upper
        found = []
        for _, q in _flange_ik_one(X_BF):
            for j in range(6):  # same rule as ik_batch: nearest turn, then back inside
                v = ref[j] + (q[j] - ref[j] + math.pi) % TWO_PI - math.pi
                v = v - TWO_PI if v > upper[j] else (v + TWO_PI if v < lower[j] else v)
                if not lower[j] - 1e-12 <= v <= upper[j] + 1e-12:
                    break
                q[j] = v
            else:
                found.append((math.dist(q, ref), q))
        found.sort(key=lambda item: item[0])
        return [np.array(q) for _, q in found]

    def ik_batch(self, X_WT: np.ndarray, q_ref=None) -> tuple[np.ndarray, np.ndarray]:
        """IK for N tip poses (N x 4 x 4).

        Returns (Q, valid): Q is N x 8 x 6, valid N x 8, each row's valid solutions first and
        sorted by distance from q_ref (default: all zeros); invalid entries are NaN.
        """
        X_WT = np.asarray(X_WT, dtype=float)
        X_BF = self._X_BW @ X_WT @ self._X_TF
        Q, valid = _flange_ik_batch(X_BF)
        ref = np.zeros(6) if q_ref is None else np.asarray(q_ref, dtype=float)
        # Each joint: the 2*pi-equivalent nearest the reference, moved by one turn back inside
        # the limits when the nearest falls outside (limits are at most 4*pi wide).
        Q = ref + (Q - ref + math.pi) % TWO_PI - math.pi
        Q = np.where(Q > self._upper, Q - TWO_PI, Q)
        Q = np.where(Q < self._lower, Q + TWO_PI, Q)
        inside = ((Q >= self._lower - 1e-12) & (Q <= self._upper + 1e-12)).all(axis=-1)
        valid = valid & inside
        dist = np.where(valid, np.linalg.norm(Q - ref, axis=-1), np.inf)
        order = np.argsort(dist, axis=1, kind="stable")
        Q = np.take_along_axis(Q, order[..., None], axis=1)
        valid = np.take_along_axis(valid, order, axis=1)
        Q[~valid] = np.nan
        return Q, valid

    def top_down_ik(self, x: float, y: float, z: float, yaw: float, q_ref=None):
        """Solutions for the cup pointing straight down at (x, y, z) with the given yaw."""
        return self.ik(top_down_pose(x, y, z, yaw), q_ref)


# The lab's rounded link lengths (m), L1..L10.
LAB_L = (0.152, 0.120, 0.244, 0.093, 0.213, 0.083, 0.083, 0.082, 0.0535, 0.059)


def lab_ik(x_w: float, y_w: float, z_w: float, yaw_deg: float) -> np.ndarray:
    """The lab's geometric IK (ECE 470 lab 4): cup tip at world (x, y, z), yaw in degrees.

    Joint 5 is fixed at -90 deg (cup straight down); yaw enters through joint 6
    (theta6 = theta1 + 90 deg - yaw). Uses the rounded lengths L1..L10 and the lab's fixed base
    at world (-0.15, 0.15, 0.01), so it is a few millimetres off the exact model by design.
    Returns controller joint angles (rad). Raises ValueError when the pose is out of reach.
    """
    L1, L2, L3, L4, L5, L6, L7, L8, L9, L10 = LAB_L
    x_grip, y_grip, z_grip = x_w + 0.15, y_w - 0.15, z_w - 0.01
    yaw = math.radians(yaw_deg)
    x_cen = x_grip - L9 * math.cos(yaw)
    y_cen = y_grip - L9 * math.sin(yaw)
    z_cen = z_grip
    r_cen = math.hypot(x_cen, y_cen)
    lateral = L2 - L4 + L6
    if r_cen < lateral:
        raise InputError(f"lab_ik: wrist centre {r_cen:.3f} m from the base axis, inside the "
                         f"{lateral:.3f} m shoulder offset")
    t1 = math.atan2(y_cen, x_cen) - math.asin(lateral / r_cen)
    t6 = t1 + math.pi / 2 - yaw
    x3 = x_cen - L7 * math.cos(t1) + lateral * math.sin(t1)
    y3 = y_cen - L7 * math.sin(t1) - lateral * math.cos(t1)
    z3 = z_cen + L10 + L8
    r = math.hypot(x3, y3)
    zp = z3 - L1
    d = math.hypot(r, zp)
    cos_elbow = (L3 * L3 + L5 * L5 - d * d) / (2 * L3 * L5)
    if abs(cos_elbow) > 1.0:
        raise InputError(f"lab_ik: ({x_w:.3f}, {y_w:.3f}, {z_w:.3f}) is out of the arm's reach")
    t3 = math.pi - math.acos(cos_elbow)
    t2 = -(math.atan2(zp, r) + math.acos((L3 * L3 + d * d - L5 * L5) / (2 * L3 * d)))
    t4 = -t2 - t3
    t5 = -math.pi / 2
    # Lab angles -> controller angles.
    return np.array([t1 + math.pi, t2, t3, t4 - math.pi / 2, t5, t6])
