"""The replay recorder: only what moves is keyed, a hold before a body starts again, and the
page opens on the bridge from the side."""

import base64
import re

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.trajectories import PiecewisePolynomial

from drake_bridge.robot import home_q
from drake_bridge.station import build_station
from drake_bridge.station.replay import CAMERA_IN_WORLD, TARGET_IN_WORLD
from drake_bridge.visualization import start_meshcat


@pytest.fixture
def recorded(default_scenario, allow_meshcat):
    """The station with the arm at rest for 1 s, joint 1 turning 0.3 rad over the next
    second, then at rest again until t = 3 s."""
    q = home_q(default_scenario)
    q_turned = q + np.array([0.3, 0, 0, 0, 0, 0])
    trajectory = PiecewisePolynomial.FirstOrderHold(
        [0.0, 1.0, 2.0, 3.0], np.stack([q, q, q_turned, q_turned], axis=1))
    meshcat = start_meshcat()
    diagram, station = build_station(default_scenario, meshcat)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    diagram.GetInputPort("trajectory").FixValue(context, trajectory)
    diagram.GetInputPort("suction_on").FixValue(context, [0.0])
    simulator.AdvanceTo(3.0)
    return meshcat, station.replay


def test_still_bodies_get_one_key_and_a_moving_one_its_motion(recorded):
    _, replay = recorded
    fps = replay.frames_per_second
    table = replay.key_frames["/drake/visualizer/lab_table/table"]
    assert table == [0]                          # never moves: the key at the start only
    wrist = replay.key_frames["/drake/visualizer/ur3/wrist_3_link"]
    assert wrist[0] == 0
    # At rest until t = 1 s: the next key holds the pose just before it starts (the player
    # interpolates between keys, and would otherwise drift it from t = 0).
    assert wrist[1] < fps * 1.0 + 2 and wrist[2] == wrist[1] + 1
    moving = [k for k in wrist if k > wrist[1]]
    assert moving == list(range(wrist[2], wrist[2] + len(moving)))  # every frame while moving
    # The arm settles within a few frames of t = 2 s; nothing is keyed after that.
    assert fps * 2.0 - 1 <= moving[-1] <= fps * 2.0 + 10
    assert replay.keys_written < len(replay.key_frames) * 3 * fps  # not every body, every frame


def test_the_page_holds_the_animation_and_opens_on_the_bridge_from_the_side(recorded, tmp_path):
    meshcat, replay = recorded
    html = replay.write_html(meshcat, tmp_path / "replay.html").read_text()
    assert 'src="http' not in html                 # nothing loads from the network
    commands = [base64.b64decode(c) for c in re.findall(r'base64,([^"]*)"', html)]
    assert any(c.startswith(b"\x83\xa4type\xadset_animation") for c in commands)
    camera = [c for c in commands if b"/Cameras/default/rotated/<object>" in c
              and b"position" in c]
    target = [c for c in commands if b"set_target" in c]
    assert camera and target
    # The view: from +x (the side of a bridge along world y), looking at the bridge.
    assert CAMERA_IN_WORLD[0] > TARGET_IN_WORLD[0] + 0.3
    assert abs(CAMERA_IN_WORLD[1] - TARGET_IN_WORLD[1]) < CAMERA_IN_WORLD[0] - TARGET_IN_WORLD[0]
