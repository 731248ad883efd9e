"""Stick detection: on rendered scenes through the lab-like camera, and the assembly rules
on hand-made centroid sets."""

import math

import numpy as np
import pytest

from drake_bridge.errors import InputError
from drake_bridge.perception.detection import (
    Block,
    TopFace,
    assemble_lab,
    assemble_robust,
    detect_sticks,
    find_blocks,
)
from drake_bridge.perception.evaluation import score
from drake_bridge.scenario import load_scenario_text
from drake_bridge.station.camera import true_camera_model


def render(scenario):
    """The lens-stage camera image of the settled scene, and the true stick poses."""
    from drake_bridge.sessions.perceive import settled_frame

    return settled_frame(scenario, settle_s=0.1)


@pytest.mark.parametrize("layout", ["default", "!Random {count: 11, min_gap: 0.005}\nrandom_seed: 4"])
def test_robust_detection_with_full_calibration_meets_its_tolerances(default_scenario,
                                                                    full_calibration, layout):
    """Tilted, distorted, noisy camera; the calibration recovered from images only."""
    scenario = default_scenario if layout == "default" else load_scenario_text(
        f"sticks: {layout}\n")
    rgb, truth = render(scenario)
    detected = detect_sticks(rgb, full_calibration.camera, "robust")
    result = score(detected, truth)
    assert result.missed == [] and result.false == []
    assert max(result.position_mm) < 1.0
    assert max(result.yaw_deg) < 1.0            # over 360 deg: yellow-to-green


def test_top_face_centroids_remove_the_side_face_bias(default_scenario):
    """Blocks away from the image centre show a side face: the whole blob's centroid moves
    toward the camera by millimetres; the top face's does not."""
    rgb, truth = render(default_scenario)
    camera = true_camera_model(default_scenario.camera)
    whole = find_blocks(rgb, camera, top_face=False)
    top = find_blocks(rgb, camera, top_face=True)
    true_blocks = np.array([[x + d * math.cos(math.radians(yaw)),
                             y + d * math.sin(math.radians(yaw))]
                            for x, y, yaw in truth for d in (-0.025, 0.0, 0.025)])

    def error_mm(blocks):
        xy = np.array([b.xy for b in blocks])
        return 1000 * np.linalg.norm(xy[:, None] - true_blocks[None], axis=2).min(axis=1)

    assert len(whole) == len(top) == 33          # the same blobs, in the same order
    biased = error_mm(whole) > 1.0               # the bias the report complains about
    assert biased.sum() >= 3 and error_mm(whole).max() > 2.0
    assert error_mm(top).max() < 1.0


def test_lab_method_on_an_image_keeps_its_failure_modes(default_scenario, full_calibration):
    rgb, _ = render(default_scenario)
    detected = detect_sticks(rgb, full_calibration.camera, "lab")
    assert len(detected) == 11                   # one stick per purple block
    # The default layout has sticks steeper than 45 deg: the report's arcsin gives no yaw.
    unresolved = [d for d in detected if not d.resolved]
    assert unresolved and all(math.isnan(d.yaw_deg) for d in unresolved)


def B(colour, x_mm, y_mm):
    return Block(colour, (0.0, 0.0), 100, (x_mm / 1000, y_mm / 1000))


def test_lab_method_uses_yellow_first_with_the_reports_formula():
    # A stick at 30 deg: purple at the origin, yellow 25 mm behind, green 25 mm ahead.
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    blocks = [B("yellow", -25 * c, -25 * s), B("purple", 0, 0), B("green", 25 * c, 25 * s)]
    (stick,) = assemble_lab(blocks)
    expected = math.degrees(math.asin((0 - (-25 * s)) / (0 - (-25 * c))))  # as written
    assert stick.yaw_deg == pytest.approx(expected)
    assert stick.blocks == (0, 1)


def test_lab_method_falls_back_to_green_then_to_the_ends_then_to_zero():
    green_only = [B("purple", 0, 0), B("green", 24, 5)]
    (stick,) = assemble_lab(green_only)
    assert stick.yaw_deg == pytest.approx(math.degrees(math.asin(5 / 24)))
    # Neither end within 20-28 mm of the purple block, but 44-52 mm from each other.
    ends_only = [B("purple", 0, 30), B("yellow", -24, -6), B("green", 24, 6)]
    (stick,) = assemble_lab(ends_only)
    assert stick.blocks == (1, 0, 2)
    assert stick.yaw_deg == pytest.approx(math.degrees(math.asin(12 / 48)))
    (stick,) = assemble_lab([B("purple", 0, 0), B("yellow", 60, 0)])
    assert stick.yaw_deg == 0.0


def test_lab_method_keeps_its_failure_mode():
    # Steeper than 45 deg the ratio dy/dx is above 1: the report's arcsin has no answer.
    blocks = [B("yellow", -10, -22), B("purple", 0, 0)]
    (stick,) = assemble_lab(blocks)
    assert not stick.resolved and math.isnan(stick.yaw_deg)


def test_robust_method_does_not_use_a_block_twice_and_flags_what_it_cannot_resolve():
    # Two sticks end to end along x: the middle green and yellow are close to both purples.
    blocks = [B("yellow", -25, 0), B("purple", 0, 0), B("green", 25, 0),
              B("yellow", 50, 0), B("purple", 75, 0), B("green", 100, 0),
              B("purple", 0, 200)]  # a lone purple block
    sticks = assemble_robust(blocks)
    resolved = [s for s in sticks if s.resolved]
    assert sorted(s.blocks for s in resolved) == [(0, 1, 2), (3, 4, 5)]
    assert all(s.yaw_deg == pytest.approx(0.0, abs=1e-9) for s in resolved)
    (lone,) = [s for s in sticks if not s.resolved]
    assert lone.blocks == (6,) and math.isnan(lone.yaw_deg)


@pytest.mark.parametrize("rgb, error, message", [
    (np.zeros((10, 10, 3), np.float32), InputError,
     "image must be an H x W x 3 uint8 RGB array, got a float32 array"),
    (np.zeros((10, 10), np.uint8), InputError, "got a uint8 array of shape (10, 10)"),
    (np.zeros((0, 10, 3), np.uint8), InputError, "image is 10 x 0 px but the camera"),
    ([[1, 2, 3]], InputError, "got a list"),
    (np.zeros((10, 10, 4), np.uint8), InputError, "RGBA image: rgb[..., :3]"),
    # A 1280 x 960 image with a 640 x 480 calibration gave sticks off the table.
    (np.zeros((960, 1280, 3), np.uint8), InputError,
     "image is 1280 x 960 px but the camera was calibrated at 640 x 480 px"),
])
def test_bad_images_get_their_messages(default_scenario, rgb, error, message):
    import re
    with pytest.raises(error, match=re.escape(message)):
        detect_sticks(rgb, true_camera_model(default_scenario.camera))


def test_an_image_with_no_sticks_gives_no_sticks(default_scenario):
    camera = true_camera_model(default_scenario.camera)
    assert detect_sticks(np.full((480, 640, 3), 200, np.uint8), camera) == []


def test_unknown_method_and_camera_get_their_messages(default_scenario):
    rgb = np.zeros((48, 64, 3), np.uint8)
    with pytest.raises(InputError, match="method must be one of robust, lab"):
        detect_sticks(rgb, true_camera_model(default_scenario.camera), "hough")
    with pytest.raises(TypeError, match="camera must be a calibration"):
        detect_sticks(rgb, "camera.json")


class _Millimetres:
    """A 'camera' whose pixels are millimetres on the table."""

    def back_project(self, px, height):
        px = np.asarray(px, float).reshape(-1, 2) / 1000
        return np.concatenate([px, np.full((len(px), 1), height)], 1)


def _face(u, v, cov):
    return TopFace(300, np.array([u, v], float), np.array(cov, float))


def test_a_stick_whose_top_faces_disagree_with_its_blocks_is_flagged():
    """The top-face fit and the block line must agree; a stick that touches another can
    pool their pixels and turn the fitted axis: it is flagged, not guessed."""
    square = [[52, 0], [0, 52]]  # a 25 mm square's pixel covariance (mm^2)
    line = [Block("yellow", (-25, 0), 300, (-0.025, 0.0), _face(-25, 0, square)),
            Block("purple", (0, 0), 300, (0.0, 0.0), _face(0, 0, square)),
            Block("green", (25, 0), 300, (0.025, 0.0), _face(25, 0, square))]
    (good,) = assemble_robust(line, camera=_Millimetres())
    assert good.resolved and good.yaw_deg == pytest.approx(0.0, abs=1e-6)
    smeared = Block("purple", (0, 0), 300, (0.0, 0.0), _face(0, 0, [[52, 0], [0, 4000]]))
    (flagged,) = assemble_robust([line[0], smeared, line[2]], camera=_Millimetres())
    assert not flagged.resolved and "off the blocks' line" in flagged.reason


def test_a_purple_block_with_one_fitting_end_is_a_stick_of_lower_confidence():
    # The yellow end merged with something and sits 35 mm away: green alone gives the axis.
    blocks = [B("yellow", -35, 0), B("purple", 0, 0), B("green", 0, 25)]
    (stick,) = [s for s in assemble_robust(blocks) if 1 in s.blocks]
    assert stick.resolved and stick.confidence == 0.5 and "one end block only" in stick.reason
    assert stick.yaw_deg == pytest.approx(90.0) and (stick.x, stick.y) == (0.0, 0.0)


def test_two_same_colour_blocks_end_to_end_are_split():
    """The bridge's level-5 sticks touch end to end: same-coloured ends make one blob."""
    from drake_bridge.perception.detection import measure_blobs

    mask = np.zeros((60, 80), np.uint8)
    mask[20:40, 20:60] = 255                      # two 20 px squares, touching
    value = np.full(mask.shape, 200, np.uint8)
    (blobs,) = measure_blobs([mask], value, min_area=30)
    assert len(blobs.top) == 2
    centres = sorted(f.mean[0] for f in blobs.top)
    assert centres == pytest.approx([29.5, 49.5], abs=0.6)


def test_a_noise_image_of_any_size_gives_an_answer_not_an_opencv_error(default_scenario):
    """3000 x 3000 noise (more blobs than 16-bit labels count) raised a raw cv2.error."""
    from drake_bridge.camera_model import CameraModel
    true = true_camera_model(default_scenario.camera)
    camera = CameraModel(true.K, true.distortion, true.X_WC)   # no calibrated image size
    rgb = np.random.default_rng(0).integers(0, 256, (3000, 3000, 3), dtype=np.uint8)
    assert isinstance(detect_sticks(rgb, camera), list)
