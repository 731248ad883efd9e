"""The open loop's view: one frame, placements taken as planned, turned and lost sticks."""

import dataclasses
import math

from planner_helpers import home_planner

from drake_bridge.design import get_design
from drake_bridge.perception.detection import DetectedStick
from drake_bridge.perception.system import Detections
from drake_bridge.station.arm_controller import hold_trajectory
from drake_bridge.task.open_loop import open_loop_view
from drake_bridge.task.state import Cycle, Phase, PlacementRecord, TaskState


def _frame(t, *xy_yaw):
    return Detections(t, 1, tuple(DetectedStick(x, y, 0.025, yaw, 0.9, blocks=(0, 1, 2))
                                  for x, y, yaw in xy_yaw))


def test_the_first_frame_is_the_only_one(default_scenario):
    planner, q_home = home_planner(default_scenario, get_design("lab"))
    s = TaskState(Phase.OBSERVE, hold_trajectory(q_home))
    first = _frame(1.0, (0.1, 0.3, 0.0))
    s, seen = open_loop_view(planner.context, s, first, 1.0)
    assert seen is first
    s, seen = open_loop_view(planner.context, s, _frame(9.0, (0.2, 0.2, 45.0)), 9.0)
    assert seen is first and s.frame is first


def test_a_finished_placement_is_taken_as_planned_and_its_stick_not_picked_again(
        default_scenario):
    design = get_design("lab")
    planner, q_home = home_planner(default_scenario, design)
    x, y, z, yaw = design.world_targets()[0]
    record = PlacementRecord(placement=0, level=1, design_xyz_yaw_rad=(x, y, z, yaw),
                             target_xyz_yaw_rad=(x, y + 0.001, z, yaw), shift_mm=1.0,
                             predicted_margin_mm=2.0)
    s = TaskState(Phase.OBSERVE, hold_trajectory(q_home), records=(record,),
                  cycle=Cycle(0, (0.1, 0.3), (0.1, 0.3), 1.0, 2.0, 3.0),
                  frame=_frame(0.5, (0.1, 0.3, 0.0)))
    s, _ = open_loop_view(planner.context, s, _frame(9.0), 9.0)
    assert s.next_placement == 1 and s.cycle is None
    assert (s.built[0].x, s.built[0].y) == (x, y + 0.001)       # the re-solved target
    assert s.avoid == ((0.1, 0.3),) and s.records[0].measured is None


def test_a_turned_stick_lies_at_its_new_yaw_and_a_lost_one_is_avoided(default_scenario):
    planner, q_home = home_planner(default_scenario, get_design("lab"))
    frame = _frame(0.5, (0.1, 0.3, 10.0), (0.2, 0.1, 0.0))
    turn = Cycle(0, (0.1, 0.3), (0.1, 0.3), 1.0, 2.0, 3.0, kind="turn", yaw_after_deg=100.0)
    s = TaskState(Phase.OBSERVE, hold_trajectory(q_home), cycle=turn, frame=frame)
    s, seen = open_loop_view(planner.context, s, _frame(9.0), 9.0)
    assert [d.yaw_deg for d in seen.sticks] == [100.0, 0.0] and s.next_placement == 0
    lost = Cycle(0, (0.2, 0.1), (0.2, 0.1), 1.0, 2.0, 3.0, aborted=True, grip_confirmed=True)
    s, _ = open_loop_view(planner.context, dataclasses.replace(s, cycle=lost), seen, 12.0)
    assert s.avoid == ((0.2, 0.1),) and s.next_placement == 0
    assert math.isnan(Cycle(0, (0, 0), (0, 0), 0, 0, 0).yaw_after_deg)
