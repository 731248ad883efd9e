"""The calibration session in simulation: the table with its markers, a checkerboard held
in several poses on and above it, and the station's own camera (lens stage included);
the calibration made from those images, cached per user.

This is the environment a user would set up by hand with a printed board; the images are
all the calibration sees.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

import drake_bridge.perception.calibration as calibration_model
from drake_bridge.cache import cache_file, cache_key, cached
from drake_bridge.errors import CalibrationError
from drake_bridge.paths import model_file
from drake_bridge.perception.calibration import (
    BOARD_CORNERS,
    BOARD_MARGIN,
    BOARD_SQUARE,
    BOARD_THICKNESS,
    KINDS,
    Calibration,
    CalibrationReport,
    calibrate_extrinsics,
    calibrate_intrinsics,
    calibrate_lab,
    load_calibration,
    save_calibration,
)
from drake_bridge.scenario import Scenario, undisturbed
from drake_bridge.station.camera import add_camera
from drake_bridge.station.world import add_markers


def board_sdf() -> str:
    """A checkerboard plate: white, with (cols + 1) x (rows + 1) squares, black ones raised
    0.5 mm (frame at the plate's top centre)."""
    cols, rows = BOARD_CORNERS
    nx, ny = cols + 1, rows + 1
    w, h = nx * BOARD_SQUARE + 2 * BOARD_MARGIN, ny * BOARD_SQUARE + 2 * BOARD_MARGIN
    visuals = [f"""<visual name="plate"><pose>0 0 {-BOARD_THICKNESS / 2} 0 0 0</pose>
        <geometry><box><size>{w} {h} {BOARD_THICKNESS}</size></box></geometry>
        <material><diffuse>0.95 0.95 0.95 1</diffuse></material></visual>"""]
    for i in range(nx):
        for j in range(ny):
            if (i + j) % 2:
                continue
            x = (i - (nx - 1) / 2) * BOARD_SQUARE
            y = (j - (ny - 1) / 2) * BOARD_SQUARE
            visuals.append(f"""<visual name="square_{i}_{j}"><pose>{x} {y} 0.00025 0 0 0</pose>
        <geometry><box><size>{BOARD_SQUARE} {BOARD_SQUARE} 0.0005</size></box></geometry>
        <material><diffuse>0.03 0.03 0.03 1</diffuse></material></visual>""")
    return f"""<?xml version="1.0"?>
<sdf version="1.9"><model name="checkerboard"><link name="board">
  <inertial><mass>0.2</mass></inertial>
  {''.join(visuals)}
</link></model></sdf>"""


def board_poses(scenario: Scenario) -> list[RigidTransform]:
    """Board poses spread over the view: on the table and up to 0.3 m above it, tilted up to
    30 deg about both axes, turned a little (what a calibration guide asks a user to do)."""
    cx, cy = scenario.camera.pose.translation[:2]
    poses = []
    rng = np.random.default_rng(7)
    # (dx, dy, height): the board's long side along world y, the image's long side.
    spots = [(0, 0, 0.0), (-0.1, -0.2, 0.05), (0.1, -0.2, 0.1), (-0.1, 0.2, 0.1),
             (0.1, 0.2, 0.05), (0, 0, 0.3), (-0.08, -0.12, 0.2), (0.08, 0.12, 0.2),
             (0.08, -0.1, 0.25), (-0.08, 0.1, 0.25), (0, -0.2, 0.15), (0, 0.2, 0.15),
             (-0.12, 0, 0.1), (0.12, 0, 0.1), (0.05, 0.05, 0.12), (-0.05, -0.05, 0.18)]
    for k, (dx, dy, z) in enumerate(spots):
        roll, pitch = (math.radians(v) for v in rng.uniform(-30, 30, 2)) if k else (0.0, 0.0)
        yaw = math.radians(90 + rng.uniform(-15, 15))
        poses.append(RigidTransform(RollPitchYaw(roll, pitch, yaw),
                                    [cx + dx, cy + dy, z + 0.06 * (k > 0) + BOARD_THICKNESS]))
    return poses


# The calibration session's own image noise: it is done once, before (and apart from) the
# runs that use it, so its images do not depend on a run's lens-noise seed.
CALIBRATION_NOISE_SEED = 0


def calibration_images(scenario: Scenario, with_boards: bool = True):
    """(board images, marker image): the camera's view of the board in each of
    board_poses(), and of the bare table with its markers (the board put away). The
    noise is the calibration session's (CALIBRATION_NOISE_SEED), not the scenario's."""
    camera = scenario.camera
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    parser = Parser(plant)
    (table,) = parser.AddModels(model_file("lab_table.sdf"))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("table", table))
    add_markers(plant, scenario.markers)
    (board,) = parser.AddModelsFromString(board_sdf(), "sdf")
    plant.Finalize()
    _, lens = add_camera(builder, scene_graph, camera, CALIBRATION_NOISE_SEED)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    body = plant.GetBodyByName("board", board)

    def shot(k: int) -> np.ndarray:
        context.SetTime(0.1 * k)  # a new noise draw per image
        return lens.GetOutputPort("image").Eval(
            lens.GetMyContextFromRoot(context)).data[:, :, :3].copy()

    boards = []
    if with_boards:
        for k, X_WB in enumerate(board_poses(scenario)):
            plant.SetFreeBodyPose(plant_context, body, X_WB)
            boards.append(shot(k + 1))
    plant.SetFreeBodyPose(plant_context, body, RigidTransform([0.0, 0.0, -5.0]))
    return boards, shot(0)


def calibrate(scenario: Scenario, *, kind: str = "full") -> Calibration:
    """Calibrate the scenario's camera from simulated images of its targets."""
    if kind not in KINDS:
        raise CalibrationError(f"calibration must be one of {', '.join(KINDS)}; got {kind!r}")
    boards, marker_image = calibration_images(scenario, with_boards=(kind == "full"))
    if kind == "lab":
        calib, used, rms = calibrate_lab(marker_image, scenario)
        return Calibration(calib, CalibrationReport("lab", markers_used=used, markers_rms_px=rms))
    K, dist, rms_i, views = calibrate_intrinsics(boards)
    camera, used, rms_e = calibrate_extrinsics(marker_image, scenario, K, dist)
    return Calibration(camera, CalibrationReport("full", views, len(boards), rms_i, used, rms_e))


def calibration_cache_key(scenario: Scenario, kind: str) -> str:
    """What the calibration depends on: the camera and its lens, the markers, the code; not
    the run's random_seed (a calibration is made once and used for every run after it, as
    in the lab; its session draws its own noise, CALIBRATION_NOISE_SEED)."""
    return cache_key({"camera": asdict(scenario.camera), "markers": scenario.markers,
                      "kind": kind}, [calibration_model.__file__, __file__])


def calibration_for(scenario: Scenario, *, kind: str = "full", use_cache: bool = True) -> Calibration:
    """The scenario's calibration: from the user's cache if this camera was calibrated
    before with this code, else calibrated now (a second or two) and cached. Always of
    the undisturbed camera: the disturbances are what happens after the calibration."""
    scenario = undisturbed(scenario)

    def load(path: Path) -> Calibration | None:
        try:
            found = load_calibration(path)
        except CalibrationError:
            return None   # an unreadable or implausible cache entry is recomputed
        size = (scenario.camera.width, scenario.camera.height)
        return found if found.camera.image_size == size else None

    return cached(cache_file("calibration", calibration_cache_key(scenario, kind)),
                  lambda: calibrate(scenario, kind=kind), load, save_calibration,
                  use_cache=use_cache)
