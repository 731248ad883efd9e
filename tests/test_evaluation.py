"""Scoring detections against truth."""

import math

import pytest

from drake_bridge.perception.detection import DetectedStick
from drake_bridge.perception.evaluation import score, yaw_error


def stick(x, y, yaw, resolved=True):
    return DetectedStick(x, y, 0.0125, yaw if resolved else math.nan, 1.0, (), resolved)


def test_yaw_error_wraps_over_a_full_turn_or_the_axis():
    assert yaw_error(179.0, -179.0) == pytest.approx(2.0)
    assert yaw_error(10.0, -170.0) == pytest.approx(180.0)
    assert yaw_error(10.0, -170.0, full_turn=False) == pytest.approx(0.0)


def test_score_matches_nearest_first_and_counts_missed_and_false():
    truth = [(0.0, 0.0, 0.0), (0.1, 0.0, 90.0), (0.2, 0.0, 45.0)]
    detected = [stick(0.0005, 0.0, 1.0), stick(0.1, 0.001, 88.0),
                stick(0.2, 0.0, 0.0, resolved=False), stick(0.5, 0.5, 0.0)]
    s = score(detected, truth)
    assert s.matched == [0, 1, -1]
    assert s.position_mm[0] == pytest.approx(0.5) and s.yaw_deg[1] == pytest.approx(2.0)
    assert s.missed == [2] and s.false == [3]
