"""One placement planner for the open loop and the closed loop."""

import re

import numpy as np
import pytest

from drake_bridge import lab
from drake_bridge.design.bridge import lab_design
from drake_bridge.layout import stick_poses
from drake_bridge.motion.build_plan import plan_build
from drake_bridge.motion.placement import (
    CARRY_UP,
    FailureKind,
    NoPlacement,
    PlacementPlanner,
    PlacementRequest,
    PlannedPlacement,
)
from drake_bridge.motion.primitives import MoveKind
from drake_bridge.scenario import StickPose


@pytest.fixture(scope="module")
def planner(default_scenario):
    return PlacementPlanner(default_scenario, 11)


def request(planner, stick, place, design, index=0, t=0.0) -> PlacementRequest:
    return PlacementRequest(stick=stick, pick_xy=(stick.x, stick.y), place_xyz=place,
                            built_design=design, index=index, q=planner.q_home, t=t)


def test_the_open_loop_plan_is_the_placement_planners(default_scenario, planner):
    design = lab_design()
    plan = plan_build(default_scenario, design, planner=planner)
    k = plan.assignments[0].stick
    stick = stick_poses(default_scenario)[k]
    x, y, z, yaw = design.world_targets()[0]
    split = planner.splits((stick.x, stick.y), stick.yaw_deg, (x, y, z + lab.STICK_HEIGHT / 2),
                           np.degrees(yaw))[0]
    found = planner.plan(request(planner, stick, (x, y, z + lab.STICK_HEIGHT / 2), design),
                         [split])
    assert isinstance(found, PlannedPlacement)
    assert not found.failed_first and found.kind == MoveKind.TOP_DOWN
    first = plan.moves[0]
    assert [w.label for w in first.waypoints] == [w.label for w in found.move.waypoints]
    for a, b in zip(first.waypoints, found.move.waypoints):
        assert np.allclose(a.q, b.q) and abs(a.time - b.time) < 1e-9


def test_a_plan_ends_home_high_above_the_table(default_scenario, planner):
    design = lab_design()
    stick = stick_poses(default_scenario)[0]
    x, y, z, yaw = design.world_targets()[0]
    place = (x, y, z + lab.STICK_HEIGHT / 2)
    splits = planner.splits((stick.x, stick.y), stick.yaw_deg, place, np.degrees(yaw))
    found = planner.plan(request(planner, stick, place, design, t=2.0), splits)
    t = found.trajectory
    assert t.start_time() == pytest.approx(2.0)
    assert np.allclose(t.value(t.end_time()).ravel(), planner.q_home)
    # Straight up from above the placed stick to CARRY_UP, then home.
    home = found.home
    tips = np.array([planner.kin.fk(home.value(t).ravel())[:3, 3]
                     for t in np.linspace(home.start_time(), home.end_time(), 300)])
    risen = int(np.argmax(tips[:, 2] >= CARRY_UP - 1e-4))
    assert risen > 0 and tips[risen, 2] >= CARRY_UP - 1e-4
    assert np.abs(tips[:risen, :2] - tips[0, :2]).max() < 0.001


def test_no_split_is_an_answer_with_the_reasons(default_scenario, planner):
    design = lab_design()
    far = StickPose(0.45, 0.30, 0.0)      # beyond the UR3's reach (0.62 m from its base)
    x, y, z, yaw = design.world_targets()[0]
    place = (x, y, z + lab.STICK_HEIGHT / 2)
    assert planner.splits((far.x, far.y), far.yaw_deg, place, np.degrees(yaw)) == []
    assert planner.plan(request(planner, far, place, design), []) == NoPlacement(())


def test_a_split_that_cannot_be_timed_is_named_and_the_next_one_planned(default_scenario,
                                                                        planner, monkeypatch):
    """TOPPRA failing on a split (its ERROR line is kept off the terminal) is a retry: the
    error names the split, and the next split is planned (the closed loop reports both in
    a `split_retried` event)."""
    from planner_helpers import UNTIMED, untime_the_first_split

    design = lab_design()
    stick = stick_poses(default_scenario)[0]
    x, y, z, yaw = design.world_targets()[0]
    place = (x, y, z + lab.STICK_HEIGHT / 2)
    splits = planner.splits((stick.x, stick.y), stick.yaw_deg, place, np.degrees(yaw))
    assert len(splits) >= 2
    untime_the_first_split(monkeypatch)
    found = planner.plan(request(planner, stick, place, design), splits)
    assert isinstance(found, PlannedPlacement) and found.split == splits[1]
    (failure,) = found.failed_first
    assert failure.split == splits[0] and failure.kind == FailureKind.MOVE
    assert failure.message == UNTIMED and failure.move_kind is None
    assert failure.describe() == (f"split turning {splits[0].turn_deg:+.0f} deg (cup "
                                  f"{splits[0].pick_yaw_deg:+.0f} -> "
                                  f"{splits[0].place_yaw_deg:+.0f} deg): " + UNTIMED)


def test_a_split_that_runs_the_arm_into_the_towers_is_refused(default_scenario, planner):
    """A stick at the regrasp spot beside the -y tower, placed at level 5: picked with the
    cup at 180 deg, the wrist would sweep through the tower's level-4 stick (the seed-1
    lab + lab build before this check: the towers came down); that split is refused with
    the part and the stick named, and the next split, cup at 0 deg, keeps the arm
    BUILT_CLEARANCE from every built stick."""
    from drake_bridge.motion.placement import BUILT_CLEARANCE
    from drake_bridge.motion.rotation import RotationSplit

    design = lab_design()
    stick = StickPose(0.19, 0.18, 0.0)
    x, y, z, yaw = design.world_targets()[8]
    place = (x, y, z + lab.STICK_HEIGHT / 2)
    into, clear = RotationSplit(-90.0, 180.0, 270.0, 90.0), RotationSplit(90.0, 0.0, 90.0, 90.0)
    found = planner.plan(request(planner, stick, place, design, index=8), [into, clear])
    assert isinstance(found, PlannedPlacement) and found.split == clear
    (failure,) = found.failed_first
    assert failure.split == into and failure.kind == FailureKind.BUILT_CONTACT
    assert failure.move_kind == MoveKind.TOP_DOWN
    assert "split turning -90 deg (cup +180 -> +270 deg)" in failure.describe()
    assert re.search(r"the arm's \w+ (runs [\d.]+ mm into|comes within [\d.]+ mm of) the "
                     r"built stick at \(0.270, 0.206\) m, level 4, at t = [\d.]+ s \(needs 10 mm\)",
                     failure.message), failure.message
    assert planner.built_contact(found.move, found.trajectory,
                                 design.world_targets()[:8]) == ""
    # The same check on its own, and its clearance: 10 mm.
    assert BUILT_CLEARANCE == pytest.approx(0.010)
