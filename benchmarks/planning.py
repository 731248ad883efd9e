"""Planning speed: the diagonal slide-in over randomized starts, and the top-down primitive.

    python benchmarks/planning.py [--trials N]

The slide-in of the default build's penultimate stick is solved from N randomized starting
poses (the diagonal's angle 35-55 deg and length 25-35 mm, the grasp up to 3 mm off the
stick centre, which the cup's target corrects for); printed: success rate, median and p95
solve time, and the smallest clearance on the dense check (before the final contact
approach) against the bound. Targets: 100 % success, median solve <= 0.2 s, clearance
never below the bound. Then the time to plan one top-down rotate-and-move, as a ratio
against one closed-form IK call in this process.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_bridge import lab
from drake_bridge.design.bridge import lab_design
from drake_bridge.kinematics import top_down_pose
from drake_bridge.layout import stick_poses
from drake_bridge.motion.build_plan import plan_build
from drake_bridge.motion.planning_world import PlanningWorld
from drake_bridge.motion.primitives import (
    HOVER,
    MotionLimits,
    PlanningError,
    cartesian_segment,
    rotate_and_move,
)
from drake_bridge.motion.rotation import plan_rotation
from drake_bridge.motion.slide_in import (
    SlideInConfig,
    _diagonal_poses,
    solve_slide_in_with_restarts,
)
from drake_bridge.robot import home_q, robot_kinematics
from drake_bridge.scenario import load_scenario
from drake_bridge.station import make_planning_plant


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    scenario = load_scenario()
    design = lab_design()
    kin = robot_kinematics(scenario)
    plan = plan_build(scenario, design, slide_in=False)
    index = len(design.placements) - 2
    stick = stick_poses(scenario)[plan.assignments[index].stick]
    x, y, z, yaw = design.world_targets()[index]
    top_z = z + lab.STICK_HEIGHT / 2
    split = plan_rotation(kin, (stick.x, stick.y, lab.STICK_HEIGHT), (x, y, top_z),
                          stick.yaw_deg, math.degrees(yaw))
    outward = 1.0 if y >= design.centre_xy[1] else -1.0
    rng = np.random.default_rng(args.seed)
    world = PlanningWorld(scenario, index)
    times, clearances, failures = [], [], 0
    limits = MotionLimits()
    for _ in range(args.trials):
        cfg = SlideInConfig(angle_deg=rng.uniform(35, 55), distance=rng.uniform(0.025, 0.035))
        offset = rng.uniform(-0.003, 0.003, 2)
        X_pick = top_down_pose(stick.x + offset[0], stick.y + offset[1],
                               lab.STICK_HEIGHT + HOVER, math.radians(split.pick_yaw_deg))
        X_WS = RigidTransform(RotationMatrix.MakeZRotation(math.radians(stick.yaw_deg)),
                              [stick.x, stick.y, lab.STICK_HEIGHT / 2]).GetAsMatrix4()
        X_TS = np.linalg.inv(X_pick) @ X_WS
        world.set(design.world_targets()[:index], RigidTransform(X_TS))
        # The planner knows the grasp: the cup goes where it puts the *stick* on its target.
        X_WS_target = RigidTransform(RotationMatrix.MakeZRotation(
            math.radians(split.target_yaw_deg)), [x, y, z]).GetAsMatrix4()
        tip_xy = (X_WS_target @ np.linalg.inv(X_TS))[:2, 3]
        start, end = _diagonal_poses(tuple(tip_xy), top_z, outward, split.place_yaw_deg, cfg)
        X_start = top_down_pose(*start, math.radians(split.place_yaw_deg))
        X_end = top_down_pose(*end, math.radians(split.place_yaw_deg))
        q_start = kin.ik(X_start, home_q(scenario))[0]
        begin = time.perf_counter()
        try:
            diagonal = cartesian_segment(kin, X_start, X_end, q_start)
            _, clearance, _ = solve_slide_in_with_restarts(
                world, q_start, diagonal[-1], start, end, split.place_yaw_deg, limits, cfg,
                diagonal)
            times.append(time.perf_counter() - begin)
            clearances.append(clearance)
        except PlanningError as e:
            failures += 1
            print(f"  failed (angle {cfg.angle_deg:.0f} deg, length {cfg.distance * 1000:.0f} mm,"
                  f" grasp offset {np.round(offset * 1000, 1)} mm): {e}")
    n = args.trials
    print(f"slide-in: {n - failures}/{n} solved ({(n - failures) / n:.0%}; target 100 %)")
    if times:
        print(f"  solve time median {np.median(times):.3f} s, p95 {np.percentile(times, 95):.3f} s "
              f"(target median <= 0.2 s)")
        print(f"  dense-check clearance: min {min(clearances) * 1000:.2f} mm "
              f"(bound {SlideInConfig().clearance * 1000:.1f} mm)")

    _, plant, _, _ = make_planning_plant(scenario)
    X = top_down_pose(stick.x, stick.y, 0.03, 0.0)
    begin = time.perf_counter()
    for _ in range(200):
        kin.ik(X)
    t_ik = (time.perf_counter() - begin) / 200
    primitive = []
    for _ in range(5):
        begin = time.perf_counter()
        rotate_and_move(kin, plant, home_q(scenario), (stick.x, stick.y), lab.STICK_HEIGHT,
                        (x, y), top_z, split)
        primitive.append(time.perf_counter() - begin)
    t_move = float(np.median(primitive))
    print(f"top-down rotate-and-move: {t_move * 1000:.0f} ms to plan "
          f"({t_move / t_ik:,.0f}x one closed-form IK call of {t_ik * 1e6:.0f} us)")


if __name__ == "__main__":
    main()
