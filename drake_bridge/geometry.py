"""Geometry of the lab's table: a scenario's {translation, rpy_deg} pose as a Drake
RigidTransform; a flat stick's footprint, its gap to another, boxes it must keep in or out
of (the table, the base plate, the calibration markers)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from drake_bridge import lab

MARKER_CLEARANCE = 0.01  # sticks keep this far from a calibration marker (m)


def pose_to_transform(pose) -> RigidTransform:
    """X of a pose with `translation` (m) and `rpy_deg` (roll, pitch, yaw in degrees)."""
    return RigidTransform(RollPitchYaw(np.radians(pose.rpy_deg)), np.array(pose.translation))


def stick_corners(x: float, y: float, yaw: float) -> np.ndarray:
    """The four footprint corners (4 x 2) of a flat stick at (x, y, yaw rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = lab.STICK_LENGTH / 2, lab.STICK_WIDTH / 2
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return local @ np.array([[c, s], [-s, c]]) + [x, y]


def footprint_gap(a, b) -> float:
    """Separation (m) of two flat sticks' footprints (anything with x, y in m and yaw_deg)
    along the best separating axis.

    Positive: the largest gap over the four edge normals (a lower bound on the true distance,
    exact for parallel sticks); <= 0: they overlap.
    """
    ca = stick_corners(a.x, a.y, math.radians(a.yaw_deg))
    cb = stick_corners(b.x, b.y, math.radians(b.yaw_deg))
    best = -math.inf
    for corners in (ca, cb):
        for k in range(2):
            edge = corners[k + 1] - corners[k]
            n = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
            pa, pb = ca @ n, cb @ n
            best = max(best, pb.min() - pa.max(), pa.min() - pb.max())
    return best


def inside_box(corners: np.ndarray, box) -> bool:
    x0, x1, y0, y1 = box
    return bool((corners[:, 0] >= x0).all() and (corners[:, 0] <= x1).all()
                and (corners[:, 1] >= y0).all() and (corners[:, 1] <= y1).all())


def overlaps_box(corners: np.ndarray, box) -> bool:
    x0, x1, y0, y1 = box
    return bool(corners[:, 0].max() > x0 and corners[:, 0].min() < x1
                and corners[:, 1].max() > y0 and corners[:, 1].min() < y1)


def stick_fits(pose, markers) -> bool:
    """Whether a flat stick lies where the scenario's checks allow one: on the table, off
    the robot's base plate, and MARKER_CLEARANCE from every calibration marker."""
    corners = stick_corners(pose.x, pose.y, math.radians(pose.yaw_deg))
    return (inside_box(corners, lab.TABLE_BOUNDS)
            and not overlaps_box(corners, lab.BASE_PLATE_BOUNDS)
            and not any(overlaps_box(corners, marker_box(m, MARKER_CLEARANCE))
                        for m in markers))


def marker_corners(m) -> np.ndarray:
    h = lab.BLOCK / 2
    return np.array([[m[0] - h, m[1] - h], [m[0] + h, m[1] + h]])


def marker_box(m, clearance: float) -> tuple[float, float, float, float]:
    h = lab.BLOCK / 2 + clearance
    return (m[0] - h, m[0] + h, m[1] - h, m[1] + h)

