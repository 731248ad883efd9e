"""The lab's pipelines build a short bridge to an outcome: a 3-stick bridge (two bottom
sticks, a top stick) built with the report's yaw method and planar calibration, closed and
open loop, stands, each placement within what the pipeline says it may be off."""

import pytest

from drake_bridge.design.bridge import BridgeDesign, Placement
from drake_bridge.perception.calibration import expected_position_error
from drake_bridge.task.build import BuildOptions, build

# The bottom sticks at +-45 mm: 15 mm apart, and the top stick's margin (half its overlap on
# each) 15 mm, the two equal against the lab calibration's ~16 mm expected error. At +-40
# mm they were 5 mm apart: the open loop's two bottom sticks, each off by the pipeline's
# error, landed one on the other's end (its relative error 4.5 mm), or not, by chance.
THREE = BridgeDesign("three", [Placement(1, 45.0), Placement(1, -45.0), Placement(2, 0.0)])
# The arm's own placement error on top of the pipeline's (robust + full: p95 0.6 mm).
ARM_MM = 1.0


@pytest.mark.parametrize("method, calibration, loop", [
    ("lab", "lab", "closed"), ("lab", "full", "closed"), ("lab", "lab", "open")])
def test_a_three_stick_bridge_stands_with_the_labs_pipeline(default_scenario, method,
                                                            calibration, loop, request):
    calib = request.getfixturevalue(f"{calibration}_calibration")
    report = build(default_scenario, THREE, options=BuildOptions(
        method=method, calibration=calibration, loop=loop))
    assert report.stands and report.levels == 2 and report.sticks_placed == 3
    assert (report.perception, report.loop) == (method, loop)
    bound = 1000 * expected_position_error(calib, method) + ARM_MM
    assert all(p["error_mm"] <= bound for p in report.placements), \
        [p["error_mm"] for p in report.placements]
    replans = [p.get("replan") for p in report.placements]
    assert all(r is not None and len(r["remaining_y_mm"]) == 3 - i
               for i, r in enumerate(replans))
    if loop == "closed":   # measured: the prefix it re-planned on grows by one each time
        assert [len(r["measured_prefix_y_mm"]) for r in replans] == [0, 1, 2]
    # The lab's calibration (16.2 mm expected error) regrasps in the closed loop: every
    # stick is put down at the one spot first and placed from there with the same turn,
    # so the three land with the same offset (within what the arm adds to it).
    regrasped = calibration == "lab" and loop == "closed"
    assert report.regrasp is regrasped
    kinds = [e["kind"] for e in report.events]
    assert kinds.count("regrasp") == (3 if regrasped else 0) and \
        kinds.count("regrasp_spot") == regrasped
    if regrasped:
        import numpy as np
        offsets = np.array([[p["achieved"]["x"] - p["target"]["x"],
                             p["achieved"]["y"] - p["target"]["y"]] for p in report.placements])
        assert np.ptp(1000 * offsets, axis=0).max() <= 2 * ARM_MM, offsets


def test_a_camera_bumped_after_its_calibration_is_found_by_the_markers(default_scenario,
                                                                       full_calibration):
    """The `lab` disturbances (the camera moved ~2 mm and tipped 0.3 deg after it was
    calibrated: every detection ~5 mm off, more than the full pipeline's 1.2 mm gate
    expects; and the cup sealing off-centre): the closed loop sees the markers shifted at
    its first frame, says so, corrects every detection, and the bridge stands."""
    import dataclasses
    import math

    from drake_bridge.scenario import PRESETS, Disturbances

    scenario = dataclasses.replace(default_scenario, random_seed=1,
                                   disturbances=Disturbances(preset="lab"))
    report = build(scenario, THREE)
    (moved,) = [e for e in report.events if e["kind"] == "camera_moved"]
    assert moved["data"]["markers"] >= 3
    assert math.hypot(*moved["data"]["shift_mm"]) > moved["data"]["chance_mm"]
    assert report.stands and report.sticks_placed == 3, report.outcome_line()
    # Each placement within the pipeline's error, the markers' residual after the shift
    # (measured 0.5-0.7 mm), and the grasp offset (3 sigma, both axes).
    grasp_mm = 3 * math.sqrt(2) * PRESETS["lab"]["grasp_offset_mm"]
    bound = 1000 * expected_position_error(full_calibration, "robust") + 1.0 + grasp_mm
    assert all(p["error_mm"] <= bound for p in report.placements), \
        [p["error_mm"] for p in report.placements]
