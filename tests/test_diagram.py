"""The station diagram: ports, camera image, the planner's plant, and stacks that stand."""

import copy
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from drake_bridge import lab
from drake_bridge.design.bridge import lab_design
from drake_bridge.layout import stick_poses
from drake_bridge.scenario import Explicit, StickPose
from drake_bridge.station import build_station, make_planning_plant, resting_station
from drake_bridge.station.camera import render_camera_info, true_camera_model
from drake_bridge.station.lens import true_camera_pose
from drake_bridge.station.placement import (
    place_sticks,
    plant_stick_poses,
    stick_positions,
)


def make_context(scenario):
    diagram, station, simulator = resting_station(scenario)
    return diagram, station, simulator, simulator.get_mutable_context()


def test_station_ports(default_scenario):
    diagram, station = build_station(default_scenario)
    inputs = {diagram.get_input_port(i).get_name() for i in range(diagram.num_input_ports())}
    outputs = {diagram.get_output_port(i).get_name() for i in range(diagram.num_output_ports())}
    assert inputs == {"trajectory", "suction_on"}
    assert {"rgb_image", "depth_image", "arm_state", "sealed", "holding", "lost_grips",
            "body_poses", "plant_state"} <= outputs
    assert len(station.models.sticks) == 11
    assert station.plant.time_step() == default_scenario.physics.time_step


def test_the_cameras_render_their_own_scene_following_the_plant(default_scenario):
    """The contact SceneGraph has no render engine (its poses would be updated at every
    contact query); the render scene's model plant is posed from the simulation plant, so a
    stick moved in the simulation is rendered where it was moved."""
    from drake_bridge.station.camera import RENDERER
    from drake_bridge.station.placement import place_sticks

    diagram, station = build_station(default_scenario)
    assert not station.scene_graph.HasRenderer(RENDERER)
    assert station.render_scene_graph.HasRenderer(RENDERER)
    assert station.render_plant.num_positions() == station.plant.num_positions()
    context = diagram.CreateDefaultContext()
    depth = diagram.GetOutputPort("depth_image")
    before = np.array(depth.Eval(context).data, copy=True)
    pc = station.plant.GetMyMutableContextFromRoot(context)
    place_sticks(station.plant, pc, station.models, [(0.27, 0.26, 0.2, 0.0)])  # raised 0.2 m
    after = np.array(depth.Eval(context).data, copy=True)
    finite = np.isfinite(before) & np.isfinite(after)
    closer = (before - after)[finite]
    assert (closer > 0.15).sum() > 100    # the raised stick: seen 0.19 m nearer the camera


def project(scenario, p_W):
    """Pixel (u, v) of a world point in the camera image (the true camera: tilted,
    with its lens distortion), OpenCV convention (pixel centres at integers)."""
    (uv,) = true_camera_model(scenario.camera).project(np.asarray(p_W, float)[None])
    return uv


def depth_pixel_and_range(scenario, p_W):
    """Pixel (u, v) in the renderer's depth image (ideal, supersampled, with margins) and
    the depth (m) of a world point."""
    info = render_camera_info(scenario.camera)
    p_C = true_camera_pose(scenario.camera).inverse().multiply(np.asarray(p_W, dtype=float))
    u = info.focal_x() * p_C[0] / p_C[2] + info.center_x()
    v = info.focal_y() * p_C[1] / p_C[2] + info.center_y()
    return u, v, p_C[2]


def hue(rgb) -> float:
    import colorsys
    return 360 * colorsys.rgb_to_hsv(*(np.asarray(rgb[:3]) / 255.0))[0]


def test_camera_sees_every_stick_in_its_colours(default_scenario):
    diagram, _, _, context = make_context(default_scenario)
    image = diagram.GetOutputPort("rgb_image").Eval(context).data
    assert image.shape == (480, 640, 4)
    for pose in stick_poses(default_scenario):
        yaw = math.radians(pose.yaw_deg)
        axis = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        centre = np.array([pose.x, pose.y, lab.STICK_HEIGHT])
        for offset, (lo, hi) in ((-lab.BLOCK, (40, 70)),     # yellow
                                 (0.0, (260, 300)),           # purple
                                 (lab.BLOCK, (120, 160))):    # green
            u, v = project(default_scenario, centre + offset * axis)
            assert 0 <= u < 640 and 0 <= v < 480
            assert lo <= hue(image[int(round(v)), int(round(u))]) <= hi


def test_depth_image_sees_the_table_and_the_stick_tops(default_scenario):
    diagram, _, _, context = make_context(default_scenario)
    depth = diagram.GetOutputPort("depth_image").Eval(context).data[:, :, 0]
    pose = stick_poses(default_scenario)[0]
    for p_W in ([pose.x, pose.y, lab.STICK_HEIGHT], [0.45, 0.3, 0.0]):  # a stick top, the table
        u, v, z = depth_pixel_and_range(default_scenario, p_W)
        assert depth[int(v), int(u)] == pytest.approx(z, abs=0.002)


def test_planning_plant_is_the_arm_and_the_static_world(default_scenario):
    _, plant, scene_graph, models = make_planning_plant(default_scenario)
    assert plant.num_positions() == 6
    assert plant.time_step() == 0.0
    assert not models.sticks
    assert plant.GetFrameByName("cup_tip", models.cup) is not None
    # The same arm as the simulation plant: equal tip poses at the home configuration.
    _, station = build_station(default_scenario)
    sim_context = station.plant.CreateDefaultContext()
    plan_context = plant.CreateDefaultContext()
    X_sim = station.plant.CalcRelativeTransform(
        sim_context, station.plant.world_frame(), station.plant.GetFrameByName("cup_tip"))
    X_plan = plant.CalcRelativeTransform(
        plan_context, plant.world_frame(), plant.GetFrameByName("cup_tip"))
    assert X_sim.IsExactlyEqualTo(X_plan)


def settle(scenario, targets, settle=0.5, window=3.0):
    """Place sticks at `targets` (x, y, z, yaw), settle, then simulate `window` seconds.

    Returns (drift, settled, tilt): each stick's largest motion (m) over the window, the
    largest offset from the targets after settling (m), and each stick's final tilt (deg).
    """
    diagram, station, simulator, context = make_context(scenario)
    plant, models = station.plant, station.models
    pc = plant.GetMyContextFromRoot(context)
    place_sticks(plant, pc, models, targets)
    simulator.AdvanceTo(settle)
    p0 = stick_positions(plant, pc, models)
    simulator.AdvanceTo(settle + window)
    X1 = plant_stick_poses(plant, pc, models)
    p1 = np.array([X.translation() for X in X1])
    tilt = np.degrees([math.acos(min(1.0, X.rotation().matrix()[2, 2])) for X in X1])
    settled = np.abs(p0 - np.array([t[:3] for t in targets])).max()
    return np.linalg.norm(p1 - p0, axis=1).max(), settled, tilt


def scenario_with_sticks(scenario, n):
    s = copy.deepcopy(scenario)
    s.sticks = Explicit(poses=[StickPose(0.05 + 0.03 * i, -0.2, 0.0) for i in range(n)])
    return s


@pytest.mark.parametrize("contact", ["corner_spheres", "hydroelastic"])
def test_six_level_lab_bridge_stands_still(default_scenario, contact):
    """Both towers at the report's compromise offsets plus the top stick: six levels."""
    scenario = scenario_with_sticks(default_scenario, 11)
    scenario.physics.contact = contact
    drift, settled, _ = settle(scenario, lab_design().world_targets())
    assert drift < 0.0005
    assert settled < 0.001


def test_one_leaning_tower_stands_still(default_scenario):
    """One tower of the compromise offsets (five sticks, leaning inward) stands alone."""
    scenario = scenario_with_sticks(default_scenario, 6)
    targets = lab_design().world_targets()[0:10:2]  # the +Y tower, bottom-up
    targets.append((0.05, -0.2, 0.0125, 0.0))  # the sixth stick lies on the table
    drift, _, _ = settle(scenario, targets)
    assert drift < 0.0005


def test_a_stick_on_its_side_rests_and_stacks_like_one_upright(default_scenario):
    """A stick dropped from the cup can roll onto a side face: it lies at its half height
    on the table, and the leaning tower with its level-4 stick on its side stands still
    (with contact spheres under the top and bottom faces only, it sank 1.5 mm onto the
    box's own contact, rocked, and the tower lost its top level within 10 s)."""
    from drake_bridge.station.placement import stick_bodies

    scenario = scenario_with_sticks(default_scenario, 6)
    diagram, station, simulator, context = make_context(scenario)
    plant, models = station.plant, station.models
    pc = plant.GetMyContextFromRoot(context)
    bodies = stick_bodies(plant, models)
    targets = lab_design().world_targets()[0:10:2]
    on_side = RotationMatrix.MakeXRotation(math.pi / 2)
    for k, (x, y, z, yaw) in enumerate(targets):
        R = RotationMatrix.MakeZRotation(yaw) @ (on_side if k == 3 else RotationMatrix())
        plant.SetFreeBodyPose(pc, bodies[k], RigidTransform(R, [x, y, z]))
    plant.SetFreeBodyPose(pc, bodies[5], RigidTransform(on_side, [0.05, -0.2, 0.0125]))
    simulator.AdvanceTo(0.5)
    p0 = stick_positions(plant, pc, models)
    simulator.AdvanceTo(10.0)
    p1 = stick_positions(plant, pc, models)
    assert p1[5][2] == pytest.approx(lab.STICK_HEIGHT / 2, abs=2e-4)
    assert np.abs(p1[:5] - np.array([t[:3] for t in targets])).max() < 0.001
    assert np.linalg.norm(p1 - p0, axis=1).max() < 0.0005


@pytest.mark.parametrize("offset_mm, falls", [(35.0, False), (45.0, True)])
def test_a_stick_stands_inside_its_balance_point_and_falls_past_it(default_scenario,
                                                                   offset_mm, falls):
    """The physics is a real judge: one stick on another tips once its centre of mass is
    past the lower stick's end (37.5 mm from its centre)."""
    scenario = scenario_with_sticks(default_scenario, 2)
    hx, hy = lab.BRIDGE_CENTRE_XY
    targets = [(hx, hy, 0.0125, math.pi / 2), (hx, hy + offset_mm / 1000, 0.0375, math.pi / 2)]
    _, _, tilt = settle(scenario, targets, settle=0.0, window=1.5)
    if falls:
        assert tilt[1] > 10.0
    else:
        assert tilt[1] < 0.1


def test_a_disturbed_station_has_its_camera_bumped_and_its_sticks_weighed(default_scenario):
    import dataclasses

    from pydrake.geometry import Box

    from drake_bridge.scenario import (
        Disturbances,
        disturbed_camera,
        stick_lengths,
        stick_mass_factors,
    )
    from drake_bridge.station import set_stick_masses

    scenario = dataclasses.replace(default_scenario, disturbances=Disturbances(preset="lab"))
    diagram, station = build_station(scenario)
    context = diagram.CreateDefaultContext()
    factors = stick_mass_factors(scenario, len(station.models.sticks))
    set_stick_masses(station, context, factors)
    plant_context = station.plant.GetMyContextFromRoot(context)
    for inst, f in zip(station.models.sticks, factors):
        body = station.plant.GetBodyByName("stick", inst)
        assert body.get_mass(plant_context) == pytest.approx(body.default_mass() * f)
    # Each stick as long as the scenario cut it: its collision box and its mass with it.
    lengths = stick_lengths(scenario, len(station.models.sticks))
    assert lengths.std() > 0
    inspector = station.scene_graph.model_inspector()
    for inst, length in zip(station.models.sticks, lengths):
        body = station.plant.GetBodyByName("stick", inst)
        (box,) = [inspector.GetShape(g) for g in station.plant.GetCollisionGeometriesForBody(body)
                  if isinstance(inspector.GetShape(g), Box)]
        # (the box is as far inside the stick's ends as in the nominal model, 0.05 mm)
        assert box.width() == pytest.approx(length - 0.0001, abs=1e-9)
        assert body.default_mass() == pytest.approx(0.033 * length / 0.075, rel=1e-6)
    # The camera that renders is the bumped one (2 mm), not the calibrated mount.
    X = station.camera.default_X_PB()
    bumped = true_camera_pose(disturbed_camera(scenario)).translation()
    mount = true_camera_pose(scenario.camera).translation()
    assert np.linalg.norm(X.translation() - bumped) < 1e-9
    assert np.linalg.norm(bumped - mount) == pytest.approx(0.002)
