"""The overhead camera: an RgbdSensor on a headless VTK renderer."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from drake_bridge.scenario import Camera, camera_fov_y

RENDERER = "vtk"


def camera_info(camera: Camera) -> CameraInfo:
    """The simulator's true intrinsics (perception must calibrate, not read these)."""
    return CameraInfo(width=camera.width, height=camera.height, fov_y=camera_fov_y(camera))


def add_camera(builder: DiagramBuilder, scene_graph: SceneGraph, camera: Camera,
               X_WC: RigidTransform) -> RgbdSensor:
    """Add the overhead RgbdSensor (colour and depth) fixed in the world at X_WC."""
    if not scene_graph.HasRenderer(RENDERER):
        scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))
    core = RenderCameraCore(RENDERER, camera_info(camera),
                            ClippingRange(camera.near, camera.far), RigidTransform())
    color = ColorRenderCamera(core, show_window=False)
    depth = DepthRenderCamera(core, DepthRange(camera.near * 1.01, camera.far * 0.99))
    sensor = builder.AddSystem(RgbdSensor(scene_graph.world_frame_id(), X_WC, color, depth))
    sensor.set_name("overhead_camera")
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor


def true_camera_model(camera: Camera, X_WC: RigidTransform):
    """The simulator's own camera as a CameraModel (OpenCV pixel convention: Drake's
    principal point is at pixel-centre half-integers, OpenCV's at integers). For tests and
    as the 'perfect calibration' baseline; perception proper calibrates instead."""
    from drake_bridge.perception.detection import CameraModel

    info = camera_info(camera)
    K = np.array([[info.focal_x(), 0.0, info.center_x() - 0.5],
                  [0.0, info.focal_y(), info.center_y() - 0.5],
                  [0.0, 0.0, 1.0]])
    return CameraModel(K, np.zeros(5), X_WC.GetAsMatrix4())
