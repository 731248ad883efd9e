import dataclasses
import math
import re

import numpy as np
import pytest

from drake_bridge import lab
from drake_bridge.camera_model import camera_fx, camera_table_fraction
from drake_bridge.errors import ScenarioError
from drake_bridge.geometry import footprint_gap
from drake_bridge.layout import stick_poses
from drake_bridge.scenario import (
    Explicit,
    Random,
    Scenario,
    StickPose,
    load_scenario,
    load_scenario_text,
)


def test_default_scenario_is_the_lab(default_scenario):
    s = default_scenario
    assert s.robot.base.translation == [-0.15, 0.15, 0.01]
    assert s.robot.joint6_window_deg == [-170.0, 170.0]
    assert s.camera.pose.translation == [0.29, 0.105, 0.92]
    assert camera_fx(s.camera) == pytest.approx(677, abs=1)
    assert isinstance(s.sticks, Explicit) and len(s.sticks.poses) == 11
    assert camera_table_fraction(s.camera) == 1.0


def test_empty_text_gives_the_built_in_defaults():
    s = load_scenario_text("")
    assert s == Scenario()


def test_the_fine_step_scenario_is_the_default_at_2_ms(default_scenario):
    from drake_bridge.paths import model_file
    s = load_scenario(model_file("scenarios/fine_step.yaml"))
    assert s.physics.time_step == 0.002
    s.physics.plant.time_step = default_scenario.physics.time_step
    assert s == default_scenario


def test_partial_scenario_keeps_defaults():
    s = load_scenario_text("physics: {plant: {time_step: 0.002}}\n")
    assert s.physics.time_step == 0.002
    assert s.physics.contact == "corner_spheres"
    assert s.camera.width == 640


@pytest.mark.parametrize("text, message", [
    ("camera:\n  widht: 3\n", "'camera.widht' is unknown"),
    ("colour: red\n", "'colour' is unknown"),
    ("camera: {width: wide}\n", "'camera.width' must be an integer"),
    ("physics: {plant: {time_step: fast}}\n", "'physics.plant.time_step' must be a number"),
    ("physics: {time_step: 0.002}\n", "'physics.time_step' is unknown; Physics has: contact, plant"),
    ("physics: {plant: {contact_model: hydroelastic}}\n",
     "'physics.plant.contact_model' follows 'physics.contact'"),
    ("physics: {plant: {use_sampled_output_ports: 3}}\n",
     "'physics.plant.use_sampled_output_ports' must be true or false"),
    ("robot: {joint6_window_deg: 170}\n", "'robot.joint6_window_deg' must be a list"),
    ("sticks: [1, 2]\n", "'sticks' must be tagged with one of !Explicit, !Random"),
    ("sticks: !Grid {poses: []}\n", "'sticks' must be tagged with one of !Explicit, !Random"),
    ("sticks: !Explicit {poses: [{x: 0.1, y: a}]}\n", "'sticks.poses[0].y' must be a number"),
    ("camera: {width: 8}\n", "'camera.width' = 8 px is out of range [16, 2048] px"),
    ("physics: {plant: {time_step: 0.5}}\n", "'physics.plant.time_step' = 0.5 s is out of range"),
    ("physics: {contact: soft}\n", "'physics.contact' = 'soft'; allowed: corner_spheres, hydroelastic"),
    ("robot: {joint6_window_deg: [100, 50]}\n", "'robot.joint6_window_deg[1]'"),
    ("robot: {home_q_deg: [0, 0, 0]}\n", "'robot.home_q_deg' needs 6 numbers, got 3"),
    ("suction: {stiffness: 50000}\n", "the suction hold is unstable"),
    ("suction: {release_time: 0.5}\n",
     "'suction.release_time' = 0.5 s is out of range [0, 0.25] s"),
    ("camera: [1, 2]\n", "'camera' must be a mapping"),
    ("physics: {time_step: 0.003\n", "not valid YAML"),
])
def test_bad_scenarios_name_the_field(text, message):
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(text)
    assert message in str(info.value)


def test_stick_off_the_table():
    with pytest.raises(ScenarioError, match=r"'sticks.poses\[1\]'.*off the table"):
        load_scenario_text("sticks: !Explicit {poses: [{x: 0.1, y: 0.0}, {x: 0.79, y: 0.0}]}\n")


def test_stick_on_the_base_plate():
    with pytest.raises(ScenarioError, match=r"'sticks.poses\[0\]'.*base plate"):
        load_scenario_text("sticks: !Explicit {poses: [{x: -0.1, y: 0.1}]}\n")


def test_overlapping_sticks():
    text = ("sticks: !Explicit {poses: [{x: 0.1, y: 0.0, yaw_deg: 0},"
            " {x: 0.12, y: 0.01, yaw_deg: 90}]}\n")
    with pytest.raises(ScenarioError, match=r"'sticks.poses\[1\]'.*overlaps stick \[0\]"):
        load_scenario_text(text)


def test_touching_but_not_overlapping_sticks_are_fine():
    # Side by side, 25 mm centre to centre: faces touch, no overlap.
    s = load_scenario_text("sticks: !Explicit {poses: [{x: 0.1, y: 0.0}, {x: 0.1, y: 0.0251}]}\n")
    assert len(stick_poses(s)) == 2


def test_camera_that_sees_nothing_of_the_table():
    with pytest.raises(ScenarioError, match="'camera.pose': the camera sees nothing of the table"):
        load_scenario_text("camera: {pose: {translation: [0.29, 0.1, 0.9], rpy_deg: [0, 0, 0]}}\n")
    with pytest.raises(ScenarioError, match="sees nothing"):
        load_scenario_text("camera: {pose: {translation: [5.0, 5.0, 0.9], rpy_deg: [180, 0, 0]}}\n")


def test_footprint_gap():
    a = StickPose(0.0, 0.0, 0.0)
    assert footprint_gap(a, StickPose(0.0, 0.035, 0.0)) == pytest.approx(0.010)
    assert footprint_gap(a, StickPose(0.085, 0.0, 0.0)) == pytest.approx(0.010)
    assert footprint_gap(a, StickPose(0.0, 0.0, 90.0)) < 0


def test_random_layout_is_seeded_spaced_and_clear_of_the_bridge_site():
    text = "sticks: !Random {count: 11, min_gap: 0.005}\nrandom_seed: 7\n"
    a = stick_poses(load_scenario_text(text))
    b = stick_poses(load_scenario_text(text))
    c = stick_poses(load_scenario_text(text.replace("seed: 7", "seed: 8")))
    assert a == b and a != c
    assert len(a) == 11
    rnd = Random()
    for i, p in enumerate(a):
        for q in a[:i]:
            assert footprint_gap(p, q) >= 0.005 - 1e-12
        x0, x1, y0, y1 = rnd.keep_out[0]
        assert not (x0 < p.x < x1 and y0 < p.y < y1)


def test_random_layout_that_cannot_fit():
    text = "sticks: !Random {count: 30, region: [0.05, 0.15, 0.0, 0.1]}\nrandom_seed: 1\n"
    scenario = load_scenario_text(text)   # the data is fine; sampling it is not
    with pytest.raises(ScenarioError, match="'sticks.count': could not place 30 sticks"):
        stick_poses(scenario)


def test_missing_file_is_a_scenario_error(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read scenario file"):
        load_scenario(tmp_path / "nope.yaml")


def test_lab_numbers():
    assert lab.STICK_LENGTH == pytest.approx(0.075)
    assert math.isclose(lab.BRIDGE_CENTRE_XY[0], 0.27) and math.isclose(lab.BRIDGE_CENTRE_XY[1], 0.26)


def test_stick_fits_where_the_scenario_checks_allow_a_stick(default_scenario):
    from drake_bridge.geometry import stick_fits
    from drake_bridge.scenario import StickPose

    markers = default_scenario.markers
    assert stick_fits(StickPose(0.20, 0.10, 30.0), markers)
    assert not stick_fits(StickPose(-0.05, 0.15, 0.0), markers)   # on the base plate
    assert not stick_fits(StickPose(0.79, 0.0, 0.0), markers)     # off the table
    m = markers[0]
    assert not stick_fits(StickPose(m[0] + 0.05, m[1], 0.0), markers)  # on a marker's margin


def test_an_untagged_layout_is_explicit_as_drake_reads_and_writes_it():
    """yaml_dump_typed leaves the first alternative of a variant untagged; the effective
    scenario written beside a report loads back equal."""
    from pydrake.common.yaml import yaml_dump_typed

    from drake_bridge.scenario import Explicit, load_scenario
    s = load_scenario_text("sticks: {poses: [{x: 0.1, y: -0.1, yaw_deg: 0}]}\n")
    assert isinstance(s.sticks, Explicit) and len(s.sticks.poses) == 1
    default = load_scenario()
    assert load_scenario_text(yaml_dump_typed(default)) == default


def test_disturbances_are_off_by_default_and_presets_say_every_number():
    from drake_bridge.lab import STICK_LENGTH
    from drake_bridge.scenario import (
        PRESETS,
        Disturbances,
        disturbance_values,
        disturbed_camera,
        stick_lengths,
        stick_mass_factors,
    )
    s = load_scenario_text("")
    assert all(v == 0 for v in disturbance_values(s.disturbances).values())
    assert disturbed_camera(s) is s.camera and (stick_mass_factors(s, 11) == 1).all()
    lab = load_scenario_text("disturbances: {preset: lab, camera_shift_mm: 5}\n")
    values = disturbance_values(lab.disturbances)
    assert values["camera_shift_mm"] == 5.0          # given: kept
    assert values["grasp_offset_mm"] == PRESETS["lab"]["grasp_offset_mm"]   # from the preset
    cam = disturbed_camera(lab)
    moved = np.subtract(cam.pose.translation, lab.camera.pose.translation)
    assert np.hypot(*moved[:2]) == pytest.approx(0.005) and moved[2] == 0
    tipped = np.subtract(cam.lens.tilt_deg, lab.camera.lens.tilt_deg)
    assert np.hypot(*tipped) == pytest.approx(values["camera_turn_deg"])
    assert cam.lens.noise_std == pytest.approx(lab.camera.lens.noise_std
                                               + values["extra_noise_std"])
    factors = stick_mass_factors(lab, 11)
    assert 0.5 <= factors.min() < 1 < factors.max() <= 1.5
    assert (stick_lengths(s, 11) == STICK_LENGTH).all()   # the nominal, exactly
    lengths_mm = 1000 * stick_lengths(lab, 11)
    sigma = values["stick_length_mm"]
    assert lengths_mm.std() > 0 and np.abs(lengths_mm - 75.0).max() <= 3 * sigma + 1e-9
    # Seeded: the same seed, the same bump; another seed, another.
    assert disturbed_camera(lab) == cam
    other = dataclasses.replace(lab, random_seed=1)
    assert disturbed_camera(other).pose.translation != cam.pose.translation
    assert Disturbances().preset == "none"


@pytest.mark.parametrize("text, message", [
    ("disturbances: {preset: wild}\n", "'disturbances.preset' = 'wild': must be one of none, lab"),
    ("disturbances: {grasp_offset_mm: -1}\n",
     "'disturbances.grasp_offset_mm' = -1 mm is out of range [0, 10] mm"),
    ("disturbances: {stick_length_mm: 4}\n",
     "'disturbances.stick_length_mm' = 4 mm is out of range [0, 3] mm"),
    ("disturbances: {camera_turn_deg: 9}\n",
     "'disturbances.camera_turn_deg' = 9 deg is out of range [0, 5] deg"),
    ("disturbances: {grasp: 1}\n", "'disturbances.grasp' is unknown"),
])
def test_a_bad_disturbance_is_one_line_naming_it(text, message):
    with pytest.raises(ScenarioError, match=re.escape(message)):
        load_scenario_text(text)
