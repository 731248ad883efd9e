"""The overhead camera: an RgbdSensor on a headless VTK renderer, then the lens stage.

The scene is lit like a room (a ceiling light from a slant plus a weaker light at the
camera), so the blocks' side faces show their colour, darker than the tops: the
perception has to deal with them, as in the lab.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    LightParameter,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from drake_bridge.camera_model import CameraModel
from drake_bridge.scenario import Camera
from drake_bridge.station.lens import (
    LensStage,
    lens_geometry,
    output_intrinsics,
    true_camera_pose,
)

RENDERER = "vtk"


def lights() -> list[LightParameter]:
    # A ceiling lamp off to one side, and a lamp by the camera: the side faces the camera
    # sees get light at a slant (dimmer than the tops, but in colour).
    ceiling = LightParameter(type="point", frame="world", intensity=0.6,
                             position=np.array([-0.4, -0.6, 1.2]))
    by_camera = LightParameter(type="point", frame="camera", intensity=0.6,
                               position=np.array([0.0, 0.0, 0.0]))
    return [ceiling, by_camera]


def render_camera_info(camera: Camera) -> CameraInfo:
    """The renderer's ideal pinhole camera (larger than the output image, see lens.py)."""
    g = lens_geometry(camera)
    return CameraInfo(width=g.render_width, height=g.render_height, focal_x=g.render_focal,
                      focal_y=g.render_focal, center_x=g.render_width / 2,
                      center_y=g.render_height / 2)


def add_camera(builder: DiagramBuilder, scene_graph: SceneGraph, camera: Camera,
               noise_seed: int = 0) -> tuple[RgbdSensor, LensStage]:
    """Add the overhead RgbdSensor at the real (tilted) camera pose and its lens stage
    (its noise drawn with `noise_seed`). The lens stage's `image` is the camera image; the
    sensor's depth image is ideal."""
    if not scene_graph.HasRenderer(RENDERER):
        scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams(
            lights=lights(), default_clear_color=[0.55, 0.55, 0.55])))
    info = render_camera_info(camera)
    core = RenderCameraCore(RENDERER, info, ClippingRange(camera.near, camera.far),
                            RigidTransform())
    color = ColorRenderCamera(core, show_window=False)
    depth = DepthRenderCamera(core, DepthRange(camera.near * 1.01, camera.far * 0.99))
    sensor = builder.AddSystem(RgbdSensor(scene_graph.world_frame_id(),
                                          true_camera_pose(camera), color, depth))
    sensor.set_name("overhead_camera")
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    lens = builder.AddNamedSystem("camera_lens", LensStage(camera, lens_geometry(camera),
                                                                  noise_seed))
    builder.Connect(sensor.color_image_output_port(), lens.get_input_port(0))
    return sensor, lens


def true_camera_model(camera: Camera):
    """The simulator's real camera (tilted pose, output intrinsics, lens distortion) as a
    CameraModel. For tests and as the 'perfect calibration' reference; perception proper
    calibrates instead."""
    return CameraModel(output_intrinsics(camera), np.array(camera.lens.distortion, float),
                       true_camera_pose(camera).GetAsMatrix4(), (camera.width, camera.height))
