"""The station: plant, scene graph, overhead camera, arm controller and suction cup.

`add_station(builder, scenario)` adds everything to a caller's DiagramBuilder (so a task
planner and perception can sit in the same diagram); `build_station(scenario)` makes a
stand-alone diagram with the ports exported under the names below.

Exported ports of `build_station`:
  inputs:  trajectory (abstract: a pydrake Trajectory of the 6 joint angles), suction_on (1)
  outputs: rgb_image (the webcam image, after the lens stage), depth_image (ideal, the
           renderer's larger frame), arm_state (12), sealed (1), body_poses, plant_state;
           simulation only (no real station has them): holding (1, the held stick's
           index), lost_grips (1)
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

from pydrake.geometry import (
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Role,
    SceneGraph,
)
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    AddMultibodyPlantSceneGraph,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.rendering import MultibodyPositionToGeometryPose
from pydrake.systems.sensors import RgbdSensor

from drake_bridge.gripper.suction import SuctionCup
from drake_bridge.kinematics import JOINT_NAMES
from drake_bridge.robot import home_q
from drake_bridge.scenario import (
    CONTACT_MODELS,
    Scenario,
    disturbance_values,
    disturbed_camera,
)
from drake_bridge.station.arm_controller import ArmController, hold_trajectory
from drake_bridge.station.camera import add_camera
from drake_bridge.station.lens import LensStage
from drake_bridge.station.replay import ReplayRecorder
from drake_bridge.station.world import LabModels, add_lab


def plant_config(scenario: Scenario) -> MultibodyPlantConfig:
    """The scenario's MultibodyPlantConfig, its contact_model the one its stick model takes."""
    config = copy.copy(scenario.physics.plant)
    config.contact_model = CONTACT_MODELS[scenario.physics.contact]
    return config


@dataclass
class Station:
    """Handles to the station's systems inside a diagram."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    models: LabModels
    camera: RgbdSensor
    lens: LensStage
    controller: ArmController
    suction: SuctionCup
    meshcat_visualizer: MeshcatVisualizer | None = None
    replay: ReplayRecorder | None = None       # simulation only: what the replay keeps
    # The scene the cameras render (see _add_render_scene) and the model plant it poses.
    render_scene_graph: SceneGraph | None = None
    render_plant: MultibodyPlant | None = None


def make_planning_plant(scenario: Scenario) -> tuple[Diagram, MultibodyPlant, SceneGraph, LabModels]:
    """The planner's plant: the arm, its cup and the static world, no free sticks.

    Built from the same scenario and model files as the simulation, continuous-time, with a
    SceneGraph for distance queries. Returns (diagram, plant, scene_graph, models).
    """
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    models = add_lab(plant, scenario, with_sticks=False, with_servo=False)
    plant.Finalize()
    diagram = builder.Build()
    return diagram, plant, scene_graph, models


def _control_plant(scenario: Scenario) -> MultibodyPlant:
    """Arm + cup only, for the controller's gravity feed-forward."""
    plant = MultibodyPlant(0.0)
    add_lab(plant, scenario, with_sticks=False, with_servo=False)
    plant.Finalize()
    return plant


def _add_render_scene(builder: DiagramBuilder, scenario: Scenario, plant: MultibodyPlant):
    """A SceneGraph that only renders: a model plant of the same lab (never simulated) is
    its geometry source, posed from the simulation plant's positions, and only when an image
    is rendered (the pose port is pulled by the camera). With the render engine in the
    contact SceneGraph, every contact query of every step also updated the render engine's
    poses: measured, the plant alone ran at 2.09x real time, 1.69x with the camera added."""
    render_plant = MultibodyPlant(0.0)
    render_scene_graph = builder.AddNamedSystem("render_scene_graph", SceneGraph())
    render_plant.RegisterAsSourceForSceneGraph(render_scene_graph)
    add_lab(render_plant, scenario, with_servo=False)
    render_plant.Finalize()
    poses = builder.AddNamedSystem("render_poses", MultibodyPositionToGeometryPose(
        render_plant, input_multibody_state=True))
    builder.Connect(plant.get_state_output_port(), poses.get_input_port())
    builder.Connect(poses.get_output_port(),
                    render_scene_graph.get_source_pose_port(render_plant.get_source_id()))
    return render_plant, render_scene_graph


def add_station(builder: DiagramBuilder, scenario: Scenario,
                meshcat: Meshcat | None = None) -> Station:
    plant, scene_graph = AddMultibodyPlant(plant_config(scenario), builder)
    models = add_lab(plant, scenario)
    plant.Finalize()

    render_plant, render_scene_graph = _add_render_scene(builder, scenario, plant)
    # The camera as it is during the run: bumped after its calibration, if disturbed.
    camera, lens = add_camera(builder, render_scene_graph, disturbed_camera(scenario),
                              scenario.random_seed)

    velocity_limits = [plant.GetJointByName(n, models.arm).velocity_upper_limits()[0]
                       for n in JOINT_NAMES]
    controller = builder.AddNamedSystem(
        "arm_controller", ArmController(_control_plant(scenario), velocity_limits))
    builder.Connect(plant.get_state_output_port(models.arm), controller.GetInputPort("arm_state"))
    builder.Connect(controller.GetOutputPort("desired_state"),
                    plant.get_desired_state_input_port(models.arm))
    builder.Connect(controller.GetOutputPort("feedforward_torque"),
                    plant.get_actuation_input_port(models.arm))

    stick_bodies = [plant.GetBodyByName("stick", inst).index() for inst in models.sticks]
    X_CT = plant.GetFrameByName("cup_tip", models.cup).GetFixedPoseInBodyFrame()
    disturbances = disturbance_values(scenario.disturbances)
    suction = builder.AddNamedSystem("suction_cup", SuctionCup(
        plant, "suction_cup", X_CT, stick_bodies, scenario.suction, scenario.physics.time_step,
        disturbances["grasp_offset_mm"] / 1000, scenario.random_seed))
    builder.Connect(plant.get_body_poses_output_port(), suction.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    suction.GetInputPort("body_spatial_velocities"))
    builder.Connect(suction.GetOutputPort("spatial_forces"),
                    plant.get_applied_spatial_force_input_port())

    visualizer = replay = None
    if meshcat is not None:
        # The visualizer sends the geometry and, now and then, the live scene; the replay
        # recorder keeps the animation (only what moves).
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration, publish_period=0.5))
        replay = builder.AddNamedSystem("replay_recorder", ReplayRecorder(scene_graph))
        builder.Connect(scene_graph.get_query_output_port(), replay.GetInputPort("query"))
    return Station(plant, scene_graph, models, camera, lens, controller, suction, visualizer,
                   replay, render_scene_graph, render_plant)


def build_station(scenario: Scenario, meshcat: Meshcat | None = None) -> tuple[Diagram, Station]:
    """A stand-alone station diagram with its ports exported (see the module docstring)."""
    builder = DiagramBuilder()
    station = add_station(builder, scenario, meshcat)
    builder.ExportInput(station.controller.GetInputPort("trajectory"), "trajectory")
    builder.ExportInput(station.suction.GetInputPort("suction_on"), "suction_on")
    builder.ExportOutput(station.lens.GetOutputPort("image"), "rgb_image")
    builder.ExportOutput(station.camera.depth_image_32F_output_port(), "depth_image")
    builder.ExportOutput(station.plant.get_state_output_port(station.models.arm), "arm_state")
    builder.ExportOutput(station.suction.GetOutputPort("sealed"), "sealed")
    builder.ExportOutput(station.suction.GetOutputPort("holding"), "holding")
    builder.ExportOutput(station.suction.GetOutputPort("lost_grips"), "lost_grips")
    builder.ExportOutput(station.plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(station.plant.get_state_output_port(), "plant_state")
    diagram = builder.Build()
    diagram.set_name("drake_bridge_station")
    return diagram, station


def resting_station(scenario: Scenario, meshcat: Meshcat | None = None):
    """The stand-alone station with the arm held at home and the suction off, in a
    Simulator: for scenes that only need the physics (snapshots, designs placed directly).
    Returns (diagram, station, simulator)."""

    diagram, station = build_station(scenario, meshcat)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    diagram.GetInputPort("trajectory").FixValue(context, hold_trajectory(home_q(scenario)))
    diagram.GetInputPort("suction_on").FixValue(context, [0.0])
    return diagram, station, simulator


def set_stick_masses(station: Station, root_context, factors) -> None:
    """Each stick's mass in the simulation, as a multiple of its model's (a disturbance:
    sticks of one batch do not weigh the same). The inertia scales with it."""
    plant = station.plant
    plant_context = plant.GetMyMutableContextFromRoot(root_context)
    for inst, f in zip(station.models.sticks, factors):
        if f != 1.0:
            body = plant.GetBodyByName("stick", inst)
            body.SetMass(plant_context, body.default_mass() * float(f))
