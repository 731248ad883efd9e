"""The diagonal slide-in of the penultimate stick (default scenario, lab design)."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from drake_bridge.design.bridge import lab_design
from drake_bridge.layout import stick_poses
from drake_bridge.motion.build_plan import plan_build
from drake_bridge.motion.planning_world import PlanningWorld
from drake_bridge.motion.slide_in import SlideInConfig
from drake_bridge.robot import robot_kinematics


@pytest.fixture(scope="module")
def plan(default_scenario):
    return plan_build(default_scenario, lab_design())


@pytest.fixture(scope="module")
def slide(plan, default_scenario):
    move = plan.moves[9]
    assert move.kind == "slide_in"
    kin = robot_kinematics(default_scenario)
    at = {w.label: w for w in move.waypoints}
    X_pick = at["pick"].X_WT
    stick = stick_poses(default_scenario)[plan.assignments[9].stick]
    X_WS = RigidTransform(RotationMatrix.MakeZRotation(math.radians(stick.yaw_deg)),
                          [stick.x, stick.y, 0.0125])
    X_TS = RigidTransform(np.linalg.inv(X_pick) @ X_WS.GetAsMatrix4())
    world = PlanningWorld(default_scenario, 9)
    world.set(lab_design().world_targets()[:9], X_TS)
    return move, kin, at, world, X_TS


def test_penultimate_stick_slides_in_and_the_plan_says_so(plan):
    assert [m.kind for m in plan.moves].count("slide_in") == 1
    assert any(e.startswith("placement 10: a top-down descent passes 1.0 mm")
               and "slide-in solved" in e for e in plan.events)


def test_clearance_on_a_dense_check_until_the_final_contact_approach(slide):
    move, kin, at, world, _ = slide
    cfg = SlideInConfig()
    t0, t1 = at["diagonal_start"].time, at["place"].time
    contact_from = cfg.contact_fraction()
    start, end = at["diagonal_start"].X_WT[:3, 3], at["place"].X_WT[:3, 3]
    for t in np.linspace(t0, t1, 300):
        q = move.trajectory.value(t).ravel()
        p = kin.fk(q)[:3, 3]
        # Along the diagonal, inside its corridor (2 mm, checked at every sample).
        along = np.dot(p - start, end - start) / np.dot(end - start, end - start)
        off_line = np.linalg.norm(p - (start + along * (end - start)))
        assert off_line < cfg.corridor + 0.0005
        if along < contact_from - 0.02:
            assert world.min_distance(q) >= cfg.clearance - 1e-4


def test_held_stick_reaches_its_place_touching_the_neighbour_without_penetrating(slide):
    move, kin, at, world, X_TS = slide
    plant, scene_graph = world.plant, world.scene_graph
    q = at["place"].q
    world.min_distance(q)   # the arm at q
    pc = world.plant_context()
    X_WT = plant.CalcRelativeTransform(pc, plant.world_frame(), plant.GetFrameByName("cup_tip"))
    held = X_WT @ X_TS      # the held stick's geometry sits at X_TS under the cup tip
    x, y, z, yaw = lab_design().world_targets()[9]
    assert np.linalg.norm(held.translation() - [x, y, z]) < 0.0011  # 1 mm below the lip
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(world.context))
    held_ids = set(plant.GetCollisionGeometriesForBody(
        plant.GetBodyByName("stick", plant.GetModelInstanceByName("held::stick"))))
    neighbour_ids = set(plant.GetCollisionGeometriesForBody(
        plant.GetBodyByName("stick", plant.GetModelInstanceByName("built_8::stick"))))
    gaps = [p.distance for p in query.ComputeSignedDistancePairwiseClosestPoints(0.01)
            if {p.id_A, p.id_B} & held_ids and {p.id_A, p.id_B} & neighbour_ids]
    assert gaps, "the held stick ends next to the other tower's level-5 stick"
    assert min(gaps) > -1e-4            # no penetration
    assert min(gaps) < 0.0015           # touching (the lab's offsets leave 1 mm)


def test_failed_slide_in_falls_back_to_top_down_and_says_so(default_scenario):
    impossible = SlideInConfig(distance=0.6)  # a diagonal starting out of the arm's reach
    plan = plan_build(default_scenario, lab_design(), slide_in_config=impossible)
    assert plan.moves[9].kind == "top_down"
    assert any("slide-in not planned" in e and "top-down instead" in e for e in plan.events)


def test_collision_prone_placements_are_found_by_geometry(default_scenario):
    from drake_bridge.design.bridge import harmonic_design
    from drake_bridge.design.optimizer import greedy_design
    from drake_bridge.motion.rotation import plan_rotation
    from drake_bridge.motion.slide_in import top_down_clearance

    kin = robot_kinematics(default_scenario)
    stick = stick_poses(default_scenario)[2]

    def clearance(design, index):
        x, y, z, yaw = design.world_targets()[index]
        split = plan_rotation(kin, (stick.x, stick.y, 0.025), (x, y, z + 0.0125),
                              stick.yaw_deg, math.degrees(yaw))
        return top_down_clearance(PlanningWorld(default_scenario, index), kin, stick, split,
                                  design, index)

    # The report's penultimate stick passes 1 mm (lab offsets) or 0 mm (harmonic) from the
    # other tower's level-5 stick on a straight way down: it must slide in.
    assert clearance(lab_design(), 9) == pytest.approx(0.001, abs=2e-4)
    assert clearance(harmonic_design(), 9) < 2e-4
    # The first level-5 stick, and the top stick over separated level-5 sticks, have room.
    assert clearance(lab_design(), 8) > 0.003
    assert clearance(greedy_design(11, "separated", 2.2), 10) > 0.003


def test_the_slide_in_comes_from_the_side_its_neighbours_leave_open():
    from drake_bridge.design.bridge import BridgeDesign, Placement
    from drake_bridge.motion.slide_in import slide_in_side

    # The report's penultimate stick: its neighbour is the other tower's, at the centre.
    lab = lab_design()
    assert lab.placements[9].y_mm < 0 and slide_in_side(lab, 9) == -1.0
    assert slide_in_side(lab, 8) == 1.0
    # A counterweight placed first on the outer side: the tower stick slides in from the
    # centre's side, against it.
    weighted = BridgeDesign("weighted", [Placement(1, 100.0), Placement(1, 25.0)])
    assert slide_in_side(weighted, 1) == -1.0
    # Between two sticks, from the wider gap; a stick lower down does not count.
    between = BridgeDesign("between", [Placement(1, 0.0), Placement(2, 120.0),
                                       Placement(2, -90.0), Placement(2, 10.0)])
    assert slide_in_side(between, 3) == 1.0       # 35 mm to +y, 25 mm to -y


def test_a_stick_placed_against_an_outer_counterweight_slides_in_from_the_centre(
        default_scenario):
    # Level 1 of a +y tower with its counterweight placed first: the tower stick touches it
    # end to end on the centre's side, so the diagonal comes from -y (away from the
    # counterweight), not from the side away from the bridge centre.
    from drake_bridge.design.bridge import BridgeDesign, Placement

    design = BridgeDesign("weighted", [Placement(1, 110.0), Placement(1, 35.0)])
    plan = plan_build(default_scenario, design)
    move = plan.moves[1]
    assert move.kind == "slide_in", plan.events
    at = {w.label: w for w in move.waypoints}
    start, end = at["diagonal_start"].X_WT[:3, 3], at["place"].X_WT[:3, 3]
    assert start[1] < end[1] - 0.015 and start[2] > end[2] + 0.015
