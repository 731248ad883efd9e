"""The belief queries on their own: detections against what is built, no planner made."""

import numpy as np
import pytest

from drake_bridge import lab
from drake_bridge.design import get_design
from drake_bridge.perception.detection import DetectedStick
from drake_bridge.task.belief import (
    BeliefView,
    at_height,
    bridge_site,
    dropped_on_towers,
    fallen_from_towers,
    fallen_sticks,
    is_built,
    on_bridge,
    resting_level,
    yaw_trusted,
)
from drake_bridge.task.receding import MeasuredStick
from drake_bridge.task.state import BRIDGE_SITE_MARGIN, BUILT_MATCH, CARRIED_YAW

CAMERA = np.array([0.29, 0.10, 0.90])   # the default camera's centre, near enough
SITE = bridge_site(get_design("lab"))
VIEW = BeliefView(SITE, CAMERA, 0.001)


def seen(x, y, yaw=90.0, blocks=(0, 1, 2), resolved=True, reason=""):
    return DetectedStick(x, y, lab.STICK_HEIGHT / 2, yaw, 1.0, blocks, resolved, reason)


def seen_from_camera(x, y, level, yaw=90.0):
    """Where the camera sees (on the table-level plane) a stick whose top is at `level`."""
    top = level * lab.STICK_HEIGHT
    k = (lab.STICK_HEIGHT - CAMERA[2]) / (top - CAMERA[2])
    return seen(CAMERA[0] + k * (x - CAMERA[0]), CAMERA[1] + k * (y - CAMERA[1]), yaw)


def test_the_site_is_the_designs_footprint_and_its_margin():
    design = get_design("lab")
    ys = [t[1] for t in design.world_targets()]
    x0, x1, y0, y1 = SITE
    assert x1 - x0 == pytest.approx(lab.STICK_WIDTH + 2 * BRIDGE_SITE_MARGIN)
    assert y0 == pytest.approx(min(ys) - lab.STICK_LENGTH / 2 - BRIDGE_SITE_MARGIN)
    assert y1 == pytest.approx(max(ys) + lab.STICK_LENGTH / 2 + BRIDGE_SITE_MARGIN)


def test_a_detection_is_carried_along_its_ray_to_a_stacks_height():
    d = seen_from_camera(0.27, 0.40, level=4)
    assert at_height(VIEW, d, 4 * lab.STICK_HEIGHT) == pytest.approx((0.27, 0.40), abs=1e-9)
    assert at_height(BeliefView(SITE), d, 0.1) == (d.x, d.y)   # no camera: as seen


def test_a_built_stick_seen_again_is_built_and_a_stick_on_it_is_not():
    m = MeasuredStick(0, 3, 0.27, 0.40, 90.0)
    assert is_built(VIEW, seen_from_camera(0.27, 0.4005, 3), [m])
    # Seen whole 2 mm off, across the axis: a stick lying on the built one.
    assert not is_built(VIEW, seen_from_camera(0.27, 0.402, 3, yaw=0.0), [m])
    # Not seen whole (hidden by those above): near is enough.
    partly = seen_from_camera(0.27, 0.41, 3)
    partly = DetectedStick(partly.x, partly.y, partly.z, 90.0, 1.0, (0, 1))
    assert is_built(VIEW, partly, [m])
    assert on_bridge(VIEW, seen_from_camera(0.27, 0.40, 3), [m])
    assert not on_bridge(VIEW, seen(0.05, -0.1), [m])
    assert resting_level(VIEW, seen_from_camera(0.27, 0.40, 4), [m]) == 4


def test_a_fall_needs_a_built_stick_gone_and_a_stray_stick_beside_the_site():
    built = [MeasuredStick(0, 1, 0.27, 0.35, 90.0), MeasuredStick(1, 2, 0.27, 0.33, 90.0)]
    before = [(0.05, -0.1)]
    standing = [seen_from_camera(m.x, m.y, m.level) for m in built] + [seen(0.05, -0.1)]
    assert fallen_from_towers(VIEW, standing, built, before, ()) is None
    stray = seen(SITE[1] + 0.03, 0.33, 10.0)
    fell = [standing[0], stray, standing[2]]          # level 2 is gone, a stick beside
    lost, beside = fallen_from_towers(VIEW, fell, built, before, ())
    assert lost is built[1] and beside is stray
    assert fallen_sticks(VIEW, fell, built) == [built[1]]
    # The stray stick near where one was lost in the carry is that one, not a fall.
    assert fallen_from_towers(VIEW, fell, built, before, ((stray.x, stray.y),)) is None
    # Within BUILT_MATCH of a built stick, nothing stray.
    near = seen_from_camera(0.27, 0.33 + BUILT_MATCH / 2, 2)
    assert fallen_from_towers(VIEW, [standing[0], near], built, before, ()) is None


def test_a_stick_lost_in_the_carry_on_the_towers_is_found():
    built = [MeasuredStick(0, 1, 0.27, 0.35, 90.0)]
    on_top = seen_from_camera(0.27, 0.355, 2, yaw=0.0)
    assert dropped_on_towers(VIEW, [on_top], built, ((0.27, 0.36),)) == [on_top]
    assert dropped_on_towers(VIEW, [on_top], built, ()) == []


@pytest.mark.parametrize("yaw, reason, trusted", [
    (5.0, "", True), (40.0, "", False), (175.0, "", True), (60.0, CARRIED_YAW, True),
])
def test_a_yaw_is_trusted_near_the_x_axis_or_when_carried(yaw, reason, trusted):
    assert yaw_trusted(seen(0.1, 0.1, yaw, reason=reason), 18.0) is trusted
