"""Closed-form IK against Drake's InverseKinematics, on the same top-down poses.

    python benchmarks/kinematics.py [--poses N]

Prints time per pose for: Drake's InverseKinematics (position + orientation constraints,
seeded at the home pose, default solver), the closed form on one pose at a time, and the
closed form in batch; the speed-ups are ratios measured in this process.
Targets: single-pose closed form >= 10x faster than InverseKinematics; batch >= 100,000
poses/s.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from drake_bridge import lab
from drake_bridge.kinematics import top_down_pose
from drake_bridge.robot import home_q, robot_kinematics
from drake_bridge.scenario import load_scenario
from drake_bridge.station import make_planning_plant


def reachable_poses(kin, n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        X = np.array([top_down_pose(rng.uniform(0.0, 0.4), rng.uniform(-0.25, 0.55),
                                    rng.uniform(lab.STICK_HEIGHT, 0.15),
                                    rng.uniform(-math.pi, math.pi)) for _ in range(n)])
        out.extend(X[kin.ik_batch(X)[1].any(axis=1)])
    return np.array(out[:n])


def drake_ik_time(scenario, poses, q_seed) -> tuple[float, float]:
    """Median seconds per pose for InverseKinematics, and its success rate."""
    _, plant, _, models = make_planning_plant(scenario)
    tip = plant.GetFrameByName("cup_tip", models.cup)
    times, ok = [], 0
    for X in poses:
        X_WT = RigidTransform(X)
        start = time.perf_counter()
        ik = InverseKinematics(plant)
        ik.AddPositionConstraint(tip, np.zeros(3), plant.world_frame(),
                                 X_WT.translation() - 1e-6, X_WT.translation() + 1e-6)
        ik.AddOrientationConstraint(plant.world_frame(), X_WT.rotation(), tip,
                                    RotationMatrix(), 1e-6)
        ik.get_mutable_prog().SetInitialGuess(ik.q(), q_seed)
        result = Solve(ik.prog())
        times.append(time.perf_counter() - start)
        ok += result.is_success()
    return float(np.median(times)), ok / len(poses)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=300)
    args = parser.parse_args()
    scenario = load_scenario()
    kin = robot_kinematics(scenario)
    poses = reachable_poses(kin, args.poses)
    q_ref = home_q(scenario)

    t_drake, success = drake_ik_time(scenario, poses, q_ref)

    for X in poses[:20]:  # warm up
        kin.ik(X, q_ref)
    single = []
    for X in poses:
        start = time.perf_counter()
        kin.ik(X, q_ref)
        single.append(time.perf_counter() - start)
    t_single = float(np.median(single))

    big = np.concatenate([poses] * max(1, 100_000 // len(poses)))
    kin.ik_batch(big[:1000], q_ref)
    start = time.perf_counter()
    kin.ik_batch(big, q_ref)
    t_batch = (time.perf_counter() - start) / len(big)

    print(f"poses: {len(poses)} reachable top-down poses (batch: {len(big)})")
    print(f"Drake InverseKinematics : {t_drake * 1e6:9.1f} us/pose  (success {success:.0%})")
    print(f"closed form, one pose   : {t_single * 1e6:9.1f} us/pose  "
          f"-> {t_drake / t_single:6.1f}x faster than InverseKinematics (target >= 10x), "
          f"and returns every branch")
    print(f"closed form, batch      : {t_batch * 1e6:9.2f} us/pose  "
          f"-> {1 / t_batch:,.0f} poses/s (target >= 100,000), "
          f"{t_drake / t_batch:,.0f}x InverseKinematics")


if __name__ == "__main__":
    main()
