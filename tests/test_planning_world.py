"""The planning world made once per build: moving the held and built sticks' geometry in its
context gives the distances a world built with them welded in place gives."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from drake_bridge.design.bridge import lab_design
from drake_bridge.errors import InternalError
from drake_bridge.kinematics import top_down_pose
from drake_bridge.motion.planning_world import PlanningWorld
from drake_bridge.paths import model_file
from drake_bridge.robot import home_q, robot_kinematics
from drake_bridge.station.stick_model import with_box_size
from drake_bridge.station.world import add_lab


def welded_world(scenario, built, X_TS):
    """The reference: a plant parsed with the held stick welded at X_TS and the built
    sticks welded where they are (what the planner rebuilt per candidate before), each
    stick's collision box the size of its blocks, as the planner clears it."""
    text = open(model_file("stick.sdf")).read()
    text = with_box_size(text, (0.075, 0.025, 0.025))
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    add_lab(plant, scenario, with_sticks=False, with_servo=False)
    (held,) = Parser(plant, "held").AddModelsFromString(text, "sdf")
    plant.WeldFrames(plant.GetFrameByName("cup_tip"), plant.GetFrameByName("stick", held), X_TS)
    for k, (x, y, z, yaw) in enumerate(built):
        (inst,) = Parser(plant, f"built_{k}").AddModelsFromString(text, "sdf")
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("stick", inst),
                         RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y, z]))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()

    def distance(q):
        plant.SetPositions(plant.GetMyMutableContextFromRoot(context), q)
        query = scene_graph.get_query_output_port().Eval(
            scene_graph.GetMyContextFromRoot(context))
        pairs = query.ComputeSignedDistancePairwiseClosestPoints(0.05)
        return min((p.distance for p in pairs), default=0.05)
    return distance


def arm_over(kin, scenario, target, heights, offsets=(-0.003, 0.0, 0.003)):
    x, y, z, yaw = target
    return [kin.ik(top_down_pose(x + dx, y, z + 0.0135 + dz, yaw), home_q(scenario))[0]
            for dz in heights for dx in offsets]


@pytest.mark.parametrize("index, grasp_yaw", [(9, 0.3), (4, -1.2)])
def test_moved_geometry_gives_the_welded_worlds_distances(default_scenario, index, grasp_yaw):
    targets = lab_design().world_targets()
    kin = robot_kinematics(default_scenario)
    # The stick centred 13.5 mm below the cup tip (the tip frame's z points down).
    X_TS = RigidTransform(RotationMatrix.MakeZRotation(grasp_yaw), [0.0, 0.0, 0.0135])
    world = PlanningWorld(default_scenario, 11)
    world.set(targets[:7], RigidTransform())       # another stage first: it is undone
    world.set(targets[:index], X_TS)
    reference = welded_world(default_scenario, targets[:index], X_TS)
    qs = arm_over(kin, default_scenario, targets[index], np.linspace(-0.012, 0.06, 10))
    got = [world.min_distance(q) for q in qs]
    want = [reference(q) for q in qs]
    assert np.allclose(got, want, atol=1e-12)
    assert min(want) < 0.0   # the check reaches contact: the held stick meets a built one


def test_collision_filters_survive_the_moves(default_scenario):
    world = PlanningWorld(default_scenario, 3)
    inspector = world.scene_graph.model_inspector()
    before = len(inspector.GetCollisionCandidates())
    world.set(lab_design().world_targets()[:3], RigidTransform([0, 0, 0.0135]))
    query = world.scene_graph.get_query_output_port().Eval(
        world.scene_graph.GetMyContextFromRoot(world.context))
    assert len(query.inspector().GetCollisionCandidates()) == before


def test_more_built_sticks_than_slots_is_an_error(default_scenario):
    world = PlanningWorld(default_scenario, 2)
    with pytest.raises(InternalError, match="3 built sticks, but the world has 2 slots"):
        world.set(lab_design().world_targets()[:3], RigidTransform())
    assert math.isfinite(world.min_distance(home_q(default_scenario)))


def test_the_arm_is_measured_against_the_built_sticks(default_scenario):
    """The cup at the lab's regrasp spot (0.19, 0.18) m beside the -y tower: turned to 180
    deg, the wrist (53.5 mm off the cup's axis, toward +x) runs into the tower's level-4
    stick; turned to 0 deg it keeps clear; with nothing built nothing is near."""
    from drake_bridge import lab
    from drake_bridge.motion.planning_world import PARKED, QUERY_DISTANCE
    from drake_bridge.motion.primitives import HOVER, tip_pose

    kin = robot_kinematics(default_scenario)
    world = PlanningWorld(default_scenario, 11)
    targets = lab_design().world_targets()

    def at_spot(yaw_deg):
        X = tip_pose(0.19, 0.18, lab.STICK_HEIGHT + HOVER, yaw_deg)
        return kin.ik(X, home_q(default_scenario))[0]

    world.set(targets[:8], PARKED)
    arm, cup = world.arm_to_built(at_spot(180.0))
    assert arm.distance < -0.01 and arm.part == "wrist_3_link" and arm.slot == 7
    assert cup.distance > 0.005
    arm, cup = world.arm_to_built(at_spot(0.0))
    assert arm.distance > 0.04 and cup.distance > 0.04
    world.set([], PARKED)
    arm, cup = world.arm_to_built(at_spot(180.0))
    assert arm.distance == cup.distance == QUERY_DISTANCE and arm.slot == cup.slot == -1
