"""The open-loop plan of a build, played in the station's simulation."""

import numpy as np
import pytest
from station_helpers import scripted_run

from drake_bridge.design.bridge import lab_design
from drake_bridge.motion.build_plan import plan_build
from drake_bridge.motion.primitives import concatenate
from drake_bridge.station.placement import stick_positions


@pytest.fixture(scope="module")
def plan(default_scenario):
    return plan_build(default_scenario, lab_design())


def play(scenario, moves, settle=1.0):
    """Run the moves' trajectory and suction switching in one diagram; stick positions."""
    trajectory = concatenate([m.trajectory for m in moves])
    events = [(0.0, 0.0)] + [(t, 1.0 if on else 0.0) for m in moves for t, on in m.suction]
    end = trajectory.end_time() + settle
    run = scripted_run(scenario, trajectory, [t for t, _ in events] + [end + 1.0],
                       [v for _, v in events] + [0.0])
    run.simulator.AdvanceTo(end)
    plant = run.station.plant
    return stick_positions(plant, plant.GetMyContextFromRoot(run.context), run.station.models)


def test_every_placement_gets_a_reachable_stick(plan):
    assert len(plan.moves) == 11 and not plan.unreachable
    assert sorted(a.stick for a in plan.assignments) == list(range(11))


def test_every_move_is_within_the_joint_limits(plan):
    from drake_bridge.motion.primitives import MotionLimits, limit_ratios
    for move in plan.moves:
        v, a = limit_ratios(move.trajectory, MotionLimits(), samples_per_s=1000)
        assert v <= 1.0 and a <= 1.0, move.name


def test_an_unreachable_stick_is_reported_and_not_used(default_scenario):
    import copy

    from drake_bridge.scenario import StickPose
    scenario = copy.deepcopy(default_scenario)
    scenario.sticks.poses.append(StickPose(0.62, 0.55, 0.0))
    plan = plan_build(scenario, lab_design(), slide_in=False)
    assert [r.name for r in plan.unreachable] == ["stick_11"]
    assert any("stick_11 at (0.620, 0.550) m is out of reach" in e for e in plan.events)
    assert 11 not in [a.stick for a in plan.assignments]


def test_first_two_sticks_land_on_their_targets(default_scenario, plan):
    positions = play(default_scenario, plan.moves[:2])
    targets = lab_design().world_targets()
    for assignment in plan.assignments[:2]:
        target = np.array(targets[assignment.placement][:3])
        assert np.linalg.norm(positions[assignment.stick] - target) < 0.002


@pytest.mark.slow
def test_the_whole_lab_bridge_built_open_loop(default_scenario, plan):
    positions = play(default_scenario, plan.moves, settle=3.0)
    targets = lab_design().world_targets()
    for assignment in plan.assignments:
        target = np.array(targets[assignment.placement][:3])
        assert np.linalg.norm(positions[assignment.stick] - target) < 0.002


def _top_counterweights():
    from drake_bridge.design.longest import Profile, build_profile
    return build_profile(Profile("top-counterweights", 4, top_counterweights=True),
                         [2.0] * 4, c_top=68.0)


def test_a_profile_with_counterweights_is_planned_placement_by_placement(default_scenario):
    # The top layer of design --design longest's top-counterweights profile: the two
    # counterweights on the outer ends of the level-4 sticks, then the top stick between
    # them; each goes straight down (the gaps beside the top stick are ~30 mm).
    design = _top_counterweights()
    plan = plan_build(default_scenario, design)
    assert len(plan.moves) == 11 and plan.events == []
    assert [m.kind for m in plan.moves] == ["top_down"] * 11
    targets = design.world_targets()
    for move, target in zip(plan.moves[8:], targets[8:]):
        place = {w.label: w for w in move.waypoints}["place"].X_WT[:3, 3]
        assert np.allclose(place[:2], target[:2], atol=1e-6)
    assert [p.level for p in design.placements[8:]] == [5, 5, 5]


@pytest.mark.slow
def test_the_top_counterweights_profile_is_built_and_stands():
    from drake_bridge.task.build import build
    design = _top_counterweights()
    report = build(None, design)
    assert report.stands and report.sticks_placed == 11, report.outcome_line()
    assert abs(report.span_mm - design.span_mm()) < 2.0
