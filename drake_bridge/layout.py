"""Where the sticks lie on the table: the scenario's explicit poses, or a random layout
sampled with its seed where this robot can pick every stick top-down."""

from __future__ import annotations

import math

import numpy as np

from drake_bridge import lab
from drake_bridge.errors import ScenarioError
from drake_bridge.geometry import (
    MARKER_CLEARANCE,
    footprint_gap,
    inside_box,
    marker_box,
    overlaps_box,
    stick_corners,
)
from drake_bridge.kinematics import top_down_pose
from drake_bridge.robot import MIN_PICK_RADIUS, base_radius, robot_kinematics
from drake_bridge.scenario import Explicit, Random, Scenario, StickPose, check_sticks_on_table, load_scenario


def stick_poses(scenario: Scenario) -> list[StickPose]:
    """The scenario's stick layout: its explicit poses, or its random layout sampled with
    its seed and checked like explicit ones (ScenarioError naming 'sticks' otherwise)."""
    if isinstance(scenario.sticks, Explicit):
        return list(scenario.sticks.poses)
    poses = sample_random_layout(scenario.sticks, scenario)
    check_sticks_on_table(poses, "sticks (random)", scenario.sticks.min_gap, scenario.markers)
    return poses


def load_scenario_with_layout(path=None) -> Scenario:
    """The scenario of a file (or the default), its stick layout checked: a random layout
    that cannot be sampled is bad input when the scenario is read, before any work starts."""
    scenario = load_scenario(path)
    stick_poses(scenario)
    return scenario


# Rejected candidates in a row after which the region counts as full. Measured on the
# default region: 40 sticks asked, 29 placed, and the 20000 tries took 6-15 s to say so.
STALLED_TRIES = 4000


def sample_random_layout(rnd: Random, s: Scenario, max_tries: int = 20000) -> list[StickPose]:
    """Rejection-sample `count` sticks: inside the region, clear of keep-outs and the base
    plate, `min_gap` apart, and reachable top-down by the arm at some yaw (not too close
    to its base)."""
    kin = robot_kinematics(s)
    rng = np.random.default_rng(s.random_seed)
    x0, x1, y0, y1 = rnd.region
    yaws = np.radians(np.arange(-180.0, 180.0, 30.0))
    poses: list[StickPose] = []
    since_last = 0
    for _ in range(max_tries):
        if len(poses) == rnd.count:
            return poses
        if since_last > STALLED_TRIES:   # the region is full: more tries place no more
            break
        since_last += 1
        cand = StickPose(float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)),
                         float(rng.uniform(-180.0, 180.0)))
        corners = stick_corners(cand.x, cand.y, math.radians(cand.yaw_deg))
        if not inside_box(corners, rnd.region) or overlaps_box(corners, lab.BASE_PLATE_BOUNDS):
            continue
        if any(overlaps_box(corners, box) for box in rnd.keep_out):
            continue
        if any(overlaps_box(corners, marker_box(m, MARKER_CLEARANCE)) for m in s.markers):
            continue
        if any(footprint_gap(p, cand) < rnd.min_gap for p in poses):
            continue
        if base_radius(kin, cand.x, cand.y) < MIN_PICK_RADIUS:
            continue
        X = np.array([top_down_pose(cand.x, cand.y, lab.STICK_HEIGHT, a) for a in yaws])
        if not kin.ik_batch(X)[1].any():
            continue
        poses.append(cand)
        since_last = 0
    raise ScenarioError(f"scenario field 'sticks.count': could not place {rnd.count} sticks "
                        f"{rnd.min_gap * 1000:.0f} mm apart in region {rnd.region} "
                        f"(placed {len(poses)}); enlarge the region or lower the count")
