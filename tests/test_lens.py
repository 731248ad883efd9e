"""The webcam stage: tilt, lens distortion and noise, checked against OpenCV's model."""

import math

import numpy as np

from drake_bridge.geometry import pose_to_transform
from drake_bridge.perception.calibration import find_markers, marker_points
from drake_bridge.sessions.calibration import calibration_images
from drake_bridge.station.camera import true_camera_model
from drake_bridge.station.lens import LensStage, lens_geometry, true_camera_pose


def test_tilt_tips_the_optical_axis_by_the_scenarios_angles(default_scenario):
    lens = default_scenario.camera.lens
    z_nominal = pose_to_transform(default_scenario.camera.pose).rotation().matrix()[:, 2]
    z_real = true_camera_pose(default_scenario.camera).rotation().matrix()[:, 2]
    angle = math.degrees(math.acos(np.clip(np.dot(z_nominal, z_real), -1, 1)))
    expected = math.degrees(math.acos(math.cos(math.radians(lens.tilt_deg[0]))
                                      * math.cos(math.radians(lens.tilt_deg[1]))))
    assert angle > 1.0 and abs(angle - expected) < 1e-6


def test_barrel_maps_sample_outward_and_stay_inside_the_render(default_scenario):
    g = lens_geometry(default_scenario.camera)
    cam = default_scenario.camera
    # The principal point maps to the ideal principal point; a corner samples farther out.
    cu, cv = cam.width // 2, cam.height // 2
    assert abs(g.map_x[cv, cu] - (g.ideal_width / 2 - 0.5) - (cu - (cam.width / 2 - 0.5))) < 1e-3
    r_out = math.hypot(0 - (cam.width / 2 - 0.5), 0 - (cam.height / 2 - 0.5))
    r_in = math.hypot(g.map_x[0, 0] - (g.ideal_width / 2 - 0.5),
                      g.map_y[0, 0] - (g.ideal_height / 2 - 0.5))
    assert r_in > r_out + 5
    assert g.map_x.min() >= 0 and g.map_x.max() <= g.ideal_width - 1
    assert g.map_y.min() >= 0 and g.map_y.max() <= g.ideal_height - 1


def test_noise_is_seeded_by_time_and_has_the_scenarios_size(default_scenario):
    cam = default_scenario.camera
    g = lens_geometry(cam)
    stage = LensStage(cam, g)
    flat = np.full((g.render_height, g.render_width, 4), 128, np.uint8)
    a, b, c = stage.apply(flat.copy(), 0.5), stage.apply(flat.copy(), 0.5), \
        stage.apply(flat.copy(), 1.0)
    assert a.shape == (cam.height, cam.width, 4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    std = a[:, :, :3].astype(float).std()
    assert abs(std - cam.lens.noise_std * 255) < 0.2


def test_markers_appear_where_opencvs_lens_model_puts_them(default_scenario):
    """The whole chain (tilted pose, supersampled render, distortion map) agrees with
    cv2.projectPoints on the true camera: what the calibration assumes."""
    _, image = calibration_images(default_scenario, with_boards=False)
    tops, _ = find_markers(image)
    expected = true_camera_model(default_scenario.camera).project(marker_points(default_scenario))
    d = np.linalg.norm(tops[:, None] - expected[None], axis=2).min(axis=0)
    assert len(tops) == 6 and d.max() < 0.5
