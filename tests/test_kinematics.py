import math

import numpy as np
import pytest

from drake_bridge.errors import InputError
from drake_bridge.kinematics import (
    D4,
    D5,
    LAB_L,
    JointLimits,
    UR3Kinematics,
    lab_ik,
    top_down_pose,
)
from drake_bridge.robot import robot_kinematics
from drake_bridge.station import make_planning_plant

WIDE = JointLimits(lower=(-2 * math.pi,) * 6, upper=(2 * math.pi,) * 6)


def rotation_angle(R_a, R_b) -> float:
    """Angle (rad) between two rotations; ||R - I||_F / sqrt(2) keeps small angles exact."""
    return 2 * math.asin(min(1.0, np.linalg.norm(R_a.T @ R_b - np.eye(3)) / (2 * math.sqrt(2))))


def test_closed_form_fk_matches_plant_fk(default_scenario):
    _, plant, _, models = make_planning_plant(default_scenario)
    context = plant.CreateDefaultContext()
    tip = plant.GetFrameByName("cup_tip", models.cup)
    kin = robot_kinematics(default_scenario)
    rng = np.random.default_rng(1)
    Q = rng.uniform(-math.pi, math.pi, size=(1000, 6))
    X_batch = kin.fk_batch(Q)
    for q, X_closed in zip(Q, X_batch):
        plant.SetPositions(context, models.arm, q)
        X_plant = plant.CalcRelativeTransform(context, plant.world_frame(), tip).GetAsMatrix4()
        assert np.abs(X_plant[:3, 3] - X_closed[:3, 3]).max() < 1e-9
        assert np.abs(X_plant[:3, :3] - X_closed[:3, :3]).max() < 1e-9


def random_top_down_poses(n: int, rng) -> np.ndarray:
    xs = rng.uniform(-0.1, 0.5, n)
    ys = rng.uniform(-0.35, 0.65, n)
    zs = rng.uniform(0.0, 0.25, n)
    yaws = rng.uniform(-math.pi, math.pi, n)
    return np.array([top_down_pose(*v) for v in zip(xs, ys, zs, yaws)])


def test_ik_round_trip_on_reachable_top_down_poses(default_scenario):
    kin = robot_kinematics(default_scenario)
    rng = np.random.default_rng(2)
    X = random_top_down_poses(4000, rng)
    _, valid = kin.ik_batch(X)
    reachable = X[valid.any(axis=1)][:1000]
    assert len(reachable) == 1000
    for X_WT in reachable:
        solutions = kin.ik(X_WT)
        assert solutions
        for q in solutions:
            X = kin.fk(q)
            assert np.linalg.norm(X[:3, 3] - X_WT[:3, 3]) < 1e-9
            assert rotation_angle(X[:3, :3], X_WT[:3, :3]) < 1e-9
            assert default_scenario.robot.joint6_window_deg[0] - 1e-9 <= math.degrees(q[5]) \
                <= default_scenario.robot.joint6_window_deg[1] + 1e-9


def test_ik_returns_all_eight_branches_of_a_random_configuration():
    kin = UR3Kinematics(limits=WIDE)
    rng = np.random.default_rng(3)
    eight = 0
    for _ in range(300):
        q = rng.uniform(-math.pi, math.pi, 6)
        solutions = kin.ik(kin.fk(q), q_ref=q)
        assert np.allclose(solutions[0], q, atol=1e-9)  # nearest the reference first
        distances = [np.linalg.norm(s - q) for s in solutions]
        assert distances == sorted(distances)
        eight += len(solutions) == 8
    assert eight > 150  # most generic poses have all eight branches


def test_ik_returns_nothing_for_unreachable_poses(default_scenario):
    kin = robot_kinematics(default_scenario)
    assert kin.top_down_ik(0.9, 0.1, 0.02, 0.0) == []       # beyond reach
    assert kin.top_down_ik(0.2, 0.1, 0.9, 0.0) == []        # too high
    assert kin.top_down_ik(-0.15, 0.15, -0.3, 0.0) == []    # below the base
    Q, valid = kin.ik_batch(np.array([top_down_pose(0.9, 0.1, 0.02, 0.0)]))
    assert not valid.any() and np.isnan(Q).all()


def test_joint6_window_filters_solutions():
    narrow = JointLimits(lower=(-2 * math.pi,) * 5 + (math.radians(-10),),
                         upper=(2 * math.pi,) * 5 + (math.radians(10),))
    wide, tight = UR3Kinematics(limits=WIDE), UR3Kinematics(limits=narrow)
    X = top_down_pose(0.25, 0.1, 0.05, math.radians(30))
    all_q6 = {round(math.degrees(q[5]) % 360, 6) for q in wide.ik(X)}
    kept = tight.ik(X)
    assert all(-10 <= math.degrees(q[5]) <= 10 for q in kept)
    assert len(kept) < len(all_q6) * 2


def test_batch_and_single_ik_agree(default_scenario):
    kin = robot_kinematics(default_scenario)
    rng = np.random.default_rng(4)
    X = random_top_down_poses(300, rng)
    q_ref = np.radians(default_scenario.robot.home_q_deg)
    Q, valid = kin.ik_batch(X, q_ref)
    for i, X_WT in enumerate(X):
        single = kin.ik(X_WT, q_ref)
        assert len(single) == valid[i].sum()
        for a, b in zip(single, Q[i][valid[i]]):
            # Equal up to whole turns (a tie at exactly pi from the reference may round
            # either way).
            assert np.allclose((a - b + math.pi) % (2 * math.pi) - math.pi, 0, atol=1e-9)


def test_top_down_pose_points_the_cup_down_with_yaw():
    X = top_down_pose(0.1, 0.2, 0.3, math.radians(30))
    assert np.allclose(X[:3, 2], [0, 0, -1])
    assert math.isclose(math.degrees(math.atan2(X[1, 0], X[0, 0])), 30)
    assert np.allclose(X[:3, 3], [0.1, 0.2, 0.3])


def lab_workspace():
    for x in np.linspace(0.05, 0.40, 8):
        for y in np.linspace(-0.20, 0.48, 8):
            for z in (0.0125, 0.025, 0.075, 0.15):
                for yaw in (-45.0, 0.0, 45.0, 90.0, 135.0):
                    yield x, y, z, yaw


def test_lab_ik_is_close_to_the_exact_model_over_the_lab_workspace(default_scenario):
    """The lab's rounded lengths put its IK a few millimetres off the exact model.

    L2 - L4 + L6 = 110 mm against d4 = 112.35 mm (shoulder-to-wrist lateral offset) and
    L7 = 83 mm against d5 = 85.35 mm are two perpendicular 2.35 mm errors (3.3 mm together,
    everywhere); the rounding of L1, L3, L5 and L8 (0.8 mm in all) adds up to that where the
    arm folds. The bound below is that sum; no faithful copy of the lab's IK does better.
    """
    kin = robot_kinematics(default_scenario)
    L1, L2, L3, L4, L5, L6, L7, L8, *_ = LAB_L
    lateral_and_radial = math.hypot(D4 - (L2 - L4 + L6), D5 - L7)
    rest = abs(L1 - 0.1519) + abs(L3 - 0.24365) + abs(L5 - 0.21325) + abs(L8 - 0.0819)
    bound = lateral_and_radial + rest
    errors = []
    for x, y, z, yaw in lab_workspace():
        try:
            q = lab_ik(x, y, z, yaw)
        except InputError:
            continue
        X = kin.fk(q)
        errors.append(np.linalg.norm(X[:3, 3] - [x, y, z]))
        # The lab's IK points the cup straight down with the requested yaw.
        assert X[2, 2] == pytest.approx(-1.0, abs=1e-9)
        assert math.degrees(math.atan2(X[1, 0], X[0, 0])) == pytest.approx(
            (yaw + 180) % 360 - 180, abs=0.5)
    assert len(errors) > 800
    assert max(errors) <= bound
    assert np.median(errors) <= lateral_and_radial + 0.0002
    assert bound < 0.0042


def test_lab_ik_rejects_out_of_reach_poses():
    with pytest.raises(InputError, match="reach"):
        lab_ik(0.9, 0.15, 0.02, 0.0)
