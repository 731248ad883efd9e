"""Calibration: the full one recovers the simulator's camera; the lab model fits as the
report describes; files round-trip; bad files and hidden markers get their messages."""

import json
import math

import numpy as np
import pytest

from drake_bridge.errors import CalibrationError
from drake_bridge.perception.calibration import (
    Calibration,
    CalibrationReport,
    LabCalibration,
    calibrate_extrinsics,
    fit_lab_calibration,
    load_calibration,
    save_calibration,
)
from drake_bridge.station.camera import true_camera_model


def test_full_calibration_recovers_the_simulators_camera(default_scenario, full_calibration):
    truth = true_camera_model(default_scenario.camera)   # test-only: the simulator's truth
    K, K_true = full_calibration.camera.K, truth.K
    for (i, j) in ((0, 0), (1, 1), (0, 2), (1, 2)):      # fx, fy, cx, cy
        assert abs(K[i, j] - K_true[i, j]) <= 0.01 * K_true[i, j]
    X, X_true = full_calibration.camera.X_WC, truth.X_WC
    assert np.linalg.norm(X[:3, 3] - X_true[:3, 3]) < 0.002
    cos = (np.trace(X[:3, :3].T @ X_true[:3, :3]) - 1) / 2
    assert math.degrees(math.acos(min(1.0, cos))) < 0.3
    # The barrel distortion is found (k1 of the right sign and size).
    assert full_calibration.camera.distortion[0] == pytest.approx(
        default_scenario.camera.lens.distortion[0], abs=0.02)
    r = full_calibration.report
    assert r.views_used >= 8 and r.intrinsics_rms_px < 0.3 and r.markers_used == 6
    assert r.markers_rms_px < 0.5


def test_lab_model_is_fitted_from_the_markers_with_the_labs_scale(lab_calibration):
    cam = lab_calibration.camera
    # LAB_FACTS: students measured beta 740-770 px/m at the block tops (the tilt and
    # the barrel lens pull a one-scale fit a little below that).
    assert 715 <= cam.beta <= 770
    assert abs(math.degrees(cam.theta)) < 5.0


def test_lab_fit_recovers_a_planar_model_exactly_from_two_points():
    truth = LabCalibration(752.0, math.radians(3.0), (0.29, 0.105))
    xy = np.array([[0.1, -0.2], [0.45, 0.3], [0.2, 0.1]])
    px = truth.project(np.c_[xy, np.zeros(3)])
    for n in (2, 3):
        fit = fit_lab_calibration(px[:n], xy[:n])
        assert fit.beta == pytest.approx(752.0)
        assert fit.theta == pytest.approx(math.radians(3.0))
        assert np.allclose(fit.back_project(px, 0.025)[:, :2], xy)


@pytest.mark.parametrize("pixels, world, message", [
    ([[1, 2]], [[0, 0]], "at least 2 known points"),
    ([[1, 2], [3, 4]], [[0, 0]], "2 pixels for 1 world points"),
    ([[1, 2], [1.1, 2]], [[0, 0], [0.1, 0]], "must be apart in the image"),
])
def test_lab_fit_bad_input_gets_its_message(pixels, world, message):
    with pytest.raises(CalibrationError, match=message):
        fit_lab_calibration(np.array(pixels, float), np.array(world, float))


def test_calibrations_round_trip_through_files(tmp_path, full_calibration, lab_calibration):
    for calib in (full_calibration, lab_calibration):
        path = save_calibration(calib, tmp_path / f"{calib.report.kind}.json")
        loaded = load_calibration(path)
        assert json.dumps(loaded.report.__dict__) == json.dumps(calib.report.__dict__)
        px = np.array([[100.0, 80.0], [500.0, 400.0]])
        assert np.allclose(loaded.camera.back_project(px, 0.025),
                           calib.camera.back_project(px, 0.025))


@pytest.mark.parametrize("content, message", [
    (None, "cannot read calibration file"),
    ("{not json", "not valid JSON"),
    (json.dumps({"kind": "fisheye"}), "'kind' must be one of lab, full"),
    (json.dumps({"kind": "full", "K": [[1, 0], [0, 1]], "distortion": [0] * 5,
                 "X_WC": np.eye(4).tolist()}), "field 'K' must be 3 x 3 numbers"),
    (json.dumps({"kind": "lab", "theta": 0, "t": [0, 0], "centre": [240, 320]}),
     "missing field 'beta'"),
])
def test_bad_calibration_files_get_their_messages(tmp_path, content, message):
    path = tmp_path / "calibration.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(CalibrationError, match=message):
        load_calibration(path)


def test_hidden_markers_give_a_clear_error(default_scenario, full_calibration):
    blank = np.full((480, 640, 3), 200, np.uint8)
    cam = full_calibration.camera
    with pytest.raises(CalibrationError, match="found 0 of the 6 table markers"):
        calibrate_extrinsics(blank, default_scenario, cam.K, cam.distortion)


def test_report_defaults_say_what_was_not_measured():
    r = Calibration(LabCalibration(750.0, 0.0, (0.0, 0.0)), CalibrationReport("lab")).report
    assert math.isnan(r.intrinsics_rms_px) and r.views_used == 0


@pytest.mark.parametrize("method, kind", [("robust", "full"), ("robust", "lab"),
                                          ("lab", "full"), ("lab", "lab")])
def test_a_pipelines_expected_error_covers_what_it_measures(default_scenario, tmp_path,
                                                            method, kind):
    # The bound comes from the calibration's own marker residual and the method's stated
    # error, not from the simulator's truth; the truth checks it, on two layouts.
    from drake_bridge.perception.calibration import expected_position_error
    from drake_bridge.sessions.calibration import calibration_for
    from drake_bridge.sessions.perceive import run_perceive, with_seed

    bound_mm = 1000 * expected_position_error(calibration_for(default_scenario, kind=kind), method)
    for k, scenario in enumerate((default_scenario, with_seed(default_scenario, 5))):
        r = run_perceive(scenario, tmp_path / str(k), method=method, calibration=kind, calibration_file=None)
        assert r.resolved >= 5
        assert r.position_mm_p50_max[1] <= bound_mm
    assert bound_mm < (2.0 if (method, kind) == ("robust", "full") else 20.0)


def test_the_lab_models_camera_centre_carries_a_stack_to_its_height(default_scenario,
                                                                     lab_calibration):
    from drake_bridge import lab
    from drake_bridge.camera_model import camera_fx
    from drake_bridge.perception.calibration import LAB_FIT_HEIGHT, camera_centre

    truth = true_camera_model(default_scenario.camera)
    c = camera_centre(lab_calibration, camera_fx(default_scenario.camera))
    # Straight down from the image centre's world point: the lens tilt (2.5 deg at 0.92 m)
    # puts the real centre ~40 mm beside it; the barrel lens makes beta, and so the
    # height, a few % off.
    tilt = math.radians(math.hypot(*default_scenario.camera.lens.tilt_deg))
    assert np.linalg.norm(c[:2] - truth.X_WC[:2, 3]) < 0.92 * math.tan(tilt) + 0.005
    assert abs(c[2] - truth.X_WC[2, 3]) < 0.05 * truth.X_WC[2, 3]
    # A block top 4 levels up at the bridge, seen by the lab model on its plane, is ~18 mm
    # out; carried along the model's ray to its height, within the tilt's share (~5 mm).
    p = np.array([*lab.BRIDGE_CENTRE_XY, 5 * lab.STICK_HEIGHT]) + [0.0, 0.08, 0.0]
    seen = lab_calibration.camera.back_project(truth.project(p[None]), LAB_FIT_HEIGHT)[0, :2]
    k = (p[2] - c[2]) / (LAB_FIT_HEIGHT - c[2])
    carried = c[:2] + k * (seen - c[:2])
    assert np.linalg.norm(seen - p[:2]) > 0.015
    assert np.linalg.norm(carried - p[:2]) < 0.92 * math.tan(tilt) * 0.1 / 0.8 + 0.003


def test_the_markers_tell_a_camera_moved_after_its_calibration(default_scenario,
                                                               full_calibration):
    """The camera shifted 3 mm after it was calibrated: the markers, seen again through the
    calibration, are 3 mm off (more than chance, 3x the calibration's own residual over the
    markers seen); the undisturbed camera's are not."""
    import dataclasses

    from drake_bridge.perception.calibration import marker_shift
    from drake_bridge.scenario import Disturbances
    from drake_bridge.sessions.perceive import settled_frame

    still, _ = settled_frame(default_scenario, settle_s=0.1)
    m = marker_shift(still, full_calibration, default_scenario.markers)
    assert m.markers == len(default_scenario.markers) and not m.moved
    assert math.hypot(*m.shift) < m.noise
    bumped = dataclasses.replace(default_scenario,
                                 disturbances=Disturbances(camera_shift_mm=3.0))
    rgb, _ = settled_frame(bumped, settle_s=0.1)
    m = marker_shift(rgb, full_calibration, bumped.markers)
    assert m.moved and 1000 * math.hypot(*m.shift) == pytest.approx(3.0, abs=0.3)
    # Fewer than two markers seen: no answer (the arm over them, or a dark frame).
    assert marker_shift(np.zeros_like(rgb), full_calibration, bumped.markers) is None
