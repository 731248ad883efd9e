"""Watching the grip, a pure policy: what the cup's sealed signal means at each moment of a
cycle (no simulation: the state, the signal and the arm's joints go in, a state comes out)."""

import pytest

from drake_bridge.design import get_design
from drake_bridge.station.arm_controller import hold_trajectory
from drake_bridge.task.context import PlanningContext
from drake_bridge.task.events import EventKind
from drake_bridge.task.grip import watch_grip
from drake_bridge.task.state import Cycle, Phase, PlacementRecord, TaskState, same_stick


@pytest.fixture(scope="module")
def ctx(default_scenario):
    return PlanningContext(default_scenario, get_design("lab"))


def executing(ctx, grip_confirmed=False):
    q = ctx.q_home
    X = ctx.kin.fk(q)
    xy = (float(X[0, 3]), float(X[1, 3]))   # the cup is where it was sent
    cycle = Cycle(0, xy, xy, grip_check_time=3.0, release_time=8.0, end_time=11.0,
                  grip_confirmed=grip_confirmed)
    record = PlacementRecord(placement=0, level=1,
                             design_xyz_yaw_rad=(0.27, 0.343, 0.0125, 1.57),
                             target_xyz_yaw_rad=(0.27, 0.343, 0.0125, 1.57), shift_mm=0.0,
                             predicted_margin_mm=9.0)
    return TaskState(Phase.EXECUTE, hold_trajectory(q), cycle=cycle, records=(record,),
                     attempts=((xy, 1),)), q


def test_nothing_sealed_after_the_pick_is_an_empty_pick_and_the_cycle_is_given_up(ctx):
    s, q = executing(ctx)
    out = watch_grip(ctx, s, False, q, 3.05)
    (event,) = out.events
    assert event.kind == EventKind.EMPTY_PICK and event.data["attempt"] == 1
    assert out.phase is Phase.OBSERVE and out.cycle.aborted and out.records == ()
    assert out.suction == ((3.05, False),) and out.sent[-1].kind == "abort"


def test_a_seal_where_the_cup_was_sent_is_confirmed(ctx):
    s, q = executing(ctx)
    out = watch_grip(ctx, s, True, q, 3.05)
    assert out.events == () and out.cycle.grip_confirmed and out.phase is Phase.EXECUTE


def test_a_grip_lost_in_the_carry_is_a_drop_remembered_where_it_happened(ctx):
    s, q = executing(ctx, grip_confirmed=True)
    out = watch_grip(ctx, s, False, q, 5.0)
    (event,) = out.events
    assert event.kind == EventKind.DROPPED and event.data["cup_xy"] == pytest.approx(
        list(s.cycle.pick_xy), abs=0.015)
    assert len(out.dropped_at) == 1 and same_stick(out.dropped_at[0], s.cycle.pick_xy)


def test_before_the_grip_check_the_signal_is_not_read(ctx):
    s, q = executing(ctx)
    assert watch_grip(ctx, s, False, q, 2.9) == s


def test_the_same_stick_is_within_15_mm():
    assert same_stick((0.1, 0.2), (0.1, 0.2149)) and not same_stick((0.1, 0.2), (0.1, 0.2151))
