"""Stick detection on rendered scenes (with the simulator's own camera: no lens stage yet)."""

import math

import numpy as np
import pytest

from drake_bridge.perception.detection import (
    Block,
    assemble_lab,
    assemble_robust,
    detect_sticks,
)
from drake_bridge.scenario import load_scenario_text
from drake_bridge.station import resting_station
from drake_bridge.station.camera import true_camera_model
from drake_bridge.station.world import pose_to_transform


def render(scenario):
    diagram, _, simulator = resting_station(scenario)
    simulator.AdvanceTo(0.1)
    rgb = diagram.GetOutputPort("rgb_image").Eval(simulator.get_context()).data[:, :, :3]
    return rgb.copy(), true_camera_model(scenario.camera, pose_to_transform(scenario.camera.pose))


def errors(detected, truth):
    out = []
    for p in truth:
        best = min(detected, key=lambda d: math.hypot(d.x - p.x, d.y - p.y))
        out.append((math.hypot(best.x - p.x, best.y - p.y),
                    (best.yaw_deg - p.yaw_deg + 180) % 360 - 180))
    return np.array(out)


@pytest.mark.parametrize("layout", ["default", "!Random {seed: 4, count: 11, min_gap: 0.005}"])
def test_robust_detection_finds_every_stick_with_full_yaw(default_scenario, layout):
    scenario = default_scenario if layout == "default" else load_scenario_text(
        f"sticks: {layout}\n")
    rgb, camera = render(scenario)
    detected = detect_sticks(rgb, camera, "robust")
    assert len(detected) == 11 and all(d.resolved for d in detected)
    e = errors(detected, scenario.stick_poses())
    assert e[:, 0].max() < 0.001                 # position, m
    assert np.abs(e[:, 1]).max() < 1.0           # yaw, deg (yellow-to-green, 360 deg)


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
    (np.zeros((10, 10, 3), np.float32), ValueError, "rgb must be uint8"),
    (np.zeros((10, 10), np.uint8), ValueError, "rgb must be H x W x 3"),
    (np.zeros((0, 10, 3), np.uint8), ValueError, "empty image"),
    ([[1, 2, 3]], TypeError, "rgb must be a numpy array"),
])
def test_bad_images_get_their_messages(default_scenario, rgb, error, message):
    camera = true_camera_model(default_scenario.camera,
                               pose_to_transform(default_scenario.camera.pose))
    with pytest.raises(error, match=message):
        detect_sticks(rgb, camera)


def test_an_image_with_no_sticks_gives_no_sticks(default_scenario):
    camera = true_camera_model(default_scenario.camera,
                               pose_to_transform(default_scenario.camera.pose))
    assert detect_sticks(np.full((480, 640, 3), 200, np.uint8), camera) == []
