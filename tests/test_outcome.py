"""The measured outcome, on stick poses with known answers."""

import math

import pytest
from pydrake.math import RigidTransform, RotationMatrix

from drake_bridge.design import get_design
from drake_bridge.task.outcome import Settling, measure_outcome


def poses_at_design(design, dy_mm=0.0):
    return [RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y + dy_mm / 1000, z])
            for x, y, z, yaw in design.world_targets()]


def still(n):
    return Settling(10.0, tuple((0.0, 0.0, 0.0) for _ in range(n)), tuple(0.0 for _ in range(n)), 13.0)


def test_a_bridge_at_its_design_stands_with_its_levels_and_span():
    design = get_design("lab")
    poses = poses_at_design(design)
    o = measure_outcome(design, poses, still(len(poses)))
    assert o.stands and o.levels == 6 and o.sticks_placed == 11
    assert o.span_mm == pytest.approx(design.span_mm(), abs=1e-6)    # 241 mm for the lab's
    assert max(p.error_mm for p in o.placements) < 1e-6
    assert o.achieved_margin_mm == pytest.approx(o.predicted_margin_mm, abs=0.05)
    assert o.settle_window_s == pytest.approx(3.0)


def test_a_stick_that_moved_in_the_window_means_it_does_not_stand():
    design = get_design("lab")
    poses = poses_at_design(design)
    moved = still(len(poses))
    moved = Settling(moved.start_time, moved.reference,
                     tuple(0.0025 if k == 10 else 0.0 for k in range(len(poses))), 13.0)
    o = measure_outcome(design, poses, moved)
    assert not o.stands and o.max_move_mm == pytest.approx(2.5) and o.levels == 0


def test_a_fallen_top_stick_on_the_table_is_found():
    design = get_design("lab")
    poses = poses_at_design(design)
    x, y, _, _ = design.world_targets()[-1]
    poses[-1] = RigidTransform(RotationMatrix.MakeZRotation(0.3), [x, y, 0.0125])  # on the table
    o = measure_outcome(design, poses, still(len(poses)))
    assert not o.stands and o.fallen == [10]
    assert o.sticks_placed == 10 and o.placements[-1].achieved is None


def test_errors_are_measured_against_the_design():
    design = get_design("lab")
    o = measure_outcome(design, poses_at_design(design, dy_mm=1.5), still(11))
    assert all(p.error_mm == pytest.approx(1.5) for p in o.placements)
    assert not math.isnan(o.achieved_margin_mm)


def test_a_stick_is_matched_to_and_measured_from_the_target_it_was_placed_for():
    # The receding horizon moved placement 3 (level 2) 15 mm from its design offset and
    # every stick landed 6 mm along the axis from its target (the lab's pipeline, regrasping:
    # measured). Against the design that stick is 21 mm off, past the match; against its
    # committed target, 6 mm, like the others.
    design = get_design("lab")
    committed = [(x, y + (0.015 if i == 2 else 0.0), z, yaw)
                 for i, (x, y, z, yaw) in enumerate(design.world_targets())]
    poses = [RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y + 0.006, z])
             for x, y, z, yaw in committed]
    assert measure_outcome(design, poses, still(11)).placements[2].achieved is None
    o = measure_outcome(design, poses, still(11), targets=committed)
    assert o.sticks_placed == 11 and o.levels == 6
    assert all(p.error_mm == pytest.approx(6.0) for p in o.placements)
    assert o.placements[2].design[1] == pytest.approx(design.world_targets()[2][1])


def test_a_partial_build_does_not_stand_as_a_bridge():
    """Four of eleven sticks placed and still: what was placed stands (two levels), but the
    bridge does not (the report used to say `stands: true, levels: 0` for one stick)."""
    design = get_design("lab")
    poses = poses_at_design(design)[:4]
    o = measure_outcome(design, poses, still(4))
    assert not o.stands and o.placed_stand and o.levels == 2 and o.sticks_placed == 4
    one = measure_outcome(design, poses[:1], still(1))
    assert not one.stands and one.placed_stand and one.levels == 0


def test_a_stick_never_moved_from_where_it_lay_in_the_site_has_not_fallen():
    """A 3-stick bridge whose site (0.1 m around it) holds a stick still lying where it was
    laid out: it is not a fallen stick (the lab pipelines leave such sticks unused); the
    same stick moved there is."""
    from drake_bridge.design.bridge import BridgeDesign, Placement

    design = BridgeDesign("three", [Placement(1, 40), Placement(1, -40), Placement(2, 0)])
    poses = poses_at_design(design)
    spare = RigidTransform(RotationMatrix.MakeZRotation(0.3), [0.19, 0.38, 0.0125])
    start = [RigidTransform([0.1, 0.0, 0.0125])] * 3 + [spare]
    o = measure_outcome(design, poses + [spare], still(4), start_poses=start)
    assert o.stands and o.fallen == []
    moved = [RigidTransform([0.1, 0.0, 0.0125])] * 4
    o = measure_outcome(design, poses + [spare], still(4), start_poses=moved)
    assert not o.stands and o.fallen == [3]


def test_the_span_reaches_the_sticks_true_ends():
    # Sticks cut long or short (the stick_length_mm disturbance): the span is measured to
    # their real ends, not the nominal 75 mm.
    design = get_design("lab")
    poses = poses_at_design(design)
    lengths = [0.075] * len(poses)
    lengths[0], lengths[1] = 0.0762, 0.0741   # the two bottom sticks: +1.2 mm, -0.9 mm
    nominal = measure_outcome(design, poses, still(len(poses))).span_mm
    o = measure_outcome(design, poses, still(len(poses)), lengths=lengths)
    assert o.span_mm == pytest.approx(nominal + (1.2 - 0.9) / 2, abs=1e-6)
