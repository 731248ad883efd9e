"""The checks of a scenario's meaning: ranges, sticks on the table and apart, a camera that
sees the table and every marker. Each failure is a ScenarioError naming the field."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from drake_bridge import lab
from drake_bridge.camera_model import camera_pixel, camera_table_fraction
from drake_bridge.errors import ScenarioError
from drake_bridge.geometry import (
    MARKER_CLEARANCE,
    footprint_gap,
    inside_box,
    marker_box,
    marker_corners,
    overlaps_box,
    stick_corners,
)
from drake_bridge.scenario.schema import (
    CONTACT_SETTINGS,
    DISCRETE_APPROXIMATIONS,
    MARKER_EDGE_PX,
    MAX_CAMERA_PIXELS,
    MAX_CAMERA_SIDE_PX,
    MAX_STICKS,
    MIN_MARKERS,
    PRESETS,
    SURFACE_REPRESENTATIONS,
    Explicit,
    Scenario,
    StickPose,
    disturbance_values,
)


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ScenarioError(message)


def _check_vector(values: Sequence[float], n: int, path: str) -> None:
    _require(len(values) == n, f"scenario field '{path}' needs {n} numbers, got {len(values)}")
    _require(all(math.isfinite(v) for v in values), f"scenario field '{path}' must be finite")


def _in_range(value: float, lo: float, hi: float, path: str, unit: str = "") -> None:
    _require(lo <= value <= hi and math.isfinite(value),
             f"scenario field '{path}' = {value:g}{unit} is out of range [{lo:g}, {hi:g}]{unit}")



def check_sticks_on_table(poses: list[StickPose], path: str, min_gap: float = 0.0,
                          markers: Sequence[Sequence[float]] = ()) -> None:
    x0, x1, y0, y1 = lab.TABLE_BOUNDS
    for i, p in enumerate(poses):
        corners = stick_corners(p.x, p.y, math.radians(p.yaw_deg))
        for j, m in enumerate(markers):
            _require(not overlaps_box(corners, marker_box(m, MARKER_CLEARANCE)),
                     f"scenario field '{path}[{i}]': stick at ({p.x:g}, {p.y:g}) is within "
                     f"{MARKER_CLEARANCE * 1000:.0f} mm of calibration marker markers[{j}] "
                     f"at ({m[0]:g}, {m[1]:g})")
        _require(inside_box(corners, lab.TABLE_BOUNDS),
                 f"scenario field '{path}[{i}]': stick at ({p.x:g}, {p.y:g}) is off the table "
                 f"(its footprint must lie within x in [{x0:g}, {x1:g}], y in [{y0:g}, {y1:g}] m)")
        _require(not overlaps_box(corners, lab.BASE_PLATE_BOUNDS),
                 f"scenario field '{path}[{i}]': stick at ({p.x:g}, {p.y:g}) lies on the robot's "
                 f"base plate (x in [-0.3, 0], y in [0, 0.3] m)")
        for j in range(i):
            gap = footprint_gap(poses[j], p)
            _require(gap >= min_gap - 1e-12,
                     f"scenario field '{path}[{i}]': stick at ({p.x:g}, {p.y:g}) overlaps stick "
                     f"[{j}] at ({poses[j].x:g}, {poses[j].y:g})"
                     + (f" (gap {gap * 1000:.1f} mm, minimum {min_gap * 1000:.1f} mm)"
                        if gap > 0 else ""))


def validate(s: Scenario) -> None:
    """Check ranges and the meaning of a scenario; raise ScenarioError naming the field."""
    r = s.robot
    _check_vector(r.base.translation, 3, "robot.base.translation")
    _check_vector(r.base.rpy_deg, 3, "robot.base.rpy_deg")
    _check_vector(r.home_q_deg, 6, "robot.home_q_deg")
    _check_vector(r.joint6_window_deg, 2, "robot.joint6_window_deg")
    lo, hi = r.joint6_window_deg
    _in_range(lo, -360, 360, "robot.joint6_window_deg[0]", " deg")
    _in_range(hi, lo + 1e-9, 360, "robot.joint6_window_deg[1]", " deg")
    _in_range(r.elbow_limit_deg, 1, 180, "robot.elbow_limit_deg", " deg")
    for name in ("kp", "kd"):
        values = getattr(r, name)
        _check_vector(values, 6, f"robot.{name}")
        for i, v in enumerate(values):
            _in_range(v, 0, 1e5, f"robot.{name}[{i}]")
    for i, q in enumerate(r.home_q_deg):
        limit = r.elbow_limit_deg if i == 2 else 360
        if i == 5:
            _in_range(q, lo, hi, f"robot.home_q_deg[{i}]", " deg")
        else:
            _in_range(q, -limit, limit, f"robot.home_q_deg[{i}]", " deg")

    d = s.disturbances
    _require(d.preset in PRESETS, f"scenario field 'disturbances.preset' = {d.preset!r}: "
             f"must be one of {', '.join(PRESETS)}")
    for name, hi, unit in (("grasp_offset_mm", 10.0, " mm"), ("stick_mass_fraction", 0.3, ""),
                           ("stick_length_mm", 3.0, " mm"), ("camera_shift_mm", 50.0, " mm"),
                           ("camera_turn_deg", 5.0, " deg"), ("extra_noise_std", 0.1, "")):
        _in_range(disturbance_values(d)[name], 0.0, hi, f"disturbances.{name}", unit)

    c = s.camera
    _check_vector(c.pose.translation, 3, "camera.pose.translation")
    _check_vector(c.pose.rpy_deg, 3, "camera.pose.rpy_deg")
    _in_range(c.width, 16, MAX_CAMERA_SIDE_PX, "camera.width", " px")
    _in_range(c.height, 16, MAX_CAMERA_SIDE_PX, "camera.height", " px")
    _require(c.width * c.height <= MAX_CAMERA_PIXELS,
             f"scenario fields 'camera.width' x 'camera.height' = {c.width} x {c.height} px: at "
             f"most {MAX_CAMERA_PIXELS} px (1920 x 1080), where a build's frames stay "
             "practical on a 2-core machine")
    _in_range(c.horizontal_fov_rad, 0.05, 2.8, "camera.horizontal_fov_rad", " rad")
    _in_range(c.near, 1e-3, 1.0, "camera.near", " m")
    _in_range(c.far, c.near + 1e-3, 100.0, "camera.far", " m")
    _in_range(c.rate_hz, 0.1, 1000.0, "camera.rate_hz", " Hz")
    _check_vector(c.lens.distortion, 5, "camera.lens.distortion")
    for i, (v, bound) in enumerate(zip(c.lens.distortion, (0.5, 0.5, 0.02, 0.02, 0.5))):
        _in_range(v, -bound, bound, f"camera.lens.distortion[{i}]")
    _check_vector(c.lens.tilt_deg, 2, "camera.lens.tilt_deg")
    for i, v in enumerate(c.lens.tilt_deg):
        _in_range(v, -10.0, 10.0, f"camera.lens.tilt_deg[{i}]", " deg")
    _in_range(c.lens.noise_std, 0.0, 0.1, "camera.lens.noise_std")
    _require(c.pose.translation[2] > lab.STICK_HEIGHT * 2,
             f"scenario field 'camera.pose.translation' puts the camera at z = "
             f"{c.pose.translation[2]:g} m: it must be above the table and what lies on it "
             f"(z > {lab.STICK_HEIGHT * 2:g} m)")
    _require(camera_table_fraction(c) > 0.0,
             "scenario field 'camera.pose': the camera sees nothing of the table (no image ray "
             "hits the table top within camera.far)")

    p = s.physics
    _in_range(p.plant.time_step, 1e-4, 0.01, "physics.plant.time_step", " s")
    _require(p.contact in CONTACT_SETTINGS,
             f"scenario field 'physics.contact' = {p.contact!r}; allowed: "
             + ", ".join(CONTACT_SETTINGS))
    _require(p.plant.discrete_contact_approximation in DISCRETE_APPROXIMATIONS,
             f"scenario field 'physics.plant.discrete_contact_approximation' = "
             f"{p.plant.discrete_contact_approximation!r}; allowed: "
             + ", ".join(DISCRETE_APPROXIMATIONS))
    # Drake's own checks of these throw deep in the plant's construction (exit 3): here
    # each is a named field. Ranges: what MultibodyPlant accepts, bounded where a larger
    # value would make no contact physics of this scene (a 1 m penetration, 1 m/s slip).
    _in_range(p.plant.penetration_allowance, 1e-6, 0.1, "physics.plant.penetration_allowance",
              " m")
    _in_range(p.plant.stiction_tolerance, 1e-7, 1.0, "physics.plant.stiction_tolerance", " m/s")
    _in_range(p.plant.sap_near_rigid_threshold, 0.0, 1e3,
              "physics.plant.sap_near_rigid_threshold")
    _require(p.plant.contact_surface_representation in SURFACE_REPRESENTATIONS,
             f"scenario field 'physics.plant.contact_surface_representation' = "
             f"{p.plant.contact_surface_representation!r}; allowed: "
             + ", ".join(SURFACE_REPRESENTATIONS))
    _in_range(s.random_seed, 0, 2**32 - 1, "random_seed")

    u = s.suction
    _in_range(u.capture_distance, 0.0005, 0.05, "suction.capture_distance", " m")
    _in_range(u.stiffness, 10.0, 1e5, "suction.stiffness", " N/m")
    _in_range(u.damping_ratio, 0.05, 5.0, "suction.damping_ratio")
    _in_range(u.max_force, 0.05, 1000.0, "suction.max_force", " N")
    _in_range(u.release_time, 0.0, 0.25, "suction.release_time", " s")  # < the 0.3 s dwell
    # The hold spring is applied explicitly once per step: keep it well inside the stable
    # range (omega * dt < 2 and 2 zeta omega dt < 2) for the lightest body it holds.
    omega = math.sqrt(u.stiffness / lab.STICK_MASS)
    limit = 1.6 / (omega * max(1.0, 2.0 * u.damping_ratio))
    _require(p.time_step <= limit,
             f"scenario fields 'suction.stiffness' = {u.stiffness:g} N/m and "
             f"'physics.plant.time_step' "
             f"= {p.time_step:g} s: the suction hold is unstable at this step; with this "
             f"stiffness and damping ratio the time step must be <= {limit:.4f} s")

    _require(MIN_MARKERS <= len(s.markers) <= 50,
             f"scenario field 'markers' has {len(s.markers)} markers; the calibration needs "
             f"{MIN_MARKERS} to 50 (it fits the camera pose on them)")
    for i, m in enumerate(s.markers):
        _check_vector(m, 2, f"markers[{i}]")
        _require(inside_box(marker_corners(m), lab.TABLE_BOUNDS)
                 and not overlaps_box(marker_corners(m), lab.BASE_PLATE_BOUNDS),
                 f"scenario field 'markers[{i}]' = {list(m)} must be on the table, off the "
                 f"base plate")
        for j, other in enumerate(s.markers[:i]):
            _require(max(abs(m[0] - other[0]), abs(m[1] - other[1])) >= lab.BLOCK,
                     f"scenario field 'markers[{i}]' = {list(m)} overlaps markers[{j}] = "
                     f"{list(other)}: markers are {lab.BLOCK * 1000:.0f} mm cubes, each must "
                     "stand on its own")
        px, py = camera_pixel(c, (m[0], m[1], lab.BLOCK))
        _require(MARKER_EDGE_PX <= px <= c.width - MARKER_EDGE_PX and
                 MARKER_EDGE_PX <= py <= c.height - MARKER_EDGE_PX,
                 f"scenario field 'markers[{i}]' = {list(m)} is out of the camera's view "
                 f"(its top at pixel ({px:.0f}, {py:.0f}) of {c.width} x {c.height}); the "
                 "calibration must see every marker")

    if isinstance(s.sticks, Explicit):
        _require(len(s.sticks.poses) <= MAX_STICKS,
                 f"scenario field 'sticks.poses' has {len(s.sticks.poses)} sticks; at most "
                 f"{MAX_STICKS} fit the table")
        for i, pose in enumerate(s.sticks.poses):
            for name in ("x", "y", "yaw_deg"):
                _require(math.isfinite(getattr(pose, name)),
                         f"scenario field 'sticks.poses[{i}].{name}' must be finite")
        check_sticks_on_table(s.sticks.poses, "sticks.poses", markers=s.markers)
    else:
        rnd = s.sticks
        _in_range(rnd.count, 0, MAX_STICKS, "sticks.count")
        _in_range(rnd.min_gap, 0.0, 0.2, "sticks.min_gap", " m")
        _check_vector(rnd.region, 4, "sticks.region")
        x0, x1, y0, y1 = rnd.region
        _require(x0 < x1 and y0 < y1, "scenario field 'sticks.region' must be "
                 "[x_min, x_max, y_min, y_max] with min < max")
        _require(inside_box(np.array([[x0, y0], [x1, y1]]), lab.TABLE_BOUNDS),
                 f"scenario field 'sticks.region' must lie on the table {list(lab.TABLE_BOUNDS)}")
        for i, box in enumerate(rnd.keep_out):
            _check_vector(box, 4, f"sticks.keep_out[{i}]")
