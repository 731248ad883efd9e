"""The planner's state machine on its faults: an empty pick (injected through the physics:
the cup is aimed beside the stick) and a stick out of reach."""

import re

from drake_bridge.design import get_design
from drake_bridge.design.bridge import BridgeDesign
from drake_bridge.scenario import load_scenario_text
from drake_bridge.task.build import BuildOptions, build
from drake_bridge.task.planner import PlannerConfig


def one_placement() -> BridgeDesign:
    d = get_design("lab")
    return BridgeDesign(d.name, d.placements[:1], d.home_xy)


def kinds(report):
    return [e["kind"] for e in report.events]


def test_an_empty_pick_is_retried_and_reported(default_scenario, full_calibration):
    options = BuildOptions(planner=PlannerConfig(inject_empty_pick=(0,)))
    report = build(default_scenario, one_placement(), options=options)
    assert kinds(report).count("empty_pick") == 1
    (event,) = [e for e in report.events if e["kind"] == "empty_pick"]
    assert event["placement"] == 0 and "holds nothing" in event["detail"]
    assert report.sticks_placed == 1 and report.placements[0]["error_mm"] < 3.0


def test_an_unreachable_stick_is_reported_and_another_is_used(full_calibration):
    # The stick nearest the target lies beyond the UR3's reach (0.62 m from its base).
    scenario = load_scenario_text("""
sticks: !Explicit
  poses:
    - {x: 0.45, y: 0.30, yaw_deg: 0}
    - {x: 0.06, y: -0.18, yaw_deg: 10}
""")
    report = build(scenario, one_placement())
    (event,) = [e for e in report.events if e["kind"] == "unreachable_stick"]
    assert re.search(r"stick at \(0\.45\d, 0\.30\d\) m", event["detail"])
    assert report.sticks_placed == 1 and report.stands


def test_a_build_without_a_usable_stick_stops_and_says_why(full_calibration):
    scenario = load_scenario_text("""
sticks: !Explicit
  poses:
    - {x: 0.45, y: 0.30, yaw_deg: 0}
""")
    report = build(scenario, one_placement())
    assert "no_stick" in kinds(report) and report.sticks_placed == 0
    assert not report.stands and report.stop_reason == "no stick left for placement 0"


def test_a_stick_that_twice_holds_nothing_is_skipped_for_another(full_calibration):
    scenario = load_scenario_text("""
sticks: !Explicit
  poses:
    - {x: 0.13, y: 0.46, yaw_deg: -20}
    - {x: 0.06, y: -0.18, yaw_deg: 10}
""")
    options = BuildOptions(planner=PlannerConfig(inject_empty_pick=(0,),
                                                 inject_empty_pick_count=2))
    report = build(scenario, one_placement(), options=options)
    assert kinds(report).count("empty_pick") == 2
    (skipped,) = [e for e in report.events if e["kind"] == "skipped_stick"]
    assert re.search(r"stick at \(0\.13\d, 0\.46\d\) m: 2 empty picks", skipped["detail"])
    assert report.sticks_placed == 1 and report.stands       # with the other stick
