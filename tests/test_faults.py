"""The vacuum fault between the planner and the cup: which cycles it spoils and when."""

import numpy as np
import pytest

from drake_bridge.errors import UsageError
from drake_bridge.station.arm_controller import hold_trajectory
from drake_bridge.task.faults import VacuumFault, VacuumFaultSpec, choose_cycle
from drake_bridge.task.state import Cycle, CycleKind, Phase, TaskState


def status(placement, grip_check, release=None, kind=CycleKind.PLACE):
    cycle = Cycle(placement, (0.1, 0.2), (0.1, 0.2), grip_check, release or grip_check + 5.0,
                  grip_check + 9.0, kind=kind)
    return TaskState(Phase.EXECUTE, hold_trajectory(np.zeros(6)), cycle=cycle)


def command(fault, context, t, on=1.0):
    context.SetTime(t)
    fault.get_input_port(0).FixValue(context, [on])
    return fault.get_output_port(0).Eval(context)[0]


def make(*specs):
    fault = VacuumFault(specs, status(0, 1.0), 0.05)
    context = fault.CreateDefaultContext()
    fault.get_input_port(0).FixValue(context, [1.0])
    fault.get_input_port(1).FixValue(context, status(0, 1.0))
    return fault, context


def advance(fault, context, s, t):
    """The fault's periodic update at time t, seeing the planner's state s."""
    context.SetTime(t)
    fault.get_input_port(1).FixValue(context, s)
    spoiled = context.get_abstract_state(0).get_value()
    context.SetAbstractState(0, choose_cycle(fault._faults, spoiled, s.cycle))
    return context


def test_no_seal_keeps_the_vacuum_off_for_the_first_picks_of_its_placement():
    fault, context = make(VacuumFaultSpec("no_seal", 2, count=2))
    first, second, third = status(2, 3.0), status(2, 20.0), status(2, 40.0)
    context = advance(fault, context, first, 0.1)
    assert command(fault, context, 2.69) == 1.0     # before the pick: untouched
    assert command(fault, context, 2.71) == 0.0     # when the vacuum would come on
    assert command(fault, context, 7.9) == 0.0
    context = advance(fault, context, second, 0.2)
    assert command(fault, context, 19.8) == 0.0
    context = advance(fault, context, third, 0.3)
    assert command(fault, context, 39.0) == 1.0
    assert command(fault, context, 39.8, on=0.0) == 0.0   # off stays off


def test_lost_mid_carry_spoils_only_the_first_carry_of_its_placement():
    fault, context = make(VacuumFaultSpec("lost_mid_carry", 1))
    context = advance(fault, context, status(0, 3.0), 0.1)
    assert command(fault, context, 6.0) == 1.0      # another placement: untouched
    context = advance(fault, context, status(1, 10.0, 14.0), 0.2)
    assert command(fault, context, 11.9) == 1.0
    assert command(fault, context, 12.0) == 0.0     # halfway between grip check and release
    context = advance(fault, context, status(1, 30.0, 34.0), 0.3)
    assert command(fault, context, 32.5) == 1.0     # the second carry goes through


def test_turn_and_clear_cycles_are_not_spoiled():
    fault, context = make(VacuumFaultSpec("no_seal", 0))
    context = advance(fault, context, status(0, 3.0, kind="turn"), 0.1)
    assert command(fault, context, 3.0) == 1.0


@pytest.mark.parametrize("args, message", [
    (("leak", 0), "fault kind must be one of no_seal, lost_mid_carry, lost_over_target"),
    (("no_seal", -1), "fault placement must be >= 0 and count >= 1"),
    (("no_seal", 0, 0), "fault placement must be >= 0 and count >= 1"),
])
def test_bad_fault_specs(args, message):
    with pytest.raises(UsageError, match=message):
        VacuumFaultSpec(*args)


def test_lost_over_target_goes_at_the_waypoint_above_the_target_even_after_an_abort():
    from drake_bridge.motion.primitives import PlannedMove, Waypoint
    from drake_bridge.task.state import SentMove

    fault, context = make(VacuumFaultSpec("lost_over_target", 0))
    place = PlannedMove("place_0", "top_down", hold_trajectory(np.zeros(6)),
                        [Waypoint("above_place", 6.5, np.zeros(6), np.eye(4))])
    home = PlannedMove("abort", "way_home", hold_trajectory(np.zeros(6)), [])
    s = status(0, 3.0)
    s = TaskState(Phase.EXECUTE, s.trajectory, cycle=s.cycle,
                  sent=(SentMove(1.0, "place", 0, place),))
    context = advance(fault, context, s, 0.1)
    assert command(fault, context, 6.4) == 1.0 and command(fault, context, 6.5) == 0.0
    aborted = TaskState(Phase.OBSERVE, s.trajectory, cycle=s.cycle,
                        sent=s.sent + (SentMove(6.6, "abort", 0, home),))
    fault.get_input_port(1).FixValue(context, aborted)
    assert command(fault, context, 6.7) == 0.0


def test_a_detection_offset_shifts_only_the_frames_after_it_starts():
    from drake_bridge.perception.detection import DetectedStick
    from drake_bridge.perception.system import Detections
    from drake_bridge.task.faults import DetectionOffset, DetectionOffsetSpec

    offset = DetectionOffset(DetectionOffsetSpec(dx_mm=2.0, dy_mm=-5.0, from_time_s=4.0))
    context = offset.CreateDefaultContext()
    stick = DetectedStick(0.1, 0.2, 0.0125, 30.0, 1.0)
    for t, expected in ((3.9, (0.1, 0.2)), (4.0, (0.102, 0.195))):
        offset.get_input_port(0).FixValue(context, Detections(t, 1, (stick,)))
        (seen,) = offset.get_output_port(0).Eval(context).sticks
        assert (seen.x, seen.y) == pytest.approx(expected) and seen.yaw_deg == 30.0
    with pytest.raises(UsageError, match=r"dy_mm must be in \[-100, 100\] mm"):
        DetectionOffsetSpec(dx_mm=0.0, dy_mm=250.0)


def test_the_planner_meets_a_bumped_camera_through_its_detections(default_scenario,
                                                                  full_calibration):
    # The camera bumped 4 mm along +y after the pick was planned: the arm places the stick
    # where it was sent, and the planner, which only sees detections, measures it 4 mm off.
    from drake_bridge.design import get_design
    from drake_bridge.design.bridge import BridgeDesign
    from drake_bridge.task.build import BuildOptions, build
    from drake_bridge.task.faults import DetectionOffsetSpec

    lab = get_design("lab")
    design = BridgeDesign(lab.name, lab.placements[:1], lab.centre_xy)
    report = build(default_scenario, design, options=BuildOptions(
        faults=(DetectionOffsetSpec(dx_mm=0.0, dy_mm=4.0, from_time_s=5.0),)))
    (p,) = report.placements
    assert p["error_mm"] < 3.0
    assert p["camera"]["y"] - p["released"]["y"] == pytest.approx(0.004, abs=0.001)
