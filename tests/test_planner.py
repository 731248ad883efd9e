"""The planner's state machine on its faults: an empty pick (injected through the physics:
the cup is aimed beside the stick), a stick dropped during the carry (injected: the vacuum
is cut halfway), a stick out of reach, and the faults the campaign found; and, on the
planner's decision alone (no simulation), a failed trajectory solve, a stick perception
could not resolve and a predicted collapse."""

import dataclasses
import math

import pytest
from planner_helpers import as_built, home_planner

from drake_bridge.design import get_design
from drake_bridge.design.bridge import BridgeDesign
from drake_bridge.scenario import load_scenario_text
from drake_bridge.task.build import BuildOptions, build
from drake_bridge.task.choose import observe_and_plan
from drake_bridge.task.faults import VacuumFaultSpec
from drake_bridge.task.measure import measure_last
from drake_bridge.task.state import CycleKind, Phase


def one_placement() -> BridgeDesign:
    d = get_design("lab")
    return BridgeDesign(d.name, d.placements[:1], d.centre_xy)


def kinds(report):
    return [e["kind"] for e in report.events]


def test_an_empty_pick_is_retried_and_reported(default_scenario, full_calibration):
    options = BuildOptions(faults=(VacuumFaultSpec("no_seal", 0),))
    report = build(default_scenario, one_placement(), options=options)
    assert kinds(report).count("empty_pick") == 1
    (event,) = [e for e in report.events if e["kind"] == "empty_pick"]
    assert event["placement"] == 1 and event["data"]["attempt"] == 1
    assert report.sticks_placed == 1 and report.placements[0]["error_mm"] < 3.0


def test_a_stick_dropped_during_the_carry_is_reported_and_the_placement_made_again(
        default_scenario, full_calibration):
    options = BuildOptions(faults=(VacuumFaultSpec("lost_mid_carry", 0),))
    report = build(default_scenario, one_placement(), options=options)
    (dropped,) = [e for e in report.events if e["kind"] == "dropped"]
    assert dropped["placement"] == 1 and len(dropped["data"]["cup_xy"]) == 2
    assert "empty_pick" not in kinds(report)    # the grip held before the vacuum went
    assert report.sticks_placed == 1 and report.placements[0]["error_mm"] < 3.0
    assert report.stands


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
    assert event["data"]["stick_xy"] == pytest.approx([0.45, 0.30], abs=0.01)
    assert report.sticks_placed == 1 and report.stands


def test_a_build_without_a_usable_stick_stops_and_says_why(full_calibration):
    scenario = load_scenario_text("""
sticks: !Explicit
  poses:
    - {x: 0.45, y: 0.30, yaw_deg: 0}
""")
    report = build(scenario, one_placement())
    assert "no_stick" in kinds(report) and report.sticks_placed == 0
    assert not report.stands and report.stop_reason == "no stick left for placement 1"


def test_a_stick_that_twice_holds_nothing_is_skipped_for_another(full_calibration):
    scenario = load_scenario_text("""
sticks: !Explicit
  poses:
    - {x: 0.13, y: 0.46, yaw_deg: -20}
    - {x: 0.06, y: -0.18, yaw_deg: 10}
""")
    options = BuildOptions(faults=(VacuumFaultSpec("no_seal", 0, count=2),))
    report = build(scenario, one_placement(), options=options)
    assert kinds(report).count("empty_pick") == 2
    (skipped,) = [e for e in report.events if e["kind"] == "skipped_stick"]
    assert skipped["data"]["stick_xy"] == pytest.approx([0.13, 0.46], abs=0.01)
    assert skipped["data"]["attempts"] == 2
    assert report.sticks_placed == 1 and report.stands       # with the other stick


def test_a_pick_that_would_fold_the_arm_into_itself_is_made_on_the_other_split(
        full_calibration):
    # Seed 0's stick near the base: the rule's split folds the wrist into the shoulder (the
    # arm stops short and seals 11 mm off centre); the planner turns the stick the other way.
    scenario = load_scenario_text("""
sticks: !Explicit
  poses:
    - {x: 0.0710, y: 0.2494, yaw_deg: 53.0}
""")
    report = build(scenario, one_placement())
    assert "off_centre_grip" not in kinds(report) and "plan_failed" not in kinds(report)
    assert report.sticks_placed == 1 and report.placements[0]["error_mm"] < 3.0


def _planner_state(default_scenario, detections_xy, position_error=0.0, resolved=True):
    """A planner whose last placement (4: level 3 of the +y tower, y = 0.328 m) was released
    at its target over placements 0 and 2 (levels 1 and 2: 0.343 and 0.338 m), with one
    frame of detections (no camera parallax: the planner is given no camera centre)."""
    from drake_bridge.perception.detection import DetectedStick
    from drake_bridge.perception.system import Detections
    from drake_bridge.robot import home_q
    from drake_bridge.station.arm_controller import hold_trajectory
    from drake_bridge.task.planner import BridgePlanner
    from drake_bridge.task.receding import MeasuredStick
    from drake_bridge.task.state import Cycle, PlacementRecord, PlannerConfig, TaskState

    design = get_design("lab")
    planner = BridgePlanner(default_scenario, design,
                            config=PlannerConfig(position_error=position_error))
    q_home = home_q(default_scenario)
    x, y, z, yaw = design.world_targets()[4]
    record = PlacementRecord(placement=4, level=3, design_xyz_yaw_rad=(x, y, z, yaw),
                             target_xyz_yaw_rad=(x, y, z, yaw), shift_mm=0.0,
                             predicted_margin_mm=9.0, released_xyz_yaw_deg=(x, y, z, 90.0))
    built = (MeasuredStick(0, 1, 0.27, 0.343, 90.0), MeasuredStick(2, 2, 0.27, 0.338, 90.0))
    state = TaskState(Phase.OBSERVE, hold_trajectory(q_home), next_placement=4,
                      cycle=Cycle(4, (0.1, 0.3), (0.1, 0.3), 1.0, 2.0, 3.0),
                      built=built, records=(record,))
    frame = Detections(10.0, 1, tuple(
        DetectedStick(px, py, 0.025, 90.0, 0.9, blocks=(0, 1, 2)) if resolved else
        DetectedStick(px, py, 0.025, math.nan, 0.0, resolved=False,
                      reason="the report's arcsin ratio is above 1")
        for px, py in detections_xy))
    return planner, state, frame


def test_a_stick_seen_where_it_was_released_is_measured(default_scenario):
    planner, state, frame = _planner_state(default_scenario, [(0.2705, 0.3285)])
    s = measure_last(planner.context, state, frame, 10.0)
    assert s.next_placement == 5 and s.built[-1].placement == 4
    assert abs(s.built[-1].y - 0.3285) < 1e-9 and s.records[-1].measured is not None


def test_the_release_gate_follows_the_pipelines_expected_error(default_scenario):
    # Seen 9 mm from where it was released: beyond the gate of a pipeline that sees within
    # 1 mm (6 mm landing + 1 mm), inside that of one that may be 12 mm off (the lab's
    # calibration: 18 mm).
    for error, found in ((0.001, False), (0.012, True)):
        planner, state, frame = _planner_state(default_scenario, [(0.279, 0.328)], error)
        s = measure_last(planner.context, state, frame, 10.0)
        assert (s.next_placement == 5) is found
        if not found:
            assert s.events[-1].data["gate_mm"] == pytest.approx(7.0, abs=0.5)


def test_a_placed_stick_seen_but_not_resolved_is_measured_at_its_release_yaw(
        default_scenario):
    # The report's arcsin gives no yaw for a stick along the bridge axis: where it lies is
    # still measured, and its yaw is the one it was released at.
    planner, state, frame = _planner_state(default_scenario, [(0.2705, 0.3285)],
                                           resolved=False)
    s = measure_last(planner.context, state, frame, 10.0)
    assert s.next_placement == 5 and abs(s.built[-1].y - 0.3285) < 1e-9
    assert s.built[-1].yaw_deg == pytest.approx(math.degrees(state.records[-1]
                                                             .target_xyz_yaw_rad[3]))


@pytest.mark.parametrize("position_error", [0.0, 0.012])
def test_a_stick_that_fell_off_the_tower_is_placed_again_once(default_scenario,
                                                              position_error):
    # Nothing where the stick was released; the level-2 stick is seen whole where it was
    # built (measured in a seeded build: the cup had sealed 11 mm off centre, the stick fell
    # off, and the uncovered stick below was taken for it, 12 mm off). A gate wide enough
    # to reach it (a pipeline that may be 12 mm off) does not take it for the new one.
    planner, state, frame = _planner_state(default_scenario, [(0.27, 0.338)],
                                           position_error)
    s = measure_last(planner.context, state, frame, 10.0)
    assert [e.kind for e in s.events] == ["placement_fell"]
    assert s.phase is Phase.OBSERVE and s.next_placement == 4 and s.records == ()
    assert len(s.built) == 2 and s.cycle is None
    again = measure_last(planner.context,
        dataclasses.replace(s, cycle=state.cycle, records=state.records), frame, 20.0)
    assert [e.kind for e in again.events][-1] == "placement_not_seen"
    assert again.phase is Phase.SETTLE


def test_a_new_stick_seen_near_the_one_below_is_not_taken_for_it(default_scenario):
    # The lab's pipeline (a 12 mm expected error: an 18 mm gate): the new stick landed
    # 11.8 mm from its release, on the level-2 stick, and is seen 1.8 mm from where that one
    # was measured (measured in lab + lab builds: 1.7-2.6 mm). A stick seen whole again
    # is within its detection's repeatability (1 mm): this one is the new stick.
    planner, state, frame = _planner_state(default_scenario, [(0.27, 0.3398)], 0.012)
    s = measure_last(planner.context, state, frame, 10.0)
    assert s.next_placement == 5 and abs(s.built[-1].y - 0.3398) < 1e-9
    assert [e.kind for e in s.events] == []


def test_a_detection_near_a_covered_stick_is_not_that_stick(default_scenario):
    # 1.5 mm from where the level-1 stick was measured, but the level-2 stick lies on it:
    # it cannot be seen whole, so the detection is the new stick (16.5 mm from its release,
    # inside the lab pipeline's gate).
    planner, state, frame = _planner_state(default_scenario, [(0.27, 0.3445)], 0.012)
    s = measure_last(planner.context, state, frame, 10.0)
    assert s.next_placement == 5 and abs(s.built[-1].y - 0.3445) < 1e-9


def test_a_stick_no_split_can_place_is_turned_where_it_lies_first(full_calibration):
    # From yaw 90 deg no split turns this stick onto placement 0 within the joint limits
    # (the IK branch flips on a straight segment); turned where it lies, it places.
    scenario = load_scenario_text("""
sticks: !Explicit
  poses:
    - {x: 0.3376, y: -0.1395, yaw_deg: 90.0}
""")
    report = build(scenario, one_placement())
    (turn,) = [e for e in report.events if e["kind"] == "turned_stick"]
    assert turn["data"]["stick_xy"] == pytest.approx([0.338, -0.14], abs=0.01)
    assert abs(turn["data"]["yaw_deg"] - 90.0) <= 1.5
    assert abs(turn["data"]["turn_deg"]) in (45.0, 90.0, 135.0)
    assert report.sticks_placed == 1 and report.placements[0]["error_mm"] < 3.0
    assert report.stands


def _plan_from(default_scenario, design_name, detections, next_placement=0, built=(),
               turned=(), dropped_at=(), config=None, seen_before=(), rebuilds=0,
               cycle=None):
    """The planner's decision (no simulation) at home with one frame of detections (after
    `cycle`, if given)."""
    from drake_bridge.perception.system import Detections
    from drake_bridge.station.arm_controller import hold_trajectory
    from drake_bridge.task.state import TaskState

    planner, q_home = home_planner(default_scenario, get_design(design_name), config)
    state = TaskState(Phase.OBSERVE, hold_trajectory(q_home), next_placement=next_placement,
                      built=tuple(built), turned=tuple(turned), dropped_at=tuple(dropped_at),
                      seen_before=tuple(seen_before), rebuilds=rebuilds, cycle=cycle)
    return observe_and_plan(planner.context, state, Detections(1.0, 1, tuple(detections)), q_home,
                                     1.0)


def test_a_failed_trajectory_solve_is_reported_and_the_stick_turned_first(default_scenario):
    # Seed 0's stick: every split's pick makes the IK branch flip on a straight segment.
    from drake_bridge.perception.detection import DetectedStick
    s = _plan_from(default_scenario, "lab", [DetectedStick(0.3376, -0.1395, 0.0125, 82.45, 1.0)])
    assert [e.kind for e in s.events] == ["plan_failed", "turned_stick"]
    failed = s.events[0]
    assert failed.placement == 0
    assert failed.data["stick_xy"] == pytest.approx([0.3376, -0.1395])
    assert {f["kind"] for f in failed.data["failures"]} == {"move"}
    assert any("IK branch changes along a straight segment" in f["message"]
               for f in failed.data["failures"])
    assert s.phase is Phase.EXECUTE and s.cycle.kind == CycleKind.TURN


def test_a_stick_perception_could_not_resolve_is_reported_and_not_picked(default_scenario):
    from drake_bridge.perception.detection import DetectedStick
    # The unresolved one lies nearer placement 0; the planner must take the other.
    unresolved = DetectedStick(0.25, -0.10, 0.0125, math.nan, 0.0, (), False,
                               "no yellow or green block fits this purple block")
    usable = DetectedStick(0.06, -0.18, 0.0125, 10.0, 1.0)
    s = _plan_from(default_scenario, "lab", [unresolved, usable])
    (event,) = [e for e in s.events if e.kind == "unresolved_stick"]
    assert event.data == {"stick_xy": [0.25, -0.10], "turned": False,
                          "reason": "no yellow or green block fits this purple block"}
    assert s.phase is Phase.EXECUTE and s.cycle.stick_xy == (0.06, -0.18)


def test_a_predicted_collapse_stops_the_build_and_says_so(default_scenario):
    from drake_bridge.perception.detection import DetectedStick
    # Both level-2 sticks 30 mm out, their centres 12 mm from level 1's outer ends: no
    # completion the re-optimizer finds keeps the towers up (18 mm out, one does).
    built = as_built(get_design("lab"), [0.0, 0.0, 30.0, -30.0])
    s = _plan_from(default_scenario, "lab", [DetectedStick(0.06, -0.18, 0.0125, 10.0, 1.0)],
                   next_placement=4, built=built)
    (event,) = [e for e in s.events if e.kind == "predicted_collapse"]
    assert event.placement == 4 and event.data["margin_mm"] < 0
    assert s.phase is Phase.SETTLE and s.stop_reason == "predicted collapse"
    assert s.cycle is None                    # nothing more is planned


def test_a_turned_stick_that_lands_where_no_split_places_it_is_turned_again_once(
        default_scenario):
    # Optimal seed 24 at 2 ms: the last stick, turned +90 deg where it lay, landed at
    # 177.3 deg, where every split's IK branch flips (177.0 and 178.0 deg plan).
    from drake_bridge.perception.detection import DetectedStick
    built = as_built(get_design("optimal"), [0.0] * 10)
    seen = [DetectedStick(0.31903, -0.15968, 0.0125, 177.29, 0.76)]
    once = [((0.31896, -0.15941),)]
    s = _plan_from(default_scenario, "optimal", seen, next_placement=10, built=built,
                   turned=once)
    assert [e.kind for e in s.events] == ["plan_failed", "turned_stick"]
    assert s.events[1].data["yaw_deg"] == pytest.approx(177.29)
    assert s.phase is Phase.EXECUTE and s.cycle.kind == CycleKind.TURN and len(s.turned) == 2
    twice = _plan_from(default_scenario, "optimal", seen, next_placement=10, built=built,
                       turned=once * 2)
    assert [e.kind for e in twice.events] == ["plan_failed", "no_stick"]
    assert twice.stop_reason == "no stick left for placement 11"


def test_a_stick_dropped_onto_the_towers_is_picked_off_and_used(default_scenario,
                                                                full_calibration):
    """The vacuum fails 5 cm over placement 3's target (level 2 of the -y tower): the stick
    lands on that tower's level-1 stick, aligned with it and ~5 mm off. It used to be taken
    for the built stick and the next one stacked on it; now it is seen as no built stick,
    picked off at its resting level, put down on the table and then placed."""
    d = get_design("lab")
    design = BridgeDesign(d.name, d.placements[:4], d.centre_xy)
    options = BuildOptions(faults=(VacuumFaultSpec("lost_over_target", 3),))
    report = build(default_scenario, design, options=options)
    assert kinds(report).count("dropped") == 1
    (off,) = [e for e in report.events if e["kind"] == "stick_off_bridge"]
    assert off["placement"] == 4 and off["data"]["level"] == 2
    assert "stick_on_bridge" not in kinds(report)
    assert report.stands and report.sticks_placed == 4 and report.levels == 2
    assert max(p["error_mm"] for p in report.placements) < 3.0


def test_a_stick_on_the_towers_not_seen_whole_is_reported_and_the_build_stops(
        default_scenario):
    """After a drop over the bridge, a stick on the towers that perception cannot resolve
    (tilted across a tower: no yaw) is no built stick, and its pose is not known well
    enough to pick it off: the build stops before stacking onto it, and says so."""
    from drake_bridge.perception.detection import DetectedStick
    design = get_design("lab")
    built = as_built(design, [0.0, 0.0, 0.0])
    x, y = built[1].x, built[1].y
    lying = DetectedStick(x + 0.012, y + 0.03, 0.0125, math.nan, 0.0, (3,), False,
                          "no yellow or green block fits this purple block")
    s = _plan_from(default_scenario, "lab", [lying], next_placement=3, built=built,
                   dropped_at=((x, y + 0.02),))
    (event,) = [e for e in s.events if e.kind == "stick_on_bridge"]
    assert event.placement == 3 and event.data["tries"] == 0
    assert s.phase is Phase.SETTLE and s.stop_reason == "a dropped stick lies on the built towers"
    # With no drop near it, the same detection is not taken for a lost stick.
    s = _plan_from(default_scenario, "lab", [lying], next_placement=3, built=built)
    assert "stick_on_bridge" not in [e.kind for e in s.events]


def test_a_stick_the_reports_arcsin_gives_no_yaw_is_turned_when_no_other_is_left(
        default_scenario):
    from drake_bridge.perception.detection import ARCSIN_NO_YAW, DetectedStick
    # Only one stick, along the world y axis: the lab's method sees its blocks but gives it
    # no yaw. It is picked at its centre and put back turned 90 deg (within 45 deg of x,
    # where the arcsin works), to be seen again.
    unyawed = DetectedStick(0.06, -0.18, 0.0125, math.nan, 0.0, (3, 4), False, ARCSIN_NO_YAW)
    s = _plan_from(default_scenario, "lab", [unyawed])
    assert s.phase is Phase.EXECUTE and s.cycle.kind == "turn"
    assert s.cycle.stick_xy == (0.06, -0.18) and s.turned == (((0.06, -0.18),),)
    (turn,) = [e for e in s.events if e.kind == "turned_stick"]
    assert turn.data["turn_deg"] == 90.0 and turn.data["put_xy"] == [0.06, -0.18]
    yaws = [math.degrees(math.atan2(w.X_WT[1, 0], w.X_WT[0, 0])) for w in s.sent[-1].move.waypoints
            if w.label in ("pick", "place")]
    assert abs((yaws[1] - yaws[0] + 180.0) % 360.0 - 180.0) == pytest.approx(90.0, abs=0.5)
    # 50 mm from another stick of unknown yaw (itself unusable), which the turn could sweep
    # into: it is not turned there but carried to the nearest spot clear of every footprint
    # either may have (their discs), off the bridge's site, and put down turned there.
    neighbour = DetectedStick(0.06, -0.13, 0.0125, math.nan, 0.0, (), False,
                              "no yellow or green block fits this purple block")
    s = _plan_from(default_scenario, "lab", [unyawed, neighbour])
    (turn,) = [e for e in s.events if e.kind == "turned_stick"]
    assert turn.data["turn_deg"] == 90.0 and turn.data["put_xy"] != [0.06, -0.18]
    assert s.phase is Phase.EXECUTE and s.cycle.kind == "turn"
    assert s.cycle.pick_xy == (0.06, -0.18) and len(s.turned) == 1   # one turn, two places
    (lay, put), = s.turned
    assert lay == (0.06, -0.18)
    reach = math.hypot(0.075, 0.025) / 2
    assert math.hypot(put[0] - 0.06, put[1] + 0.13) >= 2 * reach
    place = [w for w in s.sent[-1].move.waypoints if w.label == "place"][0]
    assert place.X_WT[:2, 3] == pytest.approx(put, abs=1e-6)
    # Carried once, it is not carried again: seen unyawed where it was put (next to another
    # of unknown yaw), no stick is left.
    again = dataclasses.replace(unyawed, x=put[0], y=put[1])
    close = dataclasses.replace(neighbour, x=put[0], y=put[1] + 0.05)
    s2 = _plan_from(default_scenario, "lab", [again, close], turned=s.turned)
    assert s2.events[-1].kind == "no_stick"


def test_a_stick_turned_from_a_yaw_it_was_read_at_is_taken_at_the_yaw_it_was_turned_to(
        default_scenario):
    """Lab + lab seed 0: a stick read at -1 deg, turned +90 deg where it lay (no split
    placed it), had no yaw from the report's arcsin at 89 and went through its blind turns
    to 134, 224 and 314 deg (the arcsin's edge every time)."""
    from drake_bridge.perception.detection import (
        ARCSIN_NO_YAW,
        YAW_TRUSTED_DEG,
        DetectedStick,
    )
    from drake_bridge.task.state import Cycle, PlannerConfig

    lab_method = PlannerConfig(yaw_trusted_deg=YAW_TRUSTED_DEG["lab"])
    xy = (0.06, -0.18)
    turn = Cycle(0, xy, xy, 0.5, 0.6, 0.9, kind="turn", yaw_after_deg=89.0, yaw_known=True)
    unyawed = DetectedStick(*xy, 0.0125, math.nan, 0.0, (3, 4), False, ARCSIN_NO_YAW)
    s = _plan_from(default_scenario, "lab", [unyawed], config=lab_method, cycle=turn,
                   turned=((xy,),))
    (carried,) = [e for e in s.events if e.kind == "carried_yaw"]
    assert carried.data["read_yaw_deg"] is None and carried.data["yaw_deg"] == 89.0
    assert s.phase is Phase.EXECUTE and s.cycle.kind == "place"   # placed from 89 deg
    # So is one read where the method is biased (it would be turned to the x axis).
    biased = DetectedStick(*xy, 0.0125, 66.0, 1.0)
    s = _plan_from(default_scenario, "lab", [biased], config=lab_method, cycle=turn,
                   turned=((xy,),))
    assert [e for e in s.events if e.kind == "carried_yaw"][0].data["read_yaw_deg"] == 66.0
    assert s.cycle.kind == "place" and not [e for e in s.events if e.kind == "aligned_stick"]
    # A turn from a yaw not known (a blind turn, an aligning turn) carries nothing: the
    # stick is turned blind again; and a stick elsewhere is not the turned one.
    for c, d in ((dataclasses.replace(turn, yaw_known=False), unyawed),
                 (turn, dataclasses.replace(unyawed, x=0.20))):
        s = _plan_from(default_scenario, "lab", [d], config=lab_method, cycle=c,
                       turned=((xy,),))
        assert not [e for e in s.events if e.kind == "carried_yaw"]
        assert s.cycle.kind == "turn"


def test_a_short_carry_counts_as_one_turn(default_scenario):
    """Lab + lab seed 9: a stick carried 11 mm and put down turned, still without a yaw,
    was seen within SAME_STICK of both where it lay and where it was put, counted as turned
    twice (MAX_TURNS) and never turned again: the build ran out of sticks for its top one.
    A turn counts once; turned once, it is turned again where it lies: by 45 deg (a stick
    a 90 deg turn left unread lies on the arcsin's 45 deg edge: seed 9's at 44.4 deg, then,
    turned 90 deg again, at 134.4), then by 90 deg, then no more."""
    from types import SimpleNamespace

    from drake_bridge.perception.detection import ARCSIN_NO_YAW, DetectedStick
    from drake_bridge.task.state import SAME_STICK, times_turned
    lay, put = (0.06, -0.18), (0.071, -0.18)
    assert math.dist(lay, put) < SAME_STICK
    carried = SimpleNamespace(turned=((lay, put),))
    assert times_turned(carried, (0.07, -0.179)) == 1
    assert times_turned(SimpleNamespace(turned=((lay, put), (put,))), put) == 2
    assert times_turned(carried, (0.2, 0.1)) == 0
    seen = DetectedStick(0.07, -0.179, 0.0125, math.nan, 0.0, (3, 4), False, ARCSIN_NO_YAW)
    s = _plan_from(default_scenario, "lab", [seen], turned=carried.turned)
    (turn,) = [e for e in s.events if e.kind == "turned_stick"]
    assert turn.data["turn_deg"] == 45.0 and turn.data["put_xy"] == [seen.x, seen.y]
    assert times_turned(s, put) == 2
    assert _turn_about_z_deg(s) == pytest.approx(45.0, abs=1.0)
    s = _plan_from(default_scenario, "lab", [seen], turned=s.turned)
    (turn,) = [e for e in s.events if e.kind == "turned_stick"]
    assert turn.data["turn_deg"] == 90.0 and turn.data["put_xy"] == [seen.x, seen.y]
    assert times_turned(s, put) == 3
    assert _turn_about_z_deg(s) == pytest.approx(90.0, abs=1.0)
    s = _plan_from(default_scenario, "lab", [seen], turned=s.turned)
    assert not [e for e in s.events if e.kind == "turned_stick"]
    assert s.events[-1].kind == "no_stick"


def _turn_about_z_deg(s) -> float:
    """How far the cup turns about the vertical between the pick and the put-down of the
    last move sent (deg, 0-180)."""
    wp = {w.label: w.X_WT for w in s.sent[-1].move.waypoints}
    pick, put = wp["pick"], wp["place"]
    R = pick[:3, :3].T @ put[:3, :3]
    return abs(math.degrees(math.atan2(R[1, 0], R[0, 0])))


def test_a_stick_on_top_seen_where_the_one_below_was_measured_is_the_new_one(
        default_scenario):
    # Measured (optimal seed 2): a level's offset equal to the camera's parallax over one
    # level puts the new stick, carried to the level below, where that one was measured;
    # it hides it, and it lies where it was released: it is the new one.
    from drake_bridge.task.receding import MeasuredStick

    planner, state, frame = _planner_state(default_scenario, [(0.2705, 0.3285)])
    state = dataclasses.replace(state, built=(MeasuredStick(0, 1, 0.27, 0.343, 90.0),
                                              MeasuredStick(2, 2, 0.2705, 0.3287, 90.0)))
    s = measure_last(planner.context, state, frame, 10.0)
    assert s.next_placement == 5 and abs(s.built[-1].y - 0.3285) < 1e-9


def test_a_stick_read_where_the_lab_yaw_is_biased_is_turned_to_read_true_first(
        default_scenario):
    from drake_bridge.perception.detection import YAW_TRUSTED_DEG, DetectedStick
    from drake_bridge.task.state import PlannerConfig

    # The report's arcsin reads 57 deg for a stick at 40: the closed loop does not place
    # it from that reading; it turns it -57 deg where it lies (to -17, read -18) first.
    # A stick read at 10 deg is placed as read.
    lab_method = PlannerConfig(yaw_trusted_deg=YAW_TRUSTED_DEG["lab"])
    far = DetectedStick(0.06, -0.18, 0.0125, 57.0, 1.0)
    s = _plan_from(default_scenario, "lab", [far], config=lab_method)
    (event,) = [e for e in s.events if e.kind == "aligned_stick"]
    assert event.data["yaw_deg"] == 57.0 and event.data["turn_deg"] == -57.0
    assert s.cycle.kind == "turn" and abs(s.cycle.yaw_after_deg) < 1e-9
    near = DetectedStick(0.06, -0.18, 0.0125, 10.0, 1.0)
    s = _plan_from(default_scenario, "lab", [near], config=lab_method)
    assert s.cycle.kind == "place" and not [e for e in s.events if e.kind == "aligned_stick"]
    # The robust method's yaw is trusted everywhere: placed as read.
    s = _plan_from(default_scenario, "lab", [far])
    assert s.cycle.kind == "place"


def test_a_biased_stick_too_near_another_to_turn_is_turned_at_a_free_spot(default_scenario):
    from drake_bridge.perception.detection import YAW_TRUSTED_DEG, DetectedStick
    from drake_bridge.task.state import PlannerConfig

    # Lab + lab seed 12: the stick read -64 deg at (0.121, 0.348) m lies 46 mm from one
    # read -36 deg: turned to the x axis where it lies, it would hit it. Placed as read it
    # landed 26 deg off on level 2; it is carried to a free spot and turned there instead.
    lab_method = PlannerConfig(yaw_trusted_deg=YAW_TRUSTED_DEG["lab"])
    crowded = DetectedStick(0.121, 0.348, 0.0125, -64.3, 1.0)
    beside = DetectedStick(0.079, 0.329, 0.0125, -35.9, 1.0)
    s = _plan_from(default_scenario, "lab", [crowded, beside], config=lab_method)
    assert s.cycle.kind == "turn" and abs(s.cycle.yaw_after_deg) < 1e-9
    (event,) = [e for e in s.events if e.kind == "aligned_stick"]
    assert event.data["yaw_deg"] == -64.3
    (lay, put), = s.turned
    assert lay == (0.121, 0.348) and put != lay
    assert event.data["put_xy"] == list(put)
    # Where it is put, every yaw it may have after the turn keeps clear of the other.
    from drake_bridge.geometry import footprint_gap
    from drake_bridge.scenario import StickPose
    from drake_bridge.task.state import TURN_CLEARANCE
    assert min(footprint_gap(StickPose(*put, a), StickPose(0.079, 0.329, -35.9))
               for a in (-20.0, -10.0, 0.0, 10.0, 20.0)) >= TURN_CLEARANCE
    assert min(footprint_gap(StickPose(*lay, a), StickPose(0.079, 0.329, -35.9))
               for a in (-20.0, -10.0, 0.0, 10.0, 20.0)) < TURN_CLEARANCE


def test_a_stick_no_turn_plans_for_is_reported_with_why(default_scenario, monkeypatch):
    """Optimal lab + lab seed 15 ended `no_stick` at its top stick with no word of why: its
    last stick, without a yaw, could be turned at none of 9 spots. Now a turn_failed event
    gives the spots tried and one split per kind of failure."""
    import drake_bridge.motion.placement as placement
    from drake_bridge.motion.primitives import PlanningError
    from drake_bridge.perception.detection import (
        ARCSIN_NO_YAW,
        YAW_TRUSTED_DEG,
        DetectedStick,
    )
    from drake_bridge.task.state import PlannerConfig

    def blocked(*args, **kwargs):
        raise PlanningError("the arm's wrist_3_link comes within 1.0 mm of the test's wall")

    monkeypatch.setattr(placement, "rotate_and_move", blocked)
    unyawed = DetectedStick(0.221, -0.051, 0.0125, math.nan, 0.0, resolved=False,
                            reason=ARCSIN_NO_YAW)
    s = _plan_from(default_scenario, "lab", [unyawed],
                   config=PlannerConfig(yaw_trusted_deg=YAW_TRUSTED_DEG["lab"]))
    assert [e.kind for e in s.events] == ["unresolved_stick", "turn_failed", "no_stick"]
    failed = s.events[1].data
    assert failed["stick_xy"] == [0.221, -0.051]
    assert failed["spots"] > 1 and failed["splits"] >= failed["spots"]
    # the splits all fail alike, at every spot: one kind, one split of it quoted
    assert failed["failure_kinds"] == ["move"]
    assert s.events[1].detail.count("the test's wall") == 1


def test_the_top_stick_from_beyond_the_bridge_is_reached_over_it(default_scenario):
    """Optimal seed 10 (robust + full, either loop) stopped `no_stick` at its top stick: the
    joint-space transit from home to the stick at (0.142, -0.116) m took the empty cup
    within 6.7 mm of the -y tower's level-5 stick (needs 10 mm). The transit now goes over
    it at the carry height, then down to the pick."""
    from planner_helpers import as_built

    from drake_bridge.design import get_design
    from drake_bridge.perception.detection import DetectedStick

    design = get_design("optimal")
    s = _plan_from(default_scenario, "optimal",
                   [DetectedStick(0.142, -0.116, 0.0125, -15.47, 1.0)], next_placement=10,
                   built=as_built(design, [0.0] * 10))
    assert s.cycle.kind == "place" and not [e for e in s.events if e.kind == "plan_failed"]
    labels = [w.label for w in s.sent[-1].move.waypoints]
    assert labels[:3] == ["start", "over_built", "above_pick"]


def test_a_split_that_could_not_be_timed_is_a_retry_event(default_scenario, monkeypatch):
    """TOPPRA's failure on the first split is not an ERROR on the terminal but an event
    naming the split, and the next split is planned."""
    from planner_helpers import untime_the_first_split

    from drake_bridge.perception.detection import DetectedStick

    untime_the_first_split(monkeypatch)
    s = _plan_from(default_scenario, "lab", [DetectedStick(0.06, -0.18, 0.0125, 10.0, 1.0)])
    (event,) = [e for e in s.events if e.kind == "split_retried"]
    assert event.placement == 0
    (failure,) = event.data["failures"]
    assert failure["kind"] == "move" and failure["turn_deg"] != event.data["turn_deg"]
    assert failure["message"] == "TOPPRA found no timing within the joint limits"
    assert s.phase is Phase.EXECUTE


def test_the_replans_word_on_a_placement_is_said_once_across_retries(default_scenario):
    """A placement planned again (another stick, a stick turned first) plans from the same
    completion: no_robust_completion and replanned are said the first time only."""
    import dataclasses

    from drake_bridge.perception.detection import DetectedStick
    from drake_bridge.perception.system import Detections
    from drake_bridge.station.arm_controller import hold_trajectory
    from drake_bridge.task.state import PlannerConfig, TaskState

    # The lab pipeline's 16.2 mm: more than the lab design's top stages keep.
    config = PlannerConfig(position_error=0.0162)
    design = get_design("lab")
    planner, q_home = home_planner(default_scenario, design, config)
    built = as_built(design, [0.0] * 8)
    state = TaskState(Phase.OBSERVE, hold_trajectory(q_home), next_placement=8,
                      built=tuple(built))
    frame = Detections(1.0, 1, (DetectedStick(0.06, -0.18, 0.0125, 10.0, 1.0),))
    first = observe_and_plan(planner.context, state, frame, q_home, 1.0)
    kinds = [e.kind for e in first.events]
    assert kinds.count("no_robust_completion") == 1
    again = observe_and_plan(planner.context,
                             dataclasses.replace(first, phase=Phase.OBSERVE, cycle=None),
                             frame, q_home, 2.0)
    assert [e.kind for e in again.events].count("no_robust_completion") == 1
    assert [e.kind for e in again.events].count("replanned") == kinds.count("replanned")


def test_towers_that_lost_a_stick_since_the_last_frame_are_rebuilt_once(default_scenario):
    # The lab design's two bottom sticks are built; in this frame the +y one is gone and a
    # stick lies on the table 40 mm across the axis from it, where none lay in the last
    # frame: the towers fell. The first time, the build goes on from the fallen stick's
    # placement around the one still standing; a second time, it stops instead of placing
    # on them.
    from drake_bridge.perception.detection import DetectedStick
    from drake_bridge.task.receding import MeasuredStick

    built = (MeasuredStick(0, 1, 0.27, 0.343, 90.0), MeasuredStick(1, 1, 0.27, 0.177, 90.0))
    other = DetectedStick(0.27, 0.177, 0.0125, 90.0, 1.0, (0, 1, 2))
    fallen = DetectedStick(0.23, 0.35, 0.0125, 70.0, 1.0, (3, 4, 5))
    table = DetectedStick(0.06, -0.18, 0.0125, 10.0, 1.0, (6, 7, 8))
    before = [(0.27, 0.343), (0.27, 0.177), (0.06, -0.18)]
    s = _plan_from(default_scenario, "lab", [other, fallen, table], next_placement=2,
                   built=built, seen_before=before)
    (fell,) = [e for e in s.events if e.kind == "bridge_fell"]
    assert fell.data["missing"] == 1 and fell.data["missing_level"] == 1
    assert fell.data["beside_xy"] == [0.23, 0.35]
    assert fell.data["gone"] == [1] and fell.data["from_placement"] == 1
    assert s.rebuilds == 1 and [m.placement for m in s.built] == [1]
    assert s.phase is Phase.EXECUTE and s.records[-1].placement == 0
    s = _plan_from(default_scenario, "lab", [other, fallen, table], next_placement=2,
                   built=built, seen_before=before, rebuilds=1)
    (fell,) = [e for e in s.events if e.kind == "bridge_fell"]
    assert fell.data["rebuilds"] == 1 and "gone" not in fell.data
    assert s.stop_reason == "the towers fell"
    # The same stick lying there in the last frame too (it was never on the towers), or
    # the built stick still seen: not a fall; the build goes on.
    for detections, seen in (([other, fallen, table], before + [(0.23, 0.35)]),
                             ([DetectedStick(0.27, 0.343, 0.0125, 90.0, 1.0, (9, 10, 11)),
                               other, fallen, table], before)):
        s = _plan_from(default_scenario, "lab", detections, next_placement=2, built=built,
                       seen_before=seen)
        assert "bridge_fell" not in [e.kind for e in s.events]
        assert s.phase is Phase.EXECUTE


def test_a_fallen_top_level_is_not_taken_for_the_stick_it_uncovered(default_scenario):
    """Lab + lab seed 12: the +y tower's top levels fell onto the table; the level below,
    uncovered, was seen 6 mm from where the fallen top was measured, within the check's
    tolerance, and passed for it. A detection is the built stick it is nearest to."""
    from drake_bridge.perception.detection import DetectedStick
    from drake_bridge.task.receding import MeasuredStick

    built = (MeasuredStick(0, 1, 0.27, 0.343, 90.0), MeasuredStick(1, 1, 0.27, 0.177, 90.0),
             MeasuredStick(2, 2, 0.27, 0.338, 90.0), MeasuredStick(3, 2, 0.27, 0.182, 90.0),
             MeasuredStick(4, 3, 0.27, 0.328, 90.0))
    level2 = DetectedStick(0.27, 0.338, 0.0125, 90.0, 1.0, (0, 1, 2))   # seen whole now
    minus = DetectedStick(0.27, 0.182, 0.0125, 90.0, 1.0, (3, 4, 5))
    fallen = DetectedStick(0.215, 0.30, 0.0125, 88.0, 1.0, (6, 7, 8))
    before = [(0.27, 0.328), (0.27, 0.182)]
    s = _plan_from(default_scenario, "lab", [level2, minus, fallen], next_placement=5,
                   built=built, seen_before=before)
    (fell,) = [e for e in s.events if e.kind == "bridge_fell"]
    assert fell.data["missing"] == 5 and fell.data["missing_level"] == 3
    # Only level 3 fell (level 2 is seen): placement 5 is made again, on level 2.
    assert fell.data["gone"] == [5]
    assert [m.placement for m in s.built] == [0, 1, 2, 3] and s.records[-1].placement == 4
    # Seed 12 itself: the +y tower's levels 4 and 5 (placements 7 and 9) fell, the -y
    # tower's level 4 (placement 8) stands: both fallen ones are forgotten, placement 7 is
    # made next, around placement 8.
    from planner_helpers import as_built
    design = get_design("lab")
    nine = tuple(as_built(design, [0.0] * 9))
    level3, minus4 = (DetectedStick(m.x, m.y, 0.0125, 90.0, 1.0, (k, k + 1, k + 2))
                      for k, m in ((0, nine[4]), (3, nine[7])))
    s = _plan_from(default_scenario, "lab", [level3, minus4, fallen], next_placement=9,
                   built=nine, seen_before=[(m.x, m.y) for m in (nine[7], nine[8])])
    (fell,) = [e for e in s.events if e.kind == "bridge_fell"]
    assert fell.data["gone"] == [9, 7] and fell.data["from_placement"] == 7
    assert [m.placement for m in s.built] == [0, 1, 2, 3, 4, 5, 7]
    assert s.records[-1].placement == 6
    # The level 3 left standing seen 9 mm off where it was measured (it crept, or it is
    # the one below): what stands is not known, and the build stops.
    crept = dataclasses.replace(level3, x=level3.x - 0.009)
    s = _plan_from(default_scenario, "lab", [crept, minus4, fallen], next_placement=9,
                   built=nine, seen_before=[(m.x, m.y) for m in (nine[7], nine[8])])
    (fell,) = [e for e in s.events if e.kind == "bridge_fell"]
    assert fell.data["unverified"] and "from_placement" not in fell.data
    assert s.stop_reason == "the towers fell"
    # Level 3 still there, seen 0.5 mm off (within BUILT_SEEN) though a level below is
    # nearer to where it is seen (a level's offset equal to the camera's parallax): no fall.
    top = DetectedStick(0.27, 0.3285, 0.0125, 90.0, 1.0, (9, 10, 11))
    s = _plan_from(default_scenario, "lab", [top, minus, fallen], next_placement=5,
                   built=built + (MeasuredStick(9, 2, 0.27, 0.3287, 90.0),),
                   seen_before=before)
    assert "bridge_fell" not in [e.kind for e in s.events]


def test_a_regrasping_build_puts_each_stick_down_at_one_spot_first_and_places_it_from_there(
        default_scenario):
    from drake_bridge.perception.detection import DetectedStick
    from drake_bridge.robot import base_radius
    from drake_bridge.task.state import REGRASP_TURN_DEG, PlannerConfig

    # The lab's pipeline (its expected error, 16.2 mm), regrasping. At the first frame the
    # spot is chosen on the arm's side of the bridge, clear of every stick by the error a
    # stick put there may land with; the nearest stick is put down there along the x axis.
    cfg = PlannerConfig(position_error=0.0162, regrasp=True, yaw_trusted_deg=18.0)
    sticks = [DetectedStick(0.06, -0.18, 0.0125, 10.0, 1.0),
              DetectedStick(0.14, 0.00, 0.0125, -5.0, 1.0)]
    planner, q_home = home_planner(default_scenario, get_design("lab"), cfg)
    s = _plan_from(default_scenario, "lab", sticks, config=cfg)
    (spot_event,) = [e for e in s.events if e.kind == "regrasp_spot"]
    spot = s.regrasp_xy
    ctx = planner.context
    x0, x1, y0, y1 = ctx.site
    assert all(base_radius(ctx.kin, spot[0], spot[1]) < base_radius(ctx.kin, x, y)
               for x in (x0, x1) for y in (y0, y1))
    room = 0.005 + 0.006 + 0.0162
    assert all(math.hypot(d.x - spot[0], d.y - spot[1]) > room + 0.0125 for d in sticks)
    assert s.cycle.kind == "regrasp" and s.cycle.stick_xy == (0.14, 0.0)  # nearest the spot
    place = [w for w in s.sent[-1].move.waypoints if w.label == "place"][0]
    assert place.X_WT[:2, 3] == pytest.approx(spot, abs=1e-6)
    # Seen at the spot (the camera's error there: 6 mm), it is placed from there, the cup
    # turning +90 deg (always the same turn: the same offset from the cup on every stick).
    seen = DetectedStick(spot[0] - 0.006, spot[1] + 0.002, 0.0125, 1.5, 1.0)
    s3 = _place_from_spot(default_scenario, cfg, spot, [sticks[0], seen])
    assert s3.cycle.kind == "place" and s3.cycle.stick_xy == (seen.x, seen.y)
    yaws = [math.degrees(math.atan2(w.X_WT[1, 0], w.X_WT[0, 0]))
            for w in s3.sent[-1].move.waypoints if w.label in ("pick", "place")]
    assert (yaws[1] - yaws[0]) % 360.0 == pytest.approx(REGRASP_TURN_DEG, abs=5.0)


def _place_from_spot(default_scenario, cfg, spot, detections):
    from drake_bridge.perception.system import Detections
    from drake_bridge.station.arm_controller import hold_trajectory
    from drake_bridge.task.state import TaskState

    planner, q_home = home_planner(default_scenario, get_design("lab"), cfg)
    state = TaskState(Phase.OBSERVE, hold_trajectory(q_home), regrasp_xy=spot)
    return observe_and_plan(planner.context, state, Detections(1.0, 1, tuple(detections)),
                            q_home, 1.0)


def test_a_stick_at_the_spot_past_its_turns_is_put_down_there_again(default_scenario,
                                                                     monkeypatch):
    """A stick at the spot turned there as often as a stick may be (MAX_TURNS) that no
    split places from there (the lab design, seed 5: its top stick, read off the x axis
    after its turns) is put down at the spot again along the x axis, once per placement
    (MAX_RESTAGES), before a stick is placed as it lies (that one lands with its own
    offset, not the bridge's: 17 mm off the rest)."""
    from drake_bridge.perception.detection import DetectedStick
    from drake_bridge.perception.system import Detections
    from drake_bridge.station.arm_controller import hold_trajectory
    from drake_bridge.task import choose
    from drake_bridge.task.moves import Declined
    from drake_bridge.task.state import (
        MAX_RESTAGES,
        MAX_TURNS,
        PlannerConfig,
        TaskState,
    )

    cfg = PlannerConfig(position_error=0.0162, regrasp=True, yaw_trusted_deg=18.0)
    planner, q_home = home_planner(default_scenario, get_design("lab"), cfg)
    ctx = planner.context
    s0 = _plan_from(default_scenario, "lab", [DetectedStick(0.06, -0.18, 0.0125, 10.0, 1.0)],
                    config=cfg)
    spot = s0.regrasp_xy
    at_spot = DetectedStick(spot[0] + 0.004, spot[1], 0.0125, 30.0, 1.0)
    table = DetectedStick(0.06, -0.18, 0.0125, 10.0, 1.0)
    frame = Detections(1.0, 1, (at_spot, table))
    plan_cycle = choose.plan_cycle
    monkeypatch.setattr(choose, "plan_cycle", lambda ctx, s, d, *a: Declined(s) if d is at_spot
                        else plan_cycle(ctx, s, d, *a))

    def state(restaged):
        return TaskState(Phase.OBSERVE, hold_trajectory(q_home), regrasp_xy=spot,
                         turned=(((at_spot.x, at_spot.y),),) * MAX_TURNS,
                         restaged=(0,) * restaged)

    s = observe_and_plan(ctx, state(0), frame, q_home, 1.0)
    assert s.cycle.kind == "regrasp" and s.cycle.stick_xy == (at_spot.x, at_spot.y)
    place = [w for w in s.sent[-1].move.waypoints if w.label == "place"][0]
    assert place.X_WT[:2, 3] == pytest.approx(spot, abs=1e-6)
    assert "regrasp_skipped" not in [e.kind for e in s.events]
    # Put down there again already: the table's stick is placed as it lies, and said.
    assert s.restaged == (0,)
    s = observe_and_plan(ctx, state(MAX_RESTAGES), frame, q_home, 1.0)
    assert "regrasp_skipped" in [e.kind for e in s.events]
    assert s.cycle.kind == "place" and s.cycle.stick_xy == (table.x, table.y)


def test_a_regrasp_spot_is_looked_for_again_until_the_picks_clear_one(default_scenario):
    """A first frame crowded with sticks leaves no table spot clear (measured: lab + lab
    seed 12, whose build then placed every stick as it lay and stopped at its sixth): the
    stick is placed as it lies, said once, and the spot is looked for again at the next
    frame, where one is clear."""
    import dataclasses

    import numpy as np

    from drake_bridge.perception.detection import DetectedStick
    from drake_bridge.perception.system import Detections
    from drake_bridge.scenario import Random
    from drake_bridge.station.arm_controller import hold_trajectory
    from drake_bridge.task.state import PlannerConfig, TaskState

    cfg = PlannerConfig(position_error=0.0162, regrasp=True, yaw_trusted_deg=18.0)
    planner, q_home = home_planner(default_scenario, get_design("lab"), cfg)
    x0, x1, y0, y1 = Random().region
    crowd = [DetectedStick(float(x), float(y), 0.0125, 0.0, 1.0)
             for x in np.arange(x0 + 0.04, x1, 0.08) for y in np.arange(y0 + 0.04, y1, 0.08)]
    state = TaskState(Phase.OBSERVE, hold_trajectory(q_home))
    s = observe_and_plan(planner.context, state, Detections(1.0, 1, tuple(crowd)), q_home, 1.0)
    assert [e.kind for e in s.events].count("regrasp_skipped") == 1 and not s.regrasp_xy
    assert s.cycle.kind == "place"
    again = dataclasses.replace(s, phase=Phase.OBSERVE, cycle=None)
    s2 = observe_and_plan(planner.context, again, Detections(2.0, 2, tuple(crowd[:1])), q_home,
                          2.0)
    assert "regrasp_spot" in [e.kind for e in s2.events] and s2.regrasp_xy
    assert s2.cycle.kind == "regrasp"
    assert [e.kind for e in s2.events].count("regrasp_skipped") == 1


def test_no_clear_spot_for_the_regrasp_places_every_stick_as_it_lies(default_scenario):
    from drake_bridge.perception.detection import DetectedStick
    from drake_bridge.task.state import PlannerConfig

    # A pipeline whose sticks may land 0.3 m off: no table spot on the arm's side keeps
    # that clear of three sticks spread over the table; said once, and the nearest stick
    # is placed as it lies.
    cfg = PlannerConfig(position_error=0.3, regrasp=True)
    sticks = [DetectedStick(x, y, 0.0125, 10.0, 1.0)
              for x, y in ((0.06, -0.18), (0.15, 0.35), (0.10, 0.10))]
    s = _plan_from(default_scenario, "lab", sticks, config=cfg)
    assert [e.kind for e in s.events].count("regrasp_skipped") == 1
    assert s.regrasp_xy == () and s.cycle.kind == "place"


def test_regrasping_the_moves_keep_clear_of_the_sticks_where_they_were_aimed(default_scenario):
    from drake_bridge.task.receding import MeasuredStick
    from drake_bridge.task.state import PlannerConfig, TaskState

    # Measured (optimal, seed 6): a level's first stick seen 11 mm off where it was aimed
    # (the lab's camera at the site), the second's descent judged clear on that reading
    # struck its end and tipped it. Regrasping, a stick seen within the pipeline's error
    # of its aim is kept clear of where it was aimed; without, where it was seen.
    design = get_design("lab")
    x, y, _, _ = design.world_targets()[0]
    seen = MeasuredStick(0, 1, x, y + 0.011, 90.0, aimed_y=y)
    for regrasp, expected in ((True, y), (False, y + 0.011)):
        cfg = PlannerConfig(position_error=0.0162, regrasp=regrasp)
        planner, q_home = home_planner(default_scenario, design, cfg)
        from drake_bridge.station.arm_controller import hold_trajectory
        s = TaskState(Phase.OBSERVE, hold_trajectory(q_home), built=(seen,))
        (centre,) = planner.context.built_centres(s)
        assert centre[1] == pytest.approx(expected, abs=1e-9)


def test_regrasping_the_margin_asked_is_the_regrasps_not_the_cameras():
    """The lab pipeline's 16.2 mm is how far its camera may see a stick off: placed as
    seen, a stick lands that far off, and every remaining stage must keep it as margin.
    Regrasped, every stick lands with the same offset, REGRASP_PLACEMENT_ERROR apart; the
    camera's error still sets where a placed stick is looked for and the deadband."""
    from drake_bridge.task.state import REGRASP_PLACEMENT_ERROR, PlannerConfig

    as_seen = PlannerConfig(position_error=0.0162)
    regrasped = PlannerConfig(position_error=0.0162, regrasp=True)
    assert as_seen.required_margin_mm() == pytest.approx(16.2)
    assert regrasped.required_margin_mm() == pytest.approx(1000 * REGRASP_PLACEMENT_ERROR)
    assert regrasped.release_gate() == as_seen.release_gate()
    assert regrasped.replan_deadband_mm() == pytest.approx(16.2)
    # A pipeline already better than the regrasp keeps its own (at least 1 mm).
    good = PlannerConfig(position_error=0.0008, regrasp=True)
    assert good.placement_error() == pytest.approx(0.0008) and good.required_margin_mm() == 1.0


def test_with_the_replan_off_every_target_stays_the_designs(default_scenario):
    """The level-2 sticks built 18 mm out: re-planning, the level-3 sticks move to keep the
    margin; with the re-plan off (--replan off) they stay at the design's offsets, and the
    margin they leave is reported, not answered."""
    from drake_bridge.station.arm_controller import hold_trajectory
    from drake_bridge.task.state import PlannerConfig, TaskState

    design = get_design("lab")
    built = tuple(as_built(design, [0.0, 0.0, 18.0, -18.0]))
    completions = {}
    for replan in (True, False):
        planner, q_home = home_planner(default_scenario, design, PlannerConfig(replan=replan))
        state = TaskState(Phase.OBSERVE, hold_trajectory(q_home), next_placement=4,
                          built=built)
        completions[replan] = planner.context.completion(state, 4)
    designed = [p.y_mm for p in design.placements[4:]]
    assert [p.y_mm for p in completions[False].placements] == designed
    assert [p.y_mm for p in completions[True].placements] != designed
    assert completions[False].margin_mm < completions[True].margin_mm


def test_the_replan_off_is_the_closed_loops():
    from drake_bridge.errors import UsageError
    with pytest.raises(UsageError, match=r"\(--replan\) 'off' is the closed loop's"):
        BuildOptions(replan="off", loop="open")
    with pytest.raises(UsageError, match="BuildOptions.replan must be one of on, off"):
        BuildOptions(replan="sometimes")


def test_a_build_with_the_replan_off_says_so_in_its_report(default_scenario, full_calibration):
    report = build(default_scenario, one_placement(), options=BuildOptions(replan="off"))
    assert report.replan == "off" and report.sticks_placed == 1
    assert '"replan": "off"' in report.to_json()
    assert build(default_scenario, one_placement()).replan == "on"
